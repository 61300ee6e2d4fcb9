!!python/object/apply:collections.OrderedDict
- - - algo
    - td3
  - - conf_file
    - null
  - - device
    - auto
  - - env
    - dm_control/cheetah-run-v0
  - - env_kwargs
    - null
  - - eval_env_kwargs
    - null
  - - eval_episodes
    - 10
  - - eval_freq
    - 10000
  - - gym_packages
    - []
  - - hyperparams
    - batch_size: 256
      callback:
      - sb3_stabq.infra.resume.ResumableTraining:
          checkpoint_freq: 10000
          save_path: benchmarks/results/recipe_1e5/runs/dm_control_cheetah-run-v0/TD3/seed_2/checkpoints
      env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation
      gradient_steps: 1
      learning_rate: 0.001
      learning_starts: 10000
      noise_std: 0.1
      noise_type: normal
      policy_kwargs: dict(net_arch=[400, 300])
      train_freq: 1
  - - log_folder
    - benchmarks/results/recipe_1e5/runs/dm_control_cheetah-run-v0/TD3/seed_2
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
    - 100000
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
    - -1
  - - save_replay_buffer
    - false
  - - seed
    - 2
  - - storage
    - null
  - - study_name
    - null
  - - tensorboard_log
    - ''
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
