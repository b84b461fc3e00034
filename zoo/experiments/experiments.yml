# The paper's experiments and their setups (sb3_span.zoo.experiments.registry reads this file).
#
# Per experiment: env_id, env_kwargs (passed to sb3-span-train as --env-kwargs: they replace a recipe's own;
# lists are read as tuples, the form rl-zoo's --env-kwargs writes them in), categories (name: [first gap, last gap]),
# default_steps, robust_gaps (the Figure-14 forced-first-action test), reference (rows the summary table quotes
# for comparison: label -> category -> text) and search (policy-guided search in the report: gaps [first, last],
# budget, method dfs|beam, width, time_limit seconds per design; sb3_span.zoo.experiments.search_eval). Per setup: algo; conf (a recipe of zoo/hyperparams/); params (extra
# sb3-span-train -params); marl (decentralised: independent or distil) with teacher (a shipped agent's key);
# checkpoint_of ([setup, steps]: that setup's checkpoints, trained with it). The setups' order is the report's.

# exp2's small CNN for the on-policy baselines (exp2_sacd.yml's up to commit 6b33baf): the default 32-64-channel
# CNNs are too slow here
small_cnn: &small_cnn >-
  policy_kwargs:dict(net_arch=[128, 128], features_extractor_class=TriangleGridCNN, features_extractor_kwargs=dict(n_channels=16,
  n_conv_layers=2, padding=1, stride=2, features_dim=128))

