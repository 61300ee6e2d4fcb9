# TD2GN and AQL (two alphas) against SB3's TD3 and SAC with the RL Zoo's tuned hyperparameters, same budget.
# The thesis trains 1e6 steps with 12 seeds; this budget fits a 2-core machine (30 runs, about 30 minutes with
# --jobs 2). Every algorithm starts learning after 1000 steps (the zoo's MuJoCo entries say 10000, which would
# leave one tenth of this budget).
name: mujoco_small
envs: [Hopper-v4, HalfCheetah-v4]
seeds: 3
budget: {n_timesteps: 10000, eval_freq: 2000, eval_episodes: 10}
hyperparams: {learning_starts: 1000}
algorithms:
  TD2GN: {algo: td2gn_thesis}
  AQL-0.4: {algo: aql_thesis, hyperparams: {asymmetry: 0.4}}
  AQL-0.6: {algo: aql_thesis, hyperparams: {asymmetry: 0.6}}
  TD3: {algo: td3}
  SAC: {algo: sac}
