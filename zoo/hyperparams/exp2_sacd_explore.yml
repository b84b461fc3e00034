# Experiment 2 learned from the agent's own experience (issue #26): SpanHourglass-v0 under the paper's rules (default
# kwargs, gaps 1-19 drawn uniformly) with nothing derived from the planner anywhere in training. Two aids the agent
# builds for itself, on top of exp2_sacd.yml's recipe:
# * restarts (sb3_span.common.restarts.SelfRestartWrapper): half the episodes start from one of the agent's own
#   earlier partial designs (an archive of the first action sequence to each (gap, free gap left, blocks) cell;
#   gaps it does not bridge yet and the frontier of each gap first), Go-Explore style;
# * self-imitation (sb3_span.common.self_imitation.SelfImitationCallback): each new successful design, replayed from
#   the bare grounds, goes into the replay buffer 4 times while the gap's success from the bare grounds is < 0.8.
# Success rates in the logs and monitor files count episodes from the bare grounds only (start_steps 0).
#   sb3-span-experiment exp2 --setups sacd_explore --seeds 0 1 2 3 4 -n 300000 --jobs 2
SpanHourglass-v0:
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
  policy_kwargs: "dict(net_arch=[128, 128], features_extractor_class=TriangleGridCNN, features_extractor_kwargs=dict(n_channels=16, n_conv_layers=2, padding=1, first_stride=2, stride=1, features_dim=128))"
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
