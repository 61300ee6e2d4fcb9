!!python/object/apply:collections.OrderedDict
- - - buffer_size
    - 200000
  - - callback
    - - sb3_stabq.infra.resume.ResumableTraining:
          checkpoint_freq: 10000
          save_path: benchmarks/results/recipe_1e5/runs/BipedalWalker-v3/TD3/seed_2/checkpoints
  - - gamma
    - 0.98
  - - gradient_steps
    - 1
  - - learning_rate
    - 0.001
  - - learning_starts
    - 10000
  - - n_timesteps
    - 1000000.0
  - - noise_std
    - 0.1
  - - noise_type
    - normal
  - - policy
    - MlpPolicy
  - - policy_kwargs
    - dict(net_arch=[400, 300])
  - - train_freq
    - 1
