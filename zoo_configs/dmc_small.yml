# The same comparison as mujoco_small.yml on two DeepMind Control tasks (needs the 'dmc' extra).
# Observations are flattened to float32 by the zoo entries' env_wrapper. SB3's TD3/SAC have no zoo entries for
# DMC, so this suite compares our algorithms only.
name: dmc_small
envs: [dm_control/cheetah-run-v0, dm_control/walker-run-v0]
seeds: 3
budget: {n_timesteps: 20000, eval_freq: 5000, eval_episodes: 10}
hyperparams: {learning_starts: 1000}
algorithms:
  TD2GN: {algo: td2gn_thesis}
  AQL-0.4: {algo: aql_thesis, hyperparams: {asymmetry: 0.4}}
  AQL-0.6: {algo: aql_thesis, hyperparams: {asymmetry: 0.6}}
  SACLite: {algo: saclite_thesis}
