# Which way of spending more compute per environment step makes TD2GN's defaults learn faster at 1e5 steps (issue
# 61): a bigger critic (thesis chapter 2, table 2.1), more gradient steps per environment step, or no target network,
# measured side by side with SB3 TD3 and SAC (the RL Zoo's tuned hyperparameters) and, on the held-out Walker2d-v4,
# with recipe_1e5's sb3-contrib CrossQ runs. The chapter-3 protocol: 1e5 steps, 3 seeds, 10 deterministic evaluation
# episodes every 1e4 steps, each algorithm's own learning_starts; every label in fp32.
#
# 1. Screen on table 2.1's domains, HalfCheetah-v4, Ant-v4 and Humanoid-v4; each lever on top of `Chosen`, the
#    package's defaults (recipe_1e5's Chosen, written as it was there so that its HalfCheetah-v4 and Walker2d-v4 runs
#    are the same command and are reused: benchmarks/tools/reuse_runs.py records where each came from; `--algo td2gn`
#    trains the same, benchmarks/tools/same_training.py):
#      Residual  the residual GroupNorm critic of thesis section 2.2 (fig. 2.1), 2 blocks (table 2.1's best), at
#                widths (512, 512) instead of the thesis' (2048, 1024): 16x fewer FLOPs per block, the width of
#                SimbaV2's and BRO's critics, and a run that fits in a work session here; the actor stays [256, 256]
#      UTD2      2 gradient steps per environment step (gradient_steps 2; SimbaV2's update-to-data ratio)
#      NoTarget  tau 1.0: no target network, which the GroupNorm critic allows (thesis fig. 3.4) and CrossQ does
#                without; it costs less per step, not more. recipe_1e5 moved tau from 0.005 to 0.02 only
#    TD3 and SAC are the zoo's entries (the same as recipe_1e5's, whose HalfCheetah-v4 and Walker2d-v4 runs are
#    reused); AQL is the zoo's aql entry (alpha 0.7 on Ant-v4 and Humanoid-v4, never measured before), reported only.
#
# 2. Rule, fixed before the first run. "Interval" = the 95% stratified-bootstrap interval of the final-score IQM over
#    the 3 seeds (sb3-stabq report); "below" = the whole interval lies below the other's. A lever is kept if its final
#    IQM is above Chosen's on at least 2 of the 3 screen environments and its interval lies below Chosen's on none.
#    If more than one lever is kept, `Scaled` (all kept levers together, their hyperparameters merged; none of the
#    three overlaps another) is added to this file, by this rule and nothing else, and trains on all 4 environments.
#
# 3. Held out: Walker2d-v4, which the screen never sees. Every lever trains there too. The best kept configuration
#    (Scaled if it exists, else the one kept lever, else Chosen) is read against recipe_1e5's CrossQ there: the
#    stretch is that its interval is not below CrossQ's, and its IQM at or above published CrossQ's on at least 2 of
#    the 4 environments. Its claims against these published curves are added with it, before its runs: anchors (other
#    code, other seeds), not verdicts. The mean over seeds (10; 5 for BRO) at 1e5 steps of each seed's curve in the
#    SimbaV2 authors' released files (GitHub dojeon-ai/SimbaV2, results/baseline/{sac,crossq,simbaV2_utd2,
#    bro_utd10}.csv), MuJoCo v4:
#                      SAC   CrossQ  SimbaV2 (UTD 2)  BRO (RR 10)
#      HalfCheetah-v4  6156  8112    7328             8330
#      Ant-v4           747  2299    3881             1876
#      Humanoid-v4      632  2603    1329              830
#      Walker2d-v4      690  3914    3023              410
#
# 4. Cost beside score: every run records its wall-clock and its torch threads; summary.md's core-hours are their
#    product. Residual's runs train with 2 threads on one lane of 2 cores (`threads: 2`, queue.sh 1): its update is
#    at 0.84-0.92 of the fp32 matmul bound on one thread (105-108 ms, benchmarks/measure/throughput.py), which would
#    make a run about 3 h, longer than a work session; 2 threads halve the update (50 ms) for the same core-hours,
#    and a run finishes in the session it starts in, without carrying its checkpoint through the repository.
#    Every other label: one thread per run, two lanes.
#
# Checkpoints every 1e4 steps. Labels are trained in the order Chosen, NoTarget -> TD3, SAC -> UTD2 -> Residual ->
# AQL (`sb3-stabq bench ... --labels`), so that the cheap levers are read first.
name: scaling_1e5
envs: [HalfCheetah-v4, Ant-v4, Humanoid-v4, Walker2d-v4]
seeds: 3
budget: {n_timesteps: 100000, eval_freq: 10000, eval_episodes: 10, checkpoint_freq: 10000}
algorithms:
  Chosen:
    algo: td2gn_thesis
    hyperparams: &chosen
      learning_rate: 0.001
      tau: 0.02
      policy_kwargs: "dict(net_arch=[256, 256], n_critics=2, critic_norm='group', actor_norm='group')"
  Residual:
    algo: td2gn_thesis
    threads: 2
    hyperparams:
      <<: *chosen
      policy_kwargs: "dict(net_arch=[256, 256], n_critics=2, critic_norm='group', actor_norm='group', critic_arch='residual', n_blocks=2, residual_widths=(512, 512))"
  UTD2:
    algo: td2gn_thesis
    hyperparams:
      <<: *chosen
      gradient_steps: 2
  NoTarget:
    algo: td2gn_thesis
    hyperparams:
      <<: *chosen
      tau: 1.0
  TD3: {algo: td3}
  SAC: {algo: sac}
  AQL: {algo: aql, envs: [Ant-v4, Humanoid-v4]}
