# Pendulum-v1: asymmetry 0.6 from `sb3-stabq tune-alpha` study 'aql-pendulum-grid' (2026-12-13): 3 seeds x 10000 steps per alpha, IQM -157.9 [-178.5, -132.7]; alphas tried: 0.1, 0.2, 0.4, 0.5, 0.6, 0.7, 0.9, 0.99
Pendulum-v1:
  learning_rate: 0.0003
  buffer_size: 1000000
  learning_starts: 1000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  exploration_noise: 0.2
  target_policy_noise: 0.2
  target_noise_clip: 0.3
  actor_noise: 0.2
  policy_kwargs: dict(net_arch=[256, 256], n_critics=1, critic_norm='group', actor_norm=None)
  n_timesteps: 20000.0
  policy: MlpPolicy
  asymmetry: 0.6
