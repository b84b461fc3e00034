# sb3-span's masked discrete SAC (SACD) on the sb3-span environments (rl-zoo format).
Span-Easy-v0: &span
  n_timesteps: !!float 3e4
  # alpha starts at 0.1: from 1.0 (SB3's "auto") Adam needs thousands of updates to bring it to the scale of
  # these rewards (measured: median 6 min to 0.9 greedy success vs 42 s; benchmarks/bench_algos.py learn)
  ent_coef: auto_0.1
  policy: MultiInputPolicy
  n_envs: 1
  buffer_size: 30000
  learning_starts: 1000
  batch_size: 64
  train_freq: 4
  gradient_steps: 1
  gamma: 0.95
  tau: 0.01
  learning_rate: !!float 5e-4
  target_entropy: auto_0.3
  policy_kwargs: "dict(net_arch=[128, 128], features_extractor_class=TriangleGridCNN, features_extractor_kwargs=dict(n_channels=32, n_conv_layers=2, padding=1))"
  monitor_kwargs: "dict(info_keywords=('is_success', 'gap'))"
  callback:
    - sb3_span.common.callbacks.SpanMetricsCallback:
        image_freq: 5000
Span-v0:
  <<: *span
  n_timesteps: !!float 3e5
Span-Hard-v0:
  <<: *span
  n_timesteps: !!float 3e5
SpanHourglass-v0: &hourglass
  <<: *span
  n_timesteps: !!float 1e6
  buffer_size: 100000
  policy_kwargs: "dict(net_arch=[128, 128, 128], features_extractor_class=TriangleGridCNN, features_extractor_kwargs=dict(n_channels=64, n_conv_layers=3, padding=1))"
SpanHourglass-Easy-v0:
  <<: *hourglass
  n_timesteps: !!float 1e5
SpanHourglass-Intermediate-v0:
  <<: *hourglass
  n_timesteps: !!float 3e5
SpanHourglass-Hard-v0:
  <<: *hourglass
SpanHourglass-Extreme-v0:
  <<: *hourglass
  n_timesteps: !!float 3e6
# the wide grid (40 x 32, gaps 1-30): the flattening policies of these defaults are tied to its size
SpanHourglass-Wide-v0:
  <<: *hourglass
  n_timesteps: !!float 3e6
# Decentralised arms (sb3-span-train --marl independent|shared): the PettingZoo env, experiment-1 rules.
span_parallel_v0:
  <<: *span
  n_timesteps: !!float 1e5
  env_kwargs: "dict(gap_range=(1, 5))"
