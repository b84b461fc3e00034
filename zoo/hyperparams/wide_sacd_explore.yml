# Issue #27: one agent for every width. exp2_sacd_explore.yml's recipe (nothing from the planner; restarts from the
# agent's own partial designs and self-imitation of its own successes) on SpanHourglass-Wide-v0 (40 x 32, the gaps
# 1-30), trained on gaps 1-12 only and evaluated on all 30: gaps 13-30 are never seen in training. The policy reads
# the grid through SupportCropCNN, a window centred on the support block plus distances relative to it, so its
# features do not depend on where a structure lies nor on the grid's size.
#   sb3-span-experiment wide --setups sacd_explore --seeds 0 1 2 -n 300000 --jobs 2
SpanHourglass-Wide-v0:
  n_timesteps: !!float 3e5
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
  policy_kwargs: "dict(net_arch=[128, 128], features_extractor_class=SupportCropCNN, features_extractor_kwargs=dict(crop=(16, 24), n_channels=16, n_conv_layers=2, padding=1, first_stride=2, stride=1, features_dim=128))"
  env_kwargs:  # a mapping: training draws gaps 1-12 only (a command-line --env-kwargs replaces it)
    gap_range: [1, 12]
  monitor_kwargs: "dict(info_keywords=('is_success', 'gap', 'start_steps'))"
  env_wrapper:
    - sb3_span.common.restarts.SelfRestartWrapper:
        restart_prob: 0.5
  callback:
    - sb3_span.common.callbacks.SpanMetricsCallback:
        image_freq: 5000
    - sb3_span.common.self_imitation.SelfImitationCallback:
        repeats: 4
        below: 0.8
