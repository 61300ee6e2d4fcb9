# Do the levers that became TD2GN's and AQL's defaults help SACLite too (issue 34, item 3)? SACLite shares TD2GN's
# critics and trails SB3 SAC the same way at 1e5 steps (mujoco_1e5_saclite: 4342 [3869, 4862] against 5218 [4915,
# 5623] on HalfCheetah-v4). All three kept levers apply to it (none of them is TD2GN's exploration noise):
#   SACLite          its zoo entries: the thesis' configuration, SACLite's defaults when the suite ran (lr 3e-4, tau
#                    0.005, actor_norm None; `--algo saclite_thesis` since this suite's rule moved the defaults).
#                    Trained here on both environments: mujoco_1e5_saclite's HalfCheetah-v4 runs have the same
#                    command, but their commit (c064684) does not train SACLite bitwise as today's package does
#                    (benchmarks/tools/same_training.py c064684:saclite ...: all 20 tensors differ), so both labels
#                    train with the same code
#   SACLite-Chosen   the same with recipe_1e5's Chosen levers: learning rate 1e-3, tau 0.02, a GroupNorm actor
# on HalfCheetah-v4 and Walker2d-v4, 3 seeds, the chapter-3 protocol (1e5 steps, 10 deterministic evaluation
# episodes every 1e4 steps). SB3 SAC (the zoo's hyperparameters) is read from recipe_1e5's runs on both.
#
# Rule, fixed before the first run, the screen's of recipe_1e5 on these two environments: SACLite's defaults take
# the levers if SACLite-Chosen's final IQM is above SACLite's on at least 2 of the 2 environments and its 95%
# stratified-bootstrap interval lies below SACLite's on none. Reported, without a verdict: each against SAC.
name: saclite_recipe_1e5
envs: [HalfCheetah-v4, Walker2d-v4]
seeds: 3
budget: {n_timesteps: 100000, eval_freq: 10000, eval_episodes: 10, checkpoint_freq: 10000}
algorithms:
  SACLite: {algo: saclite_thesis}
  SACLite-Chosen:
    algo: saclite
    hyperparams:
      learning_rate: 0.001
      tau: 0.02
      policy_kwargs: "dict(net_arch=[256, 256], n_critics=2, critic_norm='group', actor_norm='group')"
claims:
  - title: "SACLite's defaults take the levers: SACLite-Chosen's IQM above SACLite's on both environments, its interval below on neither"
    compare: [SACLite-Chosen, SACLite]
    verdicts: {above: held, higher: held, lower: cannot tell, below: did not hold}
    over_envs: {at_least: 2}
  - title: "Reported: SACLite-Chosen against SB3 SAC (recipe_1e5)"
    compare: [SACLite-Chosen, {label: SAC, suite: recipe_1e5}]
    verdicts: none
  - title: "Reported: SACLite against SB3 SAC (recipe_1e5)"
    compare: [SACLite, {label: SAC, suite: recipe_1e5}]
    verdicts: none
figures:
  - {file: curves.png, curves: [SACLite, SACLite-Chosen], title: "SACLite with and without the levers"}
