# Which levers make TD2GN's out-of-the-box configuration learn faster at 1e5 steps (issue 34), measured side by side
# with SB3 TD3 and SAC (the RL Zoo's tuned hyperparameters) and sb3-contrib CrossQ. The chapter-3 protocol: 1e5
# steps, 3 seeds, 10 deterministic evaluation episodes every 1e4 steps, each algorithm's own learning_starts.
#
# 1. Screen: one lever at a time on top of the thesis configuration (TD2GN's zoo entry, `Thesis`), on
#    HalfCheetah-v4, dm_control/cheetah-run-v0 and BipedalWalker-v3:
#      ActorGN   GroupNorm after every hidden layer of the actor too (16 groups at width 256), as the thesis author's
#                code does with --actor-groups 16; the thesis' text (section 3.2) normalizes the critic only
#      LR1e-3    learning_rate 1e-3 (the zoo's tuned TD3) instead of 3e-4
#      Noise0.1  exploration noise 0.1 and a noise-free actor loss (actor_noise 0), TD3's, instead of 0.2 and 0.2
#      Tau0.02   tau 0.02 instead of 0.005: the target critic's half-life falls from 138 to 34 gradient steps. Without
#                a target network (tau 1) BipedalWalker-v3 learned (290 [287, 292] against 21 [-29, 98]) but
#                HalfCheetah-v4 fell (2918 against 5039, chapter3_ablations_1e5); 0.02 is the RL Zoo's tuned tau of
#                SAC on BipedalWalker-v3, a step towards the former that keeps a target network
#    Thesis's runs on the three screen environments are those of chapter3_ablations_1e5's TD2-GN (the same command;
#    copied by benchmarks/tools/reuse_runs.py, which records where each came from in its run.json). Those of
#    cheetah-run and BipedalWalker-v3 train bitwise as 54a87e6 does; those of HalfCheetah-v4 (mujoco_1e5's, trained
#    before b077860) do not (benchmarks/tools/same_training.py c29b66b:td2gn 54a87e6:td2gn: 18 of 18 tensors differ):
#    the same configuration, other arithmetic.
#
# 2. Rule, fixed before the first run. "Interval" = the 95% stratified-bootstrap interval of the final-score IQM over
#    the 3 seeds (sb3-stabq report); "below" = the whole interval lies below the other's. A lever is kept if its final
#    IQM is above Thesis's on at least 2 of the 3 screen environments and its interval lies below Thesis's on none.
#    `Chosen` is all kept levers together (their hyperparameters merged; none of the four overlaps another); if none
#    is kept, `Chosen` is Thesis, and no Chosen runs are added (Thesis's are read as Chosen's).
#
# 3. Confirmation: `Chosen` (added to this file once the screen is read, by the rule above and nothing else),
#    `Thesis`, `TD3`, `SAC` and `CrossQ` on the three screen environments and Walker2d-v4, which the screen never sees.
#      TD3, SAC  the zoo's entries (identical to mujoco_1e5's on HalfCheetah-v4, whose runs are reused). The zoo has
#                no entry for DMC tasks: on cheetah-run each gets its HalfCheetah-v4 entry (the same robot class),
#                with the DMC observations flattened as TD2GN's DMC entries do
#      CrossQ    sb3-contrib's defaults (critic [1024, 1024], lr 1e-3, learning_starts 100, policy_delay 3) on every
#                environment: the zoo's MuJoCo entry (critic [2048, 2048]) runs at 1.8 steps/s here (15 h per run),
#                the defaults at 5.8 steps/s (4.8 h per run, 58 core-hours for the 12 runs), both over the 3 hours a
#                run may take here; measured on quiet cores, HalfCheetah-v4, one thread, 300 steps after warm-up.
#                The zoo's `default` entry for crossq is exactly these defaults; its tuned entries are overridden
#                back to them below.
#    Reading, per environment: Chosen against each of TD3, SAC, CrossQ and Thesis: above / overlap / below (the
#    intervals). Targets: Chosen not below TD3 on any of the 4 environments, and above Thesis (its IQM above and its
#    interval not below) on at least 2 of the 4; stretch: Chosen's interval not below CrossQ's wherever CrossQ ran.
#
# The thesis configuration's zoo name is td2gn_thesis since TD2GN's defaults became Chosen's (the rule's outcome,
# issue 34 item 2); until then it was td2gn, which trained the same (benchmarks/tools/same_training.py, bitwise).
#
# Checkpoints every 1e4 steps: a CrossQ run outlasts a work session. Labels are trained in the order
# screen -> Chosen, Thesis, TD3, SAC -> the rest of Noise0.1 -> CrossQ (`sb3-stabq bench ... --labels`), so that the
# screen is read first and the confirmation comes before the longest runs.
name: recipe_1e5
envs: [HalfCheetah-v4, dm_control/cheetah-run-v0, BipedalWalker-v3, Walker2d-v4]
seeds: 3
budget: {n_timesteps: 100000, eval_freq: 10000, eval_episodes: 10, checkpoint_freq: 10000}
algorithms:
  Thesis: {algo: td2gn_thesis}
  ActorGN:
    algo: td2gn_thesis
    envs: [HalfCheetah-v4, dm_control/cheetah-run-v0, BipedalWalker-v3]
    hyperparams: {policy_kwargs: "dict(net_arch=[256, 256], n_critics=2, critic_norm='group', actor_norm='group')"}
  LR1e-3:
    algo: td2gn_thesis
    envs: [HalfCheetah-v4, dm_control/cheetah-run-v0, BipedalWalker-v3]
    hyperparams: {learning_rate: 0.001}
  Noise0.1:
    algo: td2gn_thesis
    envs: [HalfCheetah-v4, dm_control/cheetah-run-v0, BipedalWalker-v3]
    hyperparams: {exploration_noise: 0.1, actor_noise: 0.0}
  Tau0.02:
    algo: td2gn_thesis
    envs: [HalfCheetah-v4, dm_control/cheetah-run-v0, BipedalWalker-v3]
    hyperparams: {tau: 0.02}
  # Added when the screen was read, by rule 2 alone: ActorGN, LR1e-3 and Tau0.02 kept, Noise0.1 not (claims.md).
  # Their hyperparameters merged; the package's defaults since (`--algo td2gn` trains the same).
  Chosen:
    algo: td2gn_thesis
    hyperparams:
      learning_rate: 0.001
      tau: 0.02
      policy_kwargs: "dict(net_arch=[256, 256], n_critics=2, critic_norm='group', actor_norm='group')"
  TD3:
    algo: td3
    env_hyperparams:
      dm_control/cheetah-run-v0:
        learning_starts: 10000
        noise_type: normal
        noise_std: 0.1
        train_freq: 1
        gradient_steps: 1
        learning_rate: 0.001
        batch_size: 256
        policy_kwargs: "dict(net_arch=[400, 300])"
        env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation
  SAC:
    algo: sac
    env_hyperparams:
      dm_control/cheetah-run-v0:
        learning_starts: 10000
        env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation
  CrossQ:
    algo: crossq
    env_hyperparams:
      HalfCheetah-v4: &crossq-defaults
        learning_rate: 0.001
        buffer_size: 1000000
        learning_starts: 100
        gamma: 0.99
        policy_delay: 3
        policy_kwargs: "dict(net_arch=dict(pi=[256, 256], qf=[1024, 1024]))"
      Walker2d-v4: *crossq-defaults
      BipedalWalker-v3: *crossq-defaults
      dm_control/cheetah-run-v0:
        env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation
