# Experiment 2 (paper section 4.2), the headline SACD run under the paper's rules and training set-up:
# SpanHourglass-v0 (hexagons + hourglasses, last-block rule, gaps 1-19 drawn uniformly), nothing added.
# A small CNN (16 channels, two 3x3 convs, the *first* with stride 2) that 1 CPU core trains in well under an
# hour per 100,000 steps: one update every 8 env steps (batch 64), the actor loss reusing the critic's forward
# pass (reuse_critic_q). Against the recipe of commit 6b33baf (stride 2 in the second conv, an update every 4
# steps, a second critic pass) this is about 3x the env steps/s (benchmarks/bench_train.py, docs/modules/sacd.md).
#   sb3-span-experiment exp2 --setups sacd --seeds 0 1 2 3 4 -n 100000 --jobs 2   (see docs/experiments/exp2.md)
SpanHourglass-v0: &exp2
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
