# Thesis table 3.1 at its own budget (1M steps), and TD2GN at that budget (issue 22). 6 runs of about 2-2.5 hours each
# on one core; checkpointed every 50k steps, so a run interrupted by the end of a session resumes where it stopped.
#
# References, written down before the runs:
# - Thesis table 3.1, AQL alpha 0.5 on HalfCheetah-v4 after 1M steps: IQM over 12 seeds of 10 rollouts
#   10300 +- 145 (standard error); thesis' mean +- 2 s.e. = [10010, 10590].
# - RL Zoo, benchmark.md of DLR-RM/rl-baselines3-zoo (commit 0088472b8cb622732bdbc4aa3d0d0abde86c67ed; the zoo
#   installed here is rl_zoo3 2.9.2, whose td3.yml HalfCheetah entry it trained with): td3 HalfCheetah-v3, 1M steps,
#   9655.666 +- 969.916 (mean +- std over 150 evaluation episodes of one trained agent; v3, not v4: the same model
#   on the older mujoco-py bindings).
#
# Score: a run's final score is the mean return of its 10 deterministic evaluation episodes at 1M steps; over the 3
# seeds, the IQM and its 95% stratified-bootstrap interval as `sb3-stabq report` computes them (with 3 seeds the IQM
# is their mean, and the interval is crude).
#
# Verdict rules, fixed before the first run:
# 1. Table 3.1's cell (AQL, alpha 0.5): held if our interval overlaps [10010, 10590]; did not hold if it lies
#    entirely below 10010; if it lies entirely above 10590, held (we did better than the thesis).
# 2. TD2GN closes the gap to TD3 at 1M: held if TD2GN's interval reaches 9656 (the zoo's TD3 agent) or lies above
#    it; did not hold if it lies entirely below 9656. The zoo's number is one agent on v3, so "held" reads as "on par
#    with the zoo's agent", not as better than TD3.
# 3. Context, not a verdict: TD2GN's IQM at 1e5 steps in these runs against mujoco_1e5's (5039 [4715, 5232], and
#    TD3's 5586 [5434, 5682] there).
name: halfcheetah_1m
envs: [HalfCheetah-v4]
seeds: 3
budget: {n_timesteps: 1000000, eval_freq: 10000, eval_episodes: 10, checkpoint_freq: 50000}
algorithms:
  AQL-0.5: {algo: aql_thesis, hyperparams: {asymmetry: 0.5}}
  TD2GN: {algo: td2gn_thesis}
# The verdict rules above as data, applied by `sb3-stabq report` (claims.md; sb3_stabq/bench/verdicts.py).
claims:
  - title: "1. thesis table 3.1's cell (AQL, alpha 0.5) reproduces"
    compare: [AQL-0.5, {name: "thesis table 3.1 (10300 +- 2 s.e.)", value: 10300, interval: [10010, 10590]}]
    verdicts: {above: held (above the thesis), overlap: held, below: did not hold}
    over_envs: all
  - title: "2. TD2GN closes the gap to TD3 at 1M (on par with the RL Zoo's TD3 agent)"
    compare: [TD2GN, {name: "RL Zoo TD3 (HalfCheetah-v3, one agent)", value: 9655.666}]
    verdicts: {above: held, overlap: held, below: did not hold}
    over_envs: all
  - title: "3. context, no verdict: TD2GN at 1e5 steps in these runs against mujoco_1e5's"
    compare: [{label: TD2GN, at: 100000}, {label: TD2GN, suite: mujoco_1e5}]
    verdicts: none
    beside: [[{label: TD2GN, at: 100000}, {label: TD3, suite: mujoco_1e5}]]
figures:
  - {file: curves.png, seeds: all, hlines: [10010, 10590, 9655.666], title: "HalfCheetah-v4, 1M steps (lines: the thesis' 10300 +- 2 s.e., the zoo's TD3 9656)"}