experiments:
  # paper section 4.1, Figure 6: Span-v0 rules (hexagons, any support) on gaps 1-5; the paper's two categories
  # (its runs train on gaps 1-5, so without our "wide" gaps 6-7)
  exp1:
    env_id: Span-v0
    env_kwargs:
      gap_range: [1, 5]
      categories: {easy: [1, 2], hard: [3, 5]}
    categories: {easy: [1, 2], hard: [3, 5]}
    setups:
      sacd: {algo: sacd, conf: exp1_sacd.yml}
      a2c_mask: {algo: a2c_mask}
      ppo_mask: {algo: ppo_mask}
      decentralised: {algo: sacd, marl: independent}
      # the sacd runs' 100k-step checkpoints (trained with sacd, not by themselves): the distilled teachers
      sacd_100k: {algo: sacd, conf: exp1_sacd.yml, checkpoint_of: [sacd, 100000]}
      # issue #20: one policy for both arms, DAgger from the shipped 100k-step centralised SACD of the seed
      distilled: {algo: sacd, marl: distil, teacher: "exp1/sacd_100k/seed{seed}"}
    default_steps: 20000
    robust_gaps: [1, 2, 3, 4, 5]
    reference:
      "paper: centralised SAC (~136k steps)": {easy: "0.96", hard: "0.57"}
      "paper: decentralised SAC": {easy: "1.0", hard: "0"}
      "ours: decentralised, independent SACD (15k steps, below), mean over 3 seeds": {easy: "0.83", hard: "0.00"}
      "target (issue #14), centralised, minimum over 3 seeds": {easy: ">= 0.96", hard: ">= 0.57"}
      "target (issue #20), decentralised, minimum over 3 seeds": {easy: ">= 0.95", hard: ">= 0.5"}

  # section 4.2, Figures 10 and 14: SpanHourglass-v0 (hexagons and hourglasses, last-block rule, gaps 1-19)
  exp2:
    env_id: SpanHourglass-v0
    env_kwargs: {}
    categories: {easy: [1, 4], intermediate: [5, 7], hard: [8, 10], extreme: [11, 19]}
    setups:
      sacd: {algo: sacd, conf: exp2_sacd.yml}
      sacd_demos: {algo: sacd, conf: exp2_sacd_demos.yml}
      # issue #26: nothing from the planner; restarts from its own partial designs and self-imitation
      sacd_explore: {algo: sacd, conf: exp2_sacd_explore.yml}
      # issue #26's generalisation check: demonstrations of gaps 1-10 only, evaluated on 11-19 too
      sacd_demos_1_10: {algo: sacd, conf: exp2_sacd_demos_1_10.yml}
      sacd_material: {algo: sacd, conf: exp2_sacd_material.yml}
      sacd_material_heavy: {algo: sacd, conf: exp2_sacd_material_heavy.yml}
      # issue #26's ablation of each aid at 100,000 steps: the recipe's own 100k checkpoints (both aids),
      # restarts only, self-imitation only (sacd: neither)
      sacd_explore_100k: {algo: sacd, conf: exp2_sacd_explore.yml, checkpoint_of: [sacd_explore, 100000]}
      sacd_explore_no_sil: {algo: sacd, conf: exp2_sacd_explore_no_sil.yml}
      sacd_explore_no_restarts: {algo: sacd, conf: exp2_sacd_explore_no_restarts.yml}
      # issue #15's sample-efficiency check: sacd_demos on the recipe before the speed-up (commit 6b33baf),
      # 40,000 steps, against the sacd_demos runs' 40,000-step checkpoints
      sacd_demos_previous:
        algo: sacd
        conf: exp2_sacd_demos.yml
        params: ["train_freq:4", "reuse_critic_q:False", *small_cnn]
      sacd_demos_40k: {algo: sacd, conf: exp2_sacd_demos.yml, checkpoint_of: [sacd_demos, 40000]}
      # the current network with the previous update rate (an update every 4 steps)
      sacd_demos_tf4: {algo: sacd, conf: exp2_sacd_demos.yml, params: ["train_freq:4"]}
      # an update every 8 steps with twice the step size (and twice the target-network rate): the per-env-step
      # learning of an update every 4 steps at half the updates, if step size is what limits
      sacd_demos_lr2x: {algo: sacd, conf: exp2_sacd_demos.yml, params: ["learning_rate:0.001"]}
      sacd_demos_lr2x_tau2x: {algo: sacd, conf: exp2_sacd_demos.yml, params: ["learning_rate:0.001", "tau:0.02"]}
      # an update every 8 steps on twice the batch: as many sampled transitions per env step as every 4
      sacd_demos_b128: {algo: sacd, conf: exp2_sacd_demos.yml, params: ["batch_size:128"]}
      a2c_mask: {algo: a2c_mask, params: [*small_cnn]}
      ppo_mask: {algo: ppo_mask, params: [*small_cnn]}
    default_steps: 100000
    robust_gaps: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19]
    reference:
      "paper: SAC (~600k steps, training success)": {easy: "0.48-0.7", intermediate: "0.49", hard: "0.2", extreme: "0.02"}
      "paper: A2C (~600k steps)": {easy: "learned after ~400k", intermediate: "0", hard: "0", extreme: "0"}
      "target (issue #14), greedy, minimum over 5 seeds":
        {easy: ">= 0.95", intermediate: ">= 0.9", hard: ">= 0.6", extreme: ">= 0.3 (median >= 0.6)"}

  # issue #29: experiment 2 whose finished span must also carry a person, a vertical load of 8 triangle weights at
  # each top-surface point between the bases (one load case at a time); it rules out 13 of the planner's 19
  # unloaded minimum designs (tests/test_live_load.py). The loaded planner's minima: docs/planner_results/live_load/F8.
  # 100,000 steps (what this project's 2-core machine trains three seeds of in one session): the unloaded
  # comparison at the same steps and seeds is exp2's sacd_explore_100k (docs/experiments/exp2/aids)
  exp2_load8:
    env_id: SpanHourglass-v0
    env_kwargs: {live_load: {force: 8}}
    categories: {easy: [1, 4], intermediate: [5, 7], hard: [8, 10], extreme: [11, 19]}
    setups:
      sacd_explore: {algo: sacd, conf: exp2_sacd_explore.yml}
    default_steps: 100000
    robust_gaps: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19]

  # issue #27: one agent for every width. SpanHourglass-Wide-v0 (experiment 2's rules on a 40 x 32 grid, gaps 1-30),
  # trained on gaps 1-12 only (the recipe's env_kwargs), evaluated on all 30: "trained" are the gaps it trains on,
  # held_out the gaps of experiment 2's range it never sees, beyond those past experiment 2's grid
  wide:
    env_id: SpanHourglass-Wide-v0
    env_kwargs: {}
    categories: {trained: [1, 12], held_out: [13, 19], beyond: [20, 30]}
    setups:
      sacd_explore: {algo: sacd, conf: wide_sacd_explore.yml}
      # the same runs' 100k-step checkpoints: the same three seeds earlier in training
      sacd_explore_100k: {algo: sacd, conf: wide_sacd_explore.yml, checkpoint_of: [sacd_explore, 100000]}
    default_steps: 300000
    robust_gaps: [1, 4, 8, 12]
    # issue #27 item 4: depth first, the policy's two likeliest placements per state, 32 candidate placements (LP
    # solves) per placement, 10 s per design, then fewer blocks with the rest of the budget (dfs_fewest). Width 2
    # was chosen on seed 0's 240,000-step checkpoint (gaps 16, 19, 21, 25, 30: width 2 bridged 4, widths 8 and
    # beams of 4-16 at most 1) and dfs_fewest on its final model (fewer blocks on gaps 13-15, the same elsewhere),
    # so seed 0's search figures are not held out from those choices; seeds 1 and 2 are
    search: {gaps: [13, 30], budget: 32, method: dfs_fewest, width: 2, time_limit: 10}
