# sb3-contrib MaskablePPO on the sb3-span environments (rl-zoo format). Masks come from the env.
Span-Easy-v0: &span
  n_timesteps: !!float 3e4
  policy: MultiInputPolicy
  n_envs: 4
  n_steps: 128
  batch_size: 128
  n_epochs: 4
  gamma: 0.95
  learning_rate: !!float 5e-4
  ent_coef: 0.01
  clip_range: 0.2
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
  policy_kwargs: "dict(net_arch=[128, 128], features_extractor_class=TriangleGridCNN, features_extractor_kwargs=dict(n_channels=32, n_conv_layers=3, stride=1, padding=1))"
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
# Decentralised arms with one shared policy (sb3-span-train --marl shared --algo ppo_mask).
span_parallel_v0:
  <<: *span
  n_timesteps: !!float 1e5
  env_kwargs: "dict(gap_range=(1, 5))"
