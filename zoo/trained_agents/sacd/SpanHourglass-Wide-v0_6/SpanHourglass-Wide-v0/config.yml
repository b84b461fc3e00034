!!python/object/apply:collections.OrderedDict
- - - batch_size
    - 64
  - - buffer_size
    - 100000
  - - callback
    - - sb3_span.common.callbacks.SpanMetricsCallback:
          image_freq: 5000
      - sb3_span.common.self_imitation.SelfImitationCallback:
          below: 0.8
          repeats: 4
  - - ent_coef
    - auto_0.1
  - - env_kwargs
    - gap_range:
      - 1
      - 12
  - - env_wrapper
    - - sb3_span.common.restarts.SelfRestartWrapper:
          restart_prob: 0.5
  - - gamma
    - 0.95
  - - gradient_steps
    - 1
  - - learning_rate
    - 0.0005
  - - learning_starts
    - 1000
  - - monitor_kwargs
    - dict(info_keywords=('is_success', 'gap', 'start_steps'))
  - - n_envs
    - 1
  - - n_timesteps
    - 300000.0
  - - policy
    - MultiInputPolicy
  - - policy_kwargs
    - dict(net_arch=[128, 128], features_extractor_class=SupportCropCNN, features_extractor_kwargs=dict(crop=(16,
      24), n_channels=16, n_conv_layers=2, padding=1, first_stride=2, stride=1, features_dim=128))
  - - reuse_critic_q
    - true
  - - target_entropy
    - auto_0.3
  - - tau
    - 0.01
  - - train_freq
    - 8
