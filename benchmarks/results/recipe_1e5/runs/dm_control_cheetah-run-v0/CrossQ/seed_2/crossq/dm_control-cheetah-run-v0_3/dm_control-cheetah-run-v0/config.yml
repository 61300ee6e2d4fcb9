!!python/object/apply:collections.OrderedDict
- - - callback
    - - sb3_stabq.infra.resume.ResumableTraining:
          checkpoint_freq: 10000
          save_path: benchmarks/results/recipe_1e5/runs/dm_control_cheetah-run-v0/CrossQ/seed_2/checkpoints
  - - env_wrapper
    - sb3_stabq.envs.dmc.FlattenFloat32Observation
  - - n_timesteps
    - 1000000.0
  - - policy
    - MlpPolicy
