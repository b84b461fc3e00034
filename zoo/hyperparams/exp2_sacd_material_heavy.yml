# Experiment 2, material-aware with a heavier block cost (issue #16): exp2_sacd_material.yml (read its comment)
# with success_per_block -0.3 instead of -0.15: the success bonus falls by 0.3 per block of the finished design.
# With -0.15, seeds 1 and 2 used 11-12 % more blocks than the planner's minimum on easy and intermediate gaps.
# Success, collapse and the action rules are the paper's; the planner's fewest-block designs go into the replay
# buffer as demonstrations (the documented option), so this setup is reported as its own row.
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
  env_kwargs:  # a mapping, not a string: rl-zoo passes it to gym.make as it is (a command-line --env-kwargs replaces it)
    rewards:
      closer: 0.0
      closer_per_width: 0.4
      success_per_block: -0.3
  monitor_kwargs: "dict(info_keywords=('is_success', 'gap'))"
  callback:
    - sb3_span.common.callbacks.SpanMetricsCallback:
        image_freq: 5000
    - sb3_span.common.demonstrations.PlanDemonstrationsCallback:
        plans: docs/planner_results/SpanHourglass-v0/plans.json
        repeats: 10
