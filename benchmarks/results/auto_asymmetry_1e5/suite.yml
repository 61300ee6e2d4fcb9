# asymmetry="auto" (issue 23): AQL with alpha adjusted during training (sb3_stabq/common/asymmetry.py, from 0.5),
# at the chapter-3 suite's budget and protocol (1e5 steps, 3 seeds, 10 evaluation episodes every 1e4 steps), on the
# chapter-3 suite's environments. Every other hyperparameter is AQL's zoo YAML entry for the environment.
# Compared with runs committed elsewhere, with the same budget and evaluation:
# - the alpha grid on cheetah-run (benchmarks/results/tune_alpha_cheetah_run_1e5): best alpha 0.9, final IQM 397.1
#   [369.9, 432.0]; alpha 0.5: 346.2 [296.7, 396.0];
# - DDPG-GN (AQL at alpha 0.5) and TD2-GN of the chapter-3 suite (benchmarks/results/chapter3_ablations_1e5), on
#   all three environments.
#
# Verdict rules, fixed before the first run. "Interval" = the 95% bootstrap interval of the final-score IQM over the
# 3 seeds (sb3-stabq report / tune-alpha --report); "below" = the whole interval lies below the other's.
# 1. "auto is at least on par with the best fixed alpha of the grid on cheetah-run": held if AQL-auto's interval
#    is not below alpha 0.9's [369.9, 432.0]; did not hold if it is below.
# 2. "auto is not below alpha 0.5 on any environment": per environment against DDPG-GN of the chapter-3 suite:
#    held if AQL-auto's interval is not below DDPG-GN's in any of the three; did not hold if it is below in at
#    least one. (On cheetah-run the grid's own alpha 0.5 runs are reported beside it.)
# 3. Reported, no verdict: AQL-auto against TD2-GN per environment, and alpha over training (train/asymmetry in each
#    run's log) per environment, with the grid's best alpha marked on cheetah-run.
name: auto_asymmetry_1e5
envs: [dm_control/cheetah-run-v0, BipedalWalker-v3, HalfCheetah-v4]
seeds: 3
budget: {n_timesteps: 100000, eval_freq: 10000, eval_episodes: 10}
algorithms:
  AQL-auto: {algo: aql_thesis, hyperparams: {asymmetry: auto}}
# The verdict rules above as data, applied by `sb3-stabq report` (claims.md; sb3_stabq/bench/verdicts.py).
claims:
  - title: "1. auto is at least on par with the best fixed alpha of the grid on cheetah-run"
    compare: [AQL-auto, {grid: tune_alpha_cheetah_run_1e5/study.db, study: aql-cheetah-run-1e5, alpha: best}]
    envs: [dm_control/cheetah-run-v0]
    verdicts: {above: held, overlap: held, below: did not hold}
    over_envs: all
    beside: [[AQL-auto, {grid: tune_alpha_cheetah_run_1e5/study.db, study: aql-cheetah-run-1e5, alpha: 0.5}]]
  - title: "2. auto is not below alpha 0.5 (DDPG-GN of chapter3_ablations_1e5) on any environment"
    compare: [AQL-auto, {label: DDPG-GN, suite: chapter3_ablations_1e5}]
    verdicts: {above: held, overlap: held, below: did not hold}
    over_envs: all
  - title: "3. reported, no verdict: AQL-auto against TD2-GN of chapter3_ablations_1e5"
    compare: [AQL-auto, {label: TD2-GN, suite: chapter3_ablations_1e5}]
    verdicts: none
figures:
  - {file: alpha.png, logged: train/asymmetry, labels: [AQL-auto], hlines: [0.5, 0.9], ylim: [0, 1], table: [train/q_bias], at: [30000, 50000]}
