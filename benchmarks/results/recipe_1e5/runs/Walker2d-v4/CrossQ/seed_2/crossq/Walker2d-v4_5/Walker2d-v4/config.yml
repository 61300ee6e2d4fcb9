!!python/object/apply:collections.OrderedDict
- - - buffer_size
    - 1000000
  - - callback
    - - sb3_stabq.infra.resume.ResumableTraining:
          checkpoint_freq: 10000
          save_path: benchmarks/results/recipe_1e5/runs/Walker2d-v4/CrossQ/seed_2/checkpoints
  - - gamma
    - 0.99
  - - learning_rate
    - 0.001
  - - learning_starts
    - 100
  - - n_timesteps
    - 5000000.0
  - - policy
    - MlpPolicy
  - - policy_delay
    - 3
  - - policy_kwargs
    - dict(net_arch=dict(pi=[256, 256], qf=[1024, 1024]))
