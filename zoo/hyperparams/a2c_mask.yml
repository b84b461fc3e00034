# sb3-span's MaskableA2C on the sb3-span environments (rl-zoo format). exploration_epsilon: 0.05 gives the
# paper's epsilon-greedy baseline; the default (0) is standard A2C sampling.
Span-Easy-v0: &span
  n_timesteps: !!float 5e4
  policy: MultiInputPolicy
  n_envs: 4
  n_steps: 16
  gamma: 0.95
  learning_rate: !!float 7e-4
  ent_coef: 0.01
  policy_kwargs: "dict(net_arch=[128, 128], features_extractor_class=TriangleGridCNN, features_extractor_kwargs=dict(n_channels=32, n_conv_layers=2, padding=1))"
  monitor_kwargs: "dict(info_keywords=('is_success', 'gap'))"
  callback:
    - sb3_span.common.callbacks.SpanMetricsCallback:
        image_freq: 5000
Span-v0:
  <<: *span
  n_timesteps: !!float 5e5
Span-Hard-v0:
  <<: *span
  n_timesteps: !!float 5e5
SpanHourglass-v0: &hourglass
  <<: *span
  n_timesteps: !!float 1e6
  policy_kwargs: "dict(net_arch=[128, 128], features_extractor_class=TriangleGridCNN, features_extractor_kwargs=dict(n_channels=32, n_conv_layers=3, padding=1))"
SpanHourglass-Easy-v0:
  <<: *hourglass
  n_timesteps: !!float 2e5
SpanHourglass-Intermediate-v0:
  <<: *hourglass
  n_timesteps: !!float 5e5
SpanHourglass-Hard-v0:
  <<: *hourglass
SpanHourglass-Extreme-v0:
  <<: *hourglass
  n_timesteps: !!float 3e6
# the wide grid (40 x 32, gaps 1-30): the flattening policies of these defaults are tied to its size
SpanHourglass-Wide-v0:
  <<: *hourglass
  n_timesteps: !!float 3e6
