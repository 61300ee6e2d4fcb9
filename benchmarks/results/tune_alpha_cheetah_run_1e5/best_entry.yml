# dm_control/cheetah-run-v0: asymmetry 0.9 from `sb3-stabq tune-alpha` study 'aql-cheetah-run-1e5' (2026-12-14): 3 seeds x 100000 steps per alpha, IQM 397.1 [369.9, 432.0]; alphas tried: 0.2, 0.4, 0.5, 0.6, 0.7, 0.9
dm_control/cheetah-run-v0:
  learning_rate: 0.0003
  buffer_size: 1000000
  learning_starts: 10000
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
  n_timesteps: 1000000.0
  policy: MlpPolicy
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation
  asymmetry: 0.9