# Rule 2 as data, applied by `sb3-stabq report` (claims.md; sb3_stabq/bench/verdicts.py), written before the screen
# was read (4 of its 36 runs had finished). "higher": the intervals overlap and the lever's IQM is the higher one.
# Chosen's claims (the targets of 3.) were added with Chosen, before any of its runs.
claims:
  - title: "keep ActorGN: its IQM above Thesis's on at least 2 of the 3 screen environments, its interval below on none"
    compare: [ActorGN, Thesis]
    envs: &screen [HalfCheetah-v4, dm_control/cheetah-run-v0, BipedalWalker-v3]
    verdicts: &keep {above: held, higher: held, lower: cannot tell, below: did not hold}
    over_envs: {at_least: 2}
  - title: "keep LR1e-3: its IQM above Thesis's on at least 2 of the 3 screen environments, its interval below on none"
    compare: [LR1e-3, Thesis]
    envs: *screen
    verdicts: *keep
    over_envs: {at_least: 2}
  - title: "keep Noise0.1: its IQM above Thesis's on at least 2 of the 3 screen environments, its interval below on none"
    compare: [Noise0.1, Thesis]
    envs: *screen
    verdicts: *keep
    over_envs: {at_least: 2}
  - title: "keep Tau0.02: its IQM above Thesis's on at least 2 of the 3 screen environments, its interval below on none"
    compare: [Tau0.02, Thesis]
    envs: *screen
    verdicts: *keep
    over_envs: {at_least: 2}
  - title: "Chosen not below TD3 on any of the 4 environments"
    compare: [Chosen, TD3]
    verdicts: &not-below {above: held, overlap: held, below: did not hold}
    over_envs: all
  - title: "Chosen above Thesis (its IQM above and its interval not below) on at least 2 of the 4 environments"
    compare: [Chosen, Thesis]
    verdicts: {above: held, higher: held, lower: not shown, below: not shown}
    over_envs: {at_least: 2}
  - title: "stretch: Chosen's interval not below CrossQ's wherever CrossQ ran"
    compare: [Chosen, CrossQ]
    verdicts: *not-below
    over_envs: all
  - title: "Reported, no target: Chosen against SAC"
    compare: [Chosen, SAC]
    verdicts: none
figures:
  - {file: screen.png, curves: [Thesis, ActorGN, LR1e-3, Noise0.1, Tau0.02], title: "the screen: one lever at a time"}
  - {file: contenders.png, curves: [Thesis, TD3, SAC, CrossQ], title: "TD2GN's thesis configuration and the contenders"}
  - {file: chosen.png, curves: [Chosen, Thesis, TD3, SAC, CrossQ], title: "Chosen (the package's defaults) and the contenders"}
