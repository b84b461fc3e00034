# Experiment 2, material-aware (issue #16): exp2_sacd_demos.yml with two reward weights that are off by default
# (envs/task.py Rewards). The paper's `closer` (+0.4 for every step that shrinks the free gap) pays a design of
# many small steps more than a short one, so it is replaced by `closer_per_width` (+0.4 per triangle width closed:
# the same total for every design of a gap), and the success bonus falls by 0.15 per block of the finished design
# (`success_per_block`). Success, collapse and the action rules are the paper's. The demonstrations (the planner's
# fewest-block designs, as in exp2_sacd_demos.yml) are the documented option the issue allows, so this setup is
# reported as its own row.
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
      success_per_block: -0.15
  monitor_kwargs: "dict(info_keywords=('is_success', 'gap'))"
  callback:
    - sb3_span.common.callbacks.SpanMetricsCallback:
        image_freq: 5000
    - sb3_span.common.demonstrations.PlanDemonstrationsCallback:
        plans: docs/planner_results/SpanHourglass-v0/plans.json
        repeats: 10
