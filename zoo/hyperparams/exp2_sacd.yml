# Experiment 2 (paper section 4.2), the headline SACD run under the paper's rules and training set-up:
# SpanHourglass-v0 (hexagons + hourglasses, last-block rule, gaps 1-19 drawn uniformly), nothing added.
# The small CNN (16 channels, 2 convs, second with stride 2) is what 2 CPU cores can train in hours:
# the paper's 64-channel 1+6-conv CNN ran 0.09 gradient steps/s here (benchmarks/bench_algos.py).
#   sb3-span-experiment exp2 --algos sacd --seeds 0 -n 200000      (see docs/experiments/exp2.md)
SpanHourglass-v0: &exp2
  n_timesteps: !!float 2e5
  policy: MultiInputPolicy
  ent_coef: auto_0.1
  target_entropy: auto_0.3
  n_envs: 1
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 64
  train_freq: 4
  gradient_steps: 1
  gamma: 0.95
  tau: 0.01
  learning_rate: !!float 5e-4
  policy_kwargs: "dict(net_arch=[128, 128], features_extractor_class=TriangleGridCNN, features_extractor_kwargs=dict(n_channels=16, n_conv_layers=2, padding=1, stride=2, features_dim=128))"
  monitor_kwargs: "dict(info_keywords=('is_success', 'gap'))"
  callback:
    - sb3_span.common.callbacks.SpanMetricsCallback:
        image_freq: 5000
