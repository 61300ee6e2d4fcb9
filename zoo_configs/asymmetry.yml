# Thesis fig. 3.6 / table 3.1: the asymmetry alpha of AQL's critic loss has a per-environment "Goldilocks zone".
# alpha = 0.5 is the symmetric (squared) TD loss; alpha > 0.5 penalizes over-estimation more (the TD error is
# d = Q - target, weighted by alpha where d > 0 and by 1 - alpha where d < 0; see sb3_stabq/update/losses.py).
# The grid contains table 3.1's {0.1, 0.2, 0.4, 0.5, 0.6, 0.7, 0.9, 0.99}, with 0.3, 0.45, 0.55, 0.65 and 0.8
# between them. `sb3-stabq tune-alpha --sampler grid` runs the same grid as an Optuna study.
# Thesis budget: 1e6 steps, 12 seeds; scale n_timesteps and seeds to your machine (52 runs as written).
name: asymmetry
envs: [dm_control/finger-turn_hard-v0, dm_control/hopper-hop-v0]
seeds: 2
budget: {n_timesteps: 1000000, eval_freq: 10000, eval_episodes: 10}
algorithms:
  alpha-0.1: {algo: aql_thesis, hyperparams: {asymmetry: 0.1}}
  alpha-0.2: {algo: aql_thesis, hyperparams: {asymmetry: 0.2}}
  alpha-0.3: {algo: aql_thesis, hyperparams: {asymmetry: 0.3}}
  alpha-0.4: {algo: aql_thesis, hyperparams: {asymmetry: 0.4}}
  alpha-0.45: {algo: aql_thesis, hyperparams: {asymmetry: 0.45}}
  alpha-0.5: {algo: aql_thesis, hyperparams: {asymmetry: 0.5}}
  alpha-0.55: {algo: aql_thesis, hyperparams: {asymmetry: 0.55}}
  alpha-0.6: {algo: aql_thesis, hyperparams: {asymmetry: 0.6}}
  alpha-0.65: {algo: aql_thesis, hyperparams: {asymmetry: 0.65}}
  alpha-0.7: {algo: aql_thesis, hyperparams: {asymmetry: 0.7}}
  alpha-0.8: {algo: aql_thesis, hyperparams: {asymmetry: 0.8}}
  alpha-0.9: {algo: aql_thesis, hyperparams: {asymmetry: 0.9}}
  alpha-0.99: {algo: aql_thesis, hyperparams: {asymmetry: 0.99}}
