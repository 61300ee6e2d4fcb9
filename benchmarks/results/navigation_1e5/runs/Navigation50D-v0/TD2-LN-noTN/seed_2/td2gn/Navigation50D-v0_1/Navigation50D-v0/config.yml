!!python/object/apply:collections.OrderedDict
- - - actor_noise
    - 0.2
  - - batch_size
    - 256
  - - buffer_size
    - 1000000
  - - callback
    - - sb3_stabq.common.callbacks.QOverestimationCallback:
          env_wrapper: null
          eval_freq: 10000
          log_path: benchmarks/results/navigation_1e5/runs/Navigation50D-v0/TD2-LN-noTN/seed_2
          n_eval_episodes: 3
  - - exploration_noise
    - 0.2
  - - gamma
    - 0.99
  - - gradient_steps
    - 1
  - - learning_rate
    - 0.0003
  - - learning_starts
    - 1000
  - - n_timesteps
    - 100000.0
  - - policy
    - MlpPolicy
  - - policy_kwargs
    - dict(critic_norm='layer')
  - - target_noise_clip
    - 0.3
  - - target_policy_noise
    - 0.2
  - - tau
    - 1.0
  - - train_freq
    - 1
