# Thesis figs 3.3-3.5 outside Navigation, at the figures' budget (1e5 steps; the thesis 12 seeds, this suite 3):
# DMC (cheetah-run), MuJoCo (HalfCheetah-v4), Box2D (BipedalWalker-v3). Each variant keeps its algorithm's own
# learning_starts (10000) and the thesis configuration of its zoo YAML entry; only the named settings change.
#   TD2         twin critics, target network, no normalization (critic_norm=None)
#   TD2-LN      the same with LayerNorm critics
#   TD2-GN      TD2GN's defaults (GroupNorm, 16 groups at width 256)
#   TD2-GN-noTN GroupNorm critics without target network (tau = 1: the online critic gives the target)
#   DDPG-GN     one GroupNorm critic: AQL with alpha 0.5 (the ordinary squared error)
# 5 x 3 x 3 = 45 runs. The HalfCheetah-v4 TD2-GN runs are reused from mujoco_1e5 (the same command: td2gn's
# HalfCheetah-v4 entry, 1e5 steps, the same evaluation, seeds 0-2; copied by benchmarks/tools/reuse_runs.py, which
# records where each came from in its run.json). Nothing else is reused.
#
# Verdict rules, fixed before the first run. "Interval" = the 95% bootstrap interval of the final-score IQM over
# the 3 seeds (sb3-stabq report); "above"/"below" = the whole interval lies above/below the other's.
# 1. fig 3.3, "GroupNorm is more effective than LayerNorm over DMC, MuJoCo and Box2D": per environment, TD2-GN
#    against TD2-LN: held if TD2-GN's interval is above, did not hold if below, cannot tell if they overlap.
#    Over all three: held if held in at least one environment and did not hold in none; did not hold if it did
#    not hold in at least one and held in none; cannot tell otherwise.
# 2. fig 3.4, "GroupNorm enables learning without target networks": per environment, held if TD2-GN-noTN's
#    final interval lies above the interval of its own IQM at the first evaluation (1e4 steps, before learning),
#    did not hold if not. Reported beside it: TD2-GN-noTN against TD2 (no normalization, with target network).
# 3. fig 3.4, "the best results come with both (normalization and target network)": per environment, TD2-GN
#    against TD2-GN-noTN with the rule of claim 1.
# 4. fig 3.4, "one critic (DDPG) is sometimes better in DMC, worse in MuJoCo and Box2D": DDPG-GN against TD2-GN.
#    cheetah-run: held if DDPG-GN's interval is above, did not hold if below, cannot tell otherwise ("sometimes":
#    one DMC task can show it, not refute it, so an overlap or a loss there is read as "not shown on this task").
#    HalfCheetah-v4 and BipedalWalker-v3: held if DDPG-GN's interval is below, did not hold if above, cannot tell
#    if they overlap.
# 5. fig 3.5, "every GroupNorm run retains behaviours with positive returns, unlike the ablations, which are also
#    higher variance": a run retains positive returns if every evaluation from its first positive mean return on
#    is positive and it has one. First half: held if all 9 TD2-GN runs retain positive returns, did not hold if
#    any does not. "Unlike the ablations": held if at least one run of each of TD2, TD2-LN and TD2-GN-noTN fails
#    to (DDPG-GN is not a normalization ablation and is reported only), did not hold if none of them fails.
#    Variance: per environment, the standard deviation over seeds of the final scores, TD2-GN against each
#    ablation; held if TD2-GN's is below every normalization ablation's in at least 2 of the 3 environments.
name: chapter3_ablations_1e5
envs: [dm_control/cheetah-run-v0, BipedalWalker-v3, HalfCheetah-v4]
seeds: 3
budget: {n_timesteps: 100000, eval_freq: 10000, eval_episodes: 10}
algorithms:
  TD2: {algo: td2gn_thesis, hyperparams: {policy_kwargs: "dict(net_arch=[256, 256], n_critics=2, critic_norm=None, actor_norm=None)"}}
  TD2-LN: {algo: td2gn_thesis, hyperparams: {policy_kwargs: "dict(net_arch=[256, 256], n_critics=2, critic_norm='layer', actor_norm=None)"}}
  TD2-GN: {algo: td2gn_thesis}
  TD2-GN-noTN: {algo: td2gn_thesis, hyperparams: {tau: 1.0}}
  DDPG-GN: {algo: aql_thesis, hyperparams: {asymmetry: 0.5}}
# The verdict rules above as data, applied by `sb3-stabq report` (claims.md; sb3_stabq/bench/verdicts.py).
claims:
  - title: "1. fig 3.3, GroupNorm is more effective than LayerNorm (TD2-GN against TD2-LN)"
    compare: [TD2-GN, TD2-LN]
    over_envs: any
  - title: "2. fig 3.4, GroupNorm enables learning without target networks (TD2-GN-noTN, final against its first evaluation)"
    compare: [TD2-GN-noTN, {label: TD2-GN-noTN, at: first}]
    verdicts: {above: held, overlap: did not hold, below: did not hold}
    beside: [[TD2-GN-noTN, TD2]]
  - title: "3. fig 3.4, the best results come with both normalization and a target network (TD2-GN against TD2-GN-noTN)"
    compare: [TD2-GN, TD2-GN-noTN]
    over_envs: any
  - title: "4. fig 3.4, one critic (DDPG-GN) is sometimes better in DMC, worse in MuJoCo and Box2D"
    compare: [DDPG-GN, TD2-GN]
    verdicts: {above: did not hold, overlap: cannot tell, below: held}
    env_verdicts:
      dm_control/cheetah-run-v0: {above: held, overlap: not shown on this task, below: not shown on this task}
  - title: "5a. fig 3.5, every GroupNorm run retains positive returns"
    retains_positive: [TD2-GN]
  - title: "5b. fig 3.5, unlike the normalization ablations (at least one run of each of TD2, TD2-LN, TD2-GN-noTN fails to)"
    each_fails_to_retain: [TD2, TD2-LN, TD2-GN-noTN]
  - title: "5c. fig 3.5, the ablations vary more (TD2-GN's standard deviation of the final scores below every normalization ablation's)"
    lowest_spread: {label: TD2-GN, against: [TD2, TD2-LN, TD2-GN-noTN], at_least: 2}
  - title: "5. reported: runs that retain positive returns, per label (DDPG-GN is not a normalization ablation)"
    retains_positive: [TD2, TD2-LN, TD2-GN, TD2-GN-noTN, DDPG-GN]
    verdicts: none
figures:
  - {file: fig3_3.png, curves: [TD2, TD2-LN, TD2-GN], title: "fig 3.3: normalization"}
  - {file: fig3_4.png, curves: [TD2-GN, TD2-GN-noTN, DDPG-GN, TD2], title: "fig 3.4: target network, critics"}
  - {file: fig3_5.png, seeds: all, labels: [TD2, TD2-LN, TD2-GN, TD2-GN-noTN, DDPG-GN], title: "fig 3.5: every run"}
