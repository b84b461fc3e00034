!!python/object/apply:collections.OrderedDict
- - - algo
    - sacd
  - - conf_file
    - zoo/hyperparams/exp2_sacd_demos.yml
  - - device
    - auto
  - - env
    - SpanHourglass-v0
  - - env_kwargs
    - null
  - - eval_env_kwargs
    - null
  - - eval_episodes
    - 5
  - - eval_freq
    - -1
  - - gym_packages
    - []
  - - hyperparams
    - policy_kwargs:
        features_extractor_class: !!python/name:sb3_span.common.extractors.TriangleGridCNN ''
        features_extractor_kwargs:
          features_dim: 128
          n_channels: 16
          n_conv_layers: 2
          padding: 1
          stride: 2
        net_arch:
        - 128
        - 128
      reuse_critic_q: false
      train_freq: 4
  - - log_folder
    - logs/exp2/sacd_demos_previous/seed0
  - - log_interval
    - -1
  - - max_total_trials
    - null
  - - n_eval_envs
    - 1
  - - n_evaluations
    - null
  - - n_jobs
    - 1
  - - n_startup_trials
    - 10
  - - n_timesteps
    - 40000
  - - n_trials
    - 500
  - - no_optim_plots
    - false
  - - num_threads
    - 1
  - - optimization_log_path
    - null
  - - optimize_hyperparameters
    - false
  - - progress
    - false
  - - pruner
    - median
  - - sampler
    - tpe
  - - save_freq
    - 10000
  - - save_replay_buffer
    - false
  - - seed
    - 0
  - - storage
    - null
  - - study_name
    - null
  - - tensorboard_log
    - tensorboard/
  - - track
    - false
  - - trained_agent
    - ''
  - - trial_id
    - null
  - - truncate_last_trajectory
    - true
  - - uuid
    - false
  - - vec_env
    - dummy
  - - verbose
    - 1
  - - wandb_entity
    - null
  - - wandb_group
    - null
  - - wandb_project_name
    - sb3
  - - wandb_tags
    - []
