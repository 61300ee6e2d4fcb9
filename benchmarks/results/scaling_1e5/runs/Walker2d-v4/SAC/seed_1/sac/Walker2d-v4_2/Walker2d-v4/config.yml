!!python/object/apply:collections.OrderedDict
- - - callback
    - - sb3_stabq.infra.resume.ResumableTraining:
          checkpoint_freq: 10000
          save_path: benchmarks/results/recipe_1e5/runs/Walker2d-v4/SAC/seed_1/checkpoints
  - - learning_starts
    - 10000
  - - n_timesteps
    - 1000000.0
  - - policy
    - MlpPolicy
