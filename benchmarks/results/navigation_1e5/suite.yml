# Thesis fig. 3.1 / 3.2 at the thesis' budget (1e5 steps; the thesis uses 12 seeds, this suite 3): does Q-learning
# diverge as the action dimension grows, and does LayerNorm (the figure's normalization) keep Q bounded?
# TD2 = twin critics with a target network and no normalization; TD2-LN = the same with LayerNorm critics;
# TD2-LN-noTN = LayerNorm critics without a target network (tau = 1: the online critic gives the target).
# 27 runs; with the compiled update (auto at 1e5 steps) about 13 min per run on one core here, 3 hours with --jobs 2.
# Claims: TD2's Q over-estimation grows and it fails from some dimension on; LayerNorm keeps Q bounded and solves
# higher dimensions; the network-free variant stays bounded too.
name: navigation_1e5
envs: [Navigation2D-v0, Navigation10D-v0, Navigation50D-v0]
seeds: 3
budget: {n_timesteps: 100000, eval_freq: 10000, eval_episodes: 10}
hyperparams: {learning_starts: 1000}
q_overestimation: {eval_freq: 10000, n_eval_episodes: 3}
# Return of one episode is (||s0|| - ||s_1000||) / sqrt(n): at most about 1 (reach the origin), 0 standing still,
# at least -1000 (full speed away: ||s_1000|| <= ||s0|| + 1000 sqrt(n)). The bounds hold every possible score.
score_bounds:
  Navigation2D-v0: [-1000.0, 1.0]
  Navigation10D-v0: [-1000.0, 1.0]
  Navigation50D-v0: [-1000.0, 1.0]
algorithms:
  TD2: {algo: td2gn_thesis, hyperparams: {policy_kwargs: "dict(critic_norm=None)"}}
  TD2-LN: {algo: td2gn_thesis, hyperparams: {policy_kwargs: "dict(critic_norm='layer')"}}
  TD2-LN-noTN: {algo: td2gn_thesis, hyperparams: {tau: 1.0, policy_kwargs: "dict(critic_norm='layer')"}}
