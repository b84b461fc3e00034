# Ablation of exp2_sacd_explore.yml (issue #26 item 1): the same recipe without restarts (self-imitation only).
# The wrapper stays with restart_prob 0: every episode starts from the bare grounds, and the wrapper still records
# each episode's action sequence (info["episode_actions"]), which self-imitation replays.
#   sb3-span-experiment exp2 --setups sacd_explore_no_restarts --seeds 0 1 2 -n 100000 --jobs 2
SpanHourglass-v0:
  n_timesteps: !!float 1e5
  policy: MultiInputPolicy
  ent_coef: auto_0.1
  target_entropy: auto_0.3
  n_envs: 1
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 64
  train_freq: 8
  gradient_steps: 1
  gamma: 0.95
  tau: 0.01
  learning_rate: !!float 5e-4
  reuse_critic_q: true
  policy_kwargs: "dict(net_arch=[128, 128], features_extractor_class=TriangleGridCNN, features_extractor_kwargs=dict(n_channels=16, n_conv_layers=2, padding=1, first_stride=2, stride=1, features_dim=128))"
  monitor_kwargs: "dict(info_keywords=('is_success', 'gap', 'start_steps'))"
  env_wrapper:
    - sb3_span.common.restarts.SelfRestartWrapper:
        restart_prob: 0.0
  callback:
    - sb3_span.common.callbacks.SpanMetricsCallback:
        image_freq: 5000
    - sb3_span.common.self_imitation.SelfImitationCallback:
        repeats: 4
        below: 0.8
