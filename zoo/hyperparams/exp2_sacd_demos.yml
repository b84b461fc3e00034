# Experiment 2 with an extra the issue allows on top of the paper's training (the env's rules are the paper's):
# the exact planner's design for every gap 1-19 goes into the replay buffer as demonstrations when training starts
# (sb3_span.common.demonstrations; plans from docs/planner_results/SpanHourglass-v0/plans.json, so run from the
# repository root), 10 copies each (1,550 transitions). The agent is still evaluated greedily on its own.
# Everything else as exp2_sacd.yml (gaps drawn uniformly: a strict gap curriculum, GapCurriculumCallback with
# start 4 / threshold 0.6 / window 20, stalled 12k steps at gap 7 in a trial while the uniform run went on to
# gaps 12-15, so it is not used here).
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
