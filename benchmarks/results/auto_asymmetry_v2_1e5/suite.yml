# asymmetry="auto", second version (issue 36): the calibration of sb3_stabq/update/asymmetry.py after the diagnosis
# (benchmarks/results/auto_asymmetry_diagnosis) and the rules' comparison (benchmarks/results/auto_asymmetry_rules.md),
# against a fixed alpha 0.5, at the chapter-3 protocol: 1e5 steps, 3 seeds, 10 deterministic evaluation episodes
# every 1e4 steps. Environments: the first version's three (cheetah-run, BipedalWalker-v3, HalfCheetah-v4) and
# Walker2d-v4, which no rule was designed on.
#
# Both labels train AQL's zoo entries at the package's defaults, which recipe_1e5 changed (learning rate 1e-3, a
# GroupNorm actor; docs/modules/td2gn.md, "Defaults"), as the issue asks. So no run of an earlier suite is
# identical to AQL-0.5 (chapter3_ablations_1e5's DDPG-GN trained the thesis' configuration): all 24 runs train here.
#
# Verdict rules, fixed before the first run. "Interval" = the 95% stratified-bootstrap interval of the final-score
# IQM over the 3 seeds (sb3-stabq report); "below" = the whole interval lies below the other's.
# 1. The target: "AQL-auto is not below AQL-0.5 on any of the 4 environments": held if its interval is below
#    AQL-0.5's on none, did not hold if it is below on at least one.
# 2. Reported, no verdict (their runs trained the thesis' configuration, so they differ in more than the rule):
#    AQL-auto against the first version (auto_asymmetry_1e5) and, on cheetah-run, against the alpha grid's best
#    (tune_alpha_cheetah_run_1e5); AQL-0.5 against chapter3_ablations_1e5's DDPG-GN (the defaults' change on AQL).
# 3. Alpha over training (train/asymmetry in each run's log) and the critic's bias, per run.
name: auto_asymmetry_v2_1e5
envs: [dm_control/cheetah-run-v0, BipedalWalker-v3, HalfCheetah-v4, Walker2d-v4]
seeds: 3
budget: {n_timesteps: 100000, eval_freq: 10000, eval_episodes: 10, checkpoint_freq: 10000}
algorithms:
  AQL-auto: {algo: aql, hyperparams: {asymmetry: auto}}
  AQL-0.5: {algo: aql, hyperparams: {asymmetry: 0.5}}
claims:
  - title: "1. auto (second version) is not below alpha 0.5 on any of the 4 environments"
    compare: [AQL-auto, AQL-0.5]
    verdicts: {above: held, overlap: held, below: did not hold}
    over_envs: all
  - title: "2a. reported: the second version against the first (auto_asymmetry_1e5, the thesis' configuration)"
    compare: [AQL-auto, {label: AQL-auto, suite: auto_asymmetry_1e5}]
    envs: [dm_control/cheetah-run-v0, BipedalWalker-v3, HalfCheetah-v4]
    verdicts: none
  - title: "2b. reported: auto against the alpha grid's best on cheetah-run (the thesis' configuration)"
    compare: [AQL-auto, {grid: tune_alpha_cheetah_run_1e5/study.db, study: aql-cheetah-run-1e5, alpha: best}]
    envs: [dm_control/cheetah-run-v0]
    verdicts: none
  - title: "2c. reported: alpha 0.5 at the package's defaults against DDPG-GN (the thesis' configuration)"
    compare: [AQL-0.5, {label: DDPG-GN, suite: chapter3_ablations_1e5}]
    envs: [dm_control/cheetah-run-v0, BipedalWalker-v3, HalfCheetah-v4]
    verdicts: none
figures:
  - {file: curves.png, curves: [AQL-auto, AQL-0.5], title: "asymmetry='auto' (second version) and alpha 0.5"}
  - {file: alpha.png, logged: train/asymmetry, labels: [AQL-auto], hlines: [0.5], ylim: [0, 1], table: [train/q_bias], at: [30000, 60000, 100000]}
