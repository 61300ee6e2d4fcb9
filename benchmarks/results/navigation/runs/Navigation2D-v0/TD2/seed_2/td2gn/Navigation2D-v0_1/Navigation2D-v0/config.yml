!!python/object/apply:collections.OrderedDict
- - - callback
    - - sb3_stabq.common.callbacks.QOverestimationCallback:
          env_wrapper: null
          eval_freq: 2000
          log_path: benchmarks/results/navigation/runs/Navigation2D-v0/TD2/seed_2
          n_eval_episodes: 3
  - - learning_starts
    - 1000
  - - n_timesteps
    - 100000.0
  - - policy
    - MlpPolicy
  - - policy_kwargs
    - dict(critic_norm=None)
