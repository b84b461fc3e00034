# Experiment 1 (paper section 4.1), centralised SACD under the paper's rules: Span-v0 (hexagons, any support,
# centred bases; sb3-span-experiment exp1 plays gaps 1-5: easy 1-2, hard 3-5), nothing added.
# The training settings of sacd.yml's Span-v0 entry with the fast network of exp2_sacd.yml: 16 channels, the
# first conv with stride 2, one update every 8 env steps, the actor loss reusing the critic's forward pass
# (0.47x the update time of sacd.yml's 32-channel CNN at batch 64, measured on Span-v0 observations).
# The paper trained ~136,000 optimisation steps (40,000 episodes).
#   sb3-span-experiment exp1 --setups sacd --seeds 0 1 2 -n 136000 --jobs 2     (see docs/experiments/exp1.md)
Span-v0:
  n_timesteps: !!float 1.36e5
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
