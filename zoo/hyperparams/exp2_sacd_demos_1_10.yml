# Ablation for issue #26 (generalisation beyond the demonstrations): exp2_sacd_demos.yml with the exact planner's
# designs of gaps 1-10 only in the replay buffer; gaps 11-19 (the extreme category) are evaluated without their
# answers ever having been shown. Everything else as exp2_sacd_demos.yml.
#   sb3-span-experiment exp2 --setups sacd_demos_1_10 --seeds 0 1 2 -n 100000 --jobs 2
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
  monitor_kwargs: "dict(info_keywords=('is_success', 'gap'))"
  callback:
    - sb3_span.common.callbacks.SpanMetricsCallback:
        image_freq: 5000
    - sb3_span.common.demonstrations.PlanDemonstrationsCallback:
        plans: docs/planner_results/SpanHourglass-v0/plans.json
        repeats: 10
        gaps: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
