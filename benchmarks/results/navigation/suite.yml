# Thesis fig. 3.1 / 3.2: does Q-learning break as the action dimension grows, and do normalized critics fix it?
# TD2 = TD2GN's algorithm without critic normalization (twin critics, target network); TD2GN-noTN = GroupNorm
# critics with the target network removed (tau = 1: the target is the online critic).
# The thesis trains 1e5 steps with 12 seeds; this budget fits a 2-core machine (27 runs, about 30 minutes, --jobs 2).
name: navigation
envs: [Navigation2D-v0, Navigation10D-v0, Navigation50D-v0]
seeds: 3
budget: {n_timesteps: 10000, eval_freq: 2000, eval_episodes: 10}
hyperparams: {learning_starts: 1000}
q_overestimation: {eval_freq: 2000, n_eval_episodes: 3}
# Return of one episode is (||s0|| - ||s_1000||) / sqrt(n): at most about 1 (reach the origin), 0 standing still,
# at least -1000 (full speed away: ||s_1000|| <= ||s0|| + 1000 sqrt(n)). The bounds hold every possible score.
score_bounds:
  Navigation2D-v0: [-1000.0, 1.0]
  Navigation10D-v0: [-1000.0, 1.0]
  Navigation50D-v0: [-1000.0, 1.0]
algorithms:
  TD2: {algo: td2gn_thesis, hyperparams: {policy_kwargs: "dict(critic_norm=None)"}}
  TD2GN: {algo: td2gn_thesis}
  TD2GN-noTN: {algo: td2gn_thesis, hyperparams: {tau: 1.0}}
