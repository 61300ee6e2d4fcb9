!!python/object/apply:collections.OrderedDict
- - - batch_size
    - 256
  - - callback
    - - sb3_stabq.infra.resume.ResumableTraining:
          checkpoint_freq: 10000
          save_path: benchmarks/results/recipe_1e5/runs/Walker2d-v4/TD3/seed_0/checkpoints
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
