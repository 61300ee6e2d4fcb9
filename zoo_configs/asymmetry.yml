# Thesis fig. 3.6 / table 3.1: the asymmetry alpha of AQL's critic loss has a per-environment "Goldilocks zone".
# alpha = 0.5 is the symmetric (squared) TD loss; alpha > 0.5 weighs under-estimation errors more.
# Thesis budget: 1e6 steps, 12 seeds; scale n_timesteps and seeds to your machine (44 runs as written).
name: asymmetry
envs: [dm_control/finger-turn_hard-v0, dm_control/hopper-hop-v0]
seeds: 2
budget: {n_timesteps: 1000000, eval_freq: 10000, eval_episodes: 10}
algorithms:
  alpha-0.2: {algo: aql, hyperparams: {asymmetry: 0.2}}
  alpha-0.3: {algo: aql, hyperparams: {asymmetry: 0.3}}
  alpha-0.4: {algo: aql, hyperparams: {asymmetry: 0.4}}
  alpha-0.45: {algo: aql, hyperparams: {asymmetry: 0.45}}
  alpha-0.5: {algo: aql, hyperparams: {asymmetry: 0.5}}
  alpha-0.55: {algo: aql, hyperparams: {asymmetry: 0.55}}
  alpha-0.6: {algo: aql, hyperparams: {asymmetry: 0.6}}
  alpha-0.65: {algo: aql, hyperparams: {asymmetry: 0.65}}
  alpha-0.7: {algo: aql, hyperparams: {asymmetry: 0.7}}
  alpha-0.8: {algo: aql, hyperparams: {asymmetry: 0.8}}
  alpha-0.9: {algo: aql, hyperparams: {asymmetry: 0.9}}