# Rule 2 as data, applied by `sb3-stabq report` (claims.md; sb3_stabq/bench/verdicts.py), written before any run.
# "higher": the intervals overlap and the lever's IQM is the higher one.
claims:
  - title: "keep Residual: its IQM above Chosen's on at least 2 of the 3 screen environments, its interval below on none"
    compare: [Residual, Chosen]
    envs: &screen [HalfCheetah-v4, Ant-v4, Humanoid-v4]
    verdicts: &keep {above: held, higher: held, lower: cannot tell, below: did not hold}
    over_envs: {at_least: 2}
  - title: "keep UTD2: its IQM above Chosen's on at least 2 of the 3 screen environments, its interval below on none"
    compare: [UTD2, Chosen]
    envs: *screen
    verdicts: *keep
    over_envs: {at_least: 2}
  - title: "keep NoTarget: its IQM above Chosen's on at least 2 of the 3 screen environments, its interval below on none"
    compare: [NoTarget, Chosen]
    envs: *screen
    verdicts: *keep
    over_envs: {at_least: 2}
  - title: "table 2.1's direction at 1e5 steps and width 512: Residual's interval above Chosen's on HalfCheetah, Ant and Humanoid"
    compare: [Residual, Chosen]
    envs: *screen
    over_envs: all
  - title: "held out: Residual's interval not below recipe_1e5's CrossQ on Walker2d-v4"
    compare: [Residual, {label: CrossQ, suite: recipe_1e5}]
    envs: &held-out [Walker2d-v4]
    verdicts: &not-below {above: held, overlap: held, below: did not hold}
  - title: "held out: UTD2's interval not below recipe_1e5's CrossQ on Walker2d-v4"
    compare: [UTD2, {label: CrossQ, suite: recipe_1e5}]
    envs: *held-out
    verdicts: *not-below
  - title: "held out: NoTarget's interval not below recipe_1e5's CrossQ on Walker2d-v4"
    compare: [NoTarget, {label: CrossQ, suite: recipe_1e5}]
    envs: *held-out
    verdicts: *not-below
  - title: "held out: Chosen's interval not below recipe_1e5's CrossQ on Walker2d-v4 (recipe_1e5: below)"
    compare: [Chosen, {label: CrossQ, suite: recipe_1e5}]
    envs: *held-out
    verdicts: *not-below
  - title: "Reported, no target: Chosen against TD3"
    compare: [Chosen, TD3]
    verdicts: none
  - title: "Reported, no target: Chosen against SAC"
    compare: [Chosen, SAC]
    verdicts: none
  - title: "Reported, no target: AQL (alpha 0.7) against Chosen"
    compare: [AQL, Chosen]
    envs: [Ant-v4, Humanoid-v4]
    verdicts: none
figures:
  - {file: screen.png, curves: [Chosen, Residual, UTD2, NoTarget], title: "the screen: one lever at a time on the defaults"}
  - {file: contenders.png, curves: [Chosen, TD3, SAC, AQL], title: "the defaults and the contenders"}
  - {file: cost.png, cost: [Chosen, Residual, UTD2, NoTarget, TD3, SAC, AQL], other_suites: {recipe_1e5: [CrossQ]}, title: "what a run buys: final score against its core-hours"}
