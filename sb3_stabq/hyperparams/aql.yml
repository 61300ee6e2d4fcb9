# RL Zoo hyperparameters for AQL (sb3-stabq). Every entry merges the package's defaults below (`<<: *defaults`,
# the same values as AQL's class defaults), so that a run's config.yml records what it trained with; an entry's
# own keys override them. An entry sets the budget (thesis: 1e6 steps for MuJoCo, DMC and Box2D; 1e5 for
# Navigation) and what differs. GroupNorm's groups follow the thesis' rule (16 for width 256;
# sb3_stabq.networks.layers.group_count).
#
# The thesis' configuration (section 3.2): lr 3e-4, batch 256, buffer 1e6, learning_starts 1e4, gamma 0.99, tau
# 0.005, [256, 256] with GroupNorm(16) critics and an actor without normalization. `--algo aql_thesis` reads these
# same entries on it instead (aql_thesis.py beside this file); the suites committed before the defaults changed
# name it.
thesis-defaults: &thesis
  learning_rate: !!float 3e-4
  buffer_size: 1000000
  learning_starts: 10000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  exploration_noise: 0.2
  target_policy_noise: 0.2
  target_noise_clip: 0.3
  actor_noise: 0.2
  policy_kwargs: "dict(net_arch=[256, 256], n_critics=1, critic_norm='group', actor_norm=None)"

# The package's defaults: the thesis' configuration with the levers that benchmarks/results/recipe_1e5's screen
# kept (docs/modules/td2gn.md, "Defaults"): learning rate 1e-3, tau 0.02, and GroupNorm after the actor's hidden
# layers too.
package-defaults: &defaults
  <<: *thesis
  learning_rate: !!float 1e-3
  tau: 0.02
  policy_kwargs: "dict(net_arch=[256, 256], n_critics=1, critic_norm='group', actor_norm='group')"

# asymmetry (alpha) comes from thesis table 3.1 where it reports the task; 0.5 (the symmetric loss) elsewhere,
# to be tuned: rl_zoo3 train --algo aql --env ENV -optimize (see README).
# Any environment without an entry of its own (the zoo reads `default`): the package's one configuration for every
# task, at its MuJoCo/DMC/Box2D budget of 1e6 steps. Box action spaces only; a discrete one is refused.
# AQL's default alpha is 0.5, the symmetric loss (DDPG-GN): table 3.1's best or near-best column on MuJoCo and
# Box2D (HalfCheetah-v4 10300 at 0.5); DMC tasks of larger action dimension want more (tune-alpha, or 'auto').
default:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  asymmetry: 0.5

# quick check: solves Pendulum within about 1e4 steps (alpha 0.6, as in tests/test_learning.py)
Pendulum-v1:
  <<: *defaults
  n_timesteps: !!float 2e4
  policy: 'MlpPolicy'
  learning_starts: 1000
  asymmetry: 0.6

# table 3.1: 10300 at 0.5 (10000 at 0.6), the best column
HalfCheetah-v4:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  asymmetry: 0.5

HalfCheetah-v5:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  asymmetry: 0.5

# not in table 3.1: symmetric loss, tune it
Hopper-v4:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  asymmetry: 0.5

Hopper-v5:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  asymmetry: 0.5

# not in table 3.1: symmetric loss, tune it
Walker2d-v4:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  asymmetry: 0.5

Walker2d-v5:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  asymmetry: 0.5

# table 3.1 (1e6 steps, 12 seeds): -161, -117, 437, 1240 at alpha 0.1, 0.2, 0.4, 0.5 and 655 at 0.99; the 0.6-0.9
# cells of the MuJoCo and Box2D rows are garbled in our copy of the thesis. alpha 0.7 here, and for Humanoid and
# BipedalWalker below, rests on what is readable: (1) returns rise monotonically from 0.1 to 0.5 in all three rows;
# (2) 0.99 is worse than 0.5 (this row); (3) section 3.4: MuJoCo and Box2D "needed the highest amount of asymmetry at
# all", i.e. at least the highest best alpha of a DMC task, 0.7 (dog-run). 0.7 is the smallest value that agrees with
# all three. It is read from the thesis' 1e6-step table and text, not measured here (no sweep of these environments
# has run in this repository); tune it: sb3-stabq tune-alpha --algo aql --env Ant-v4 --sampler grid ... (README).
Ant-v4:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  asymmetry: 0.7

# as Ant-v4 (table 3.1 reports v4)
Ant-v5:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  asymmetry: 0.7

# table 3.1 (1e6 steps, 12 seeds): 247, 340, 859, 2550 at alpha 0.1, 0.2, 0.4, 0.5, the 0.6-0.99 cells
# garbled in our copy; alpha 0.7 for the reasons given at Ant-v4 (not measured here: tune it)
Humanoid-v4:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  asymmetry: 0.7

# as Humanoid-v4 (table 3.1 reports v4)
Humanoid-v5:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  asymmetry: 0.7

# table 3.1 (1e6 steps, 12 seeds): -111, -91.4, 124, 168 at alpha 0.1, 0.2, 0.4, 0.5, the 0.6-0.99 cells
# garbled in our copy; alpha 0.7 for the reasons given at Ant-v4 (not measured here: tune it)
BipedalWalker-v3:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  asymmetry: 0.7

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy; table 3.1: 340 at 0.5, the best column
dm_control/acrobot-swingup-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation
  asymmetry: 0.5

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy; table 3.1: 941 at 0.4, the best column
dm_control/finger-turn_hard-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation
  asymmetry: 0.4

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy; not in table 3.1: symmetric loss, tune it
dm_control/hopper-hop-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation
  asymmetry: 0.5

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy; not in table 3.1: symmetric loss, tune it
dm_control/fish-swim-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation
  asymmetry: 0.5

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy; table 3.1: 778 at 0.5, the best column
dm_control/cheetah-run-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation
  asymmetry: 0.5

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy; not in table 3.1: symmetric loss, tune it
dm_control/walker-run-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation
  asymmetry: 0.5

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy; table 3.1: 776 at 0.6, the best column
dm_control/quadruped-run-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation
  asymmetry: 0.6

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy; not in table 3.1: symmetric loss, tune it
dm_control/swimmer-swimmer15-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation
  asymmetry: 0.5

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy; not in table 3.1: symmetric loss, tune it
dm_control/humanoid-stand-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation
  asymmetry: 0.5

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy; table 3.1: 129 at 0.6, the best column
dm_control/humanoid-run-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation
  asymmetry: 0.6

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy; table 3.1: 197 at 0.7, the best column
dm_control/dog-run-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation
  asymmetry: 0.7

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy; not in table 3.1: symmetric loss, tune it
dm_control/humanoid_CMU-run-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation
  asymmetry: 0.5

# Navigation-ND (thesis 3.2, fig. 3.1: 1e5 steps)
Navigation1D-v0:
  <<: *defaults
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  asymmetry: 0.5

Navigation2D-v0:
  <<: *defaults
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  asymmetry: 0.5

Navigation5D-v0:
  <<: *defaults
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  asymmetry: 0.5

Navigation10D-v0:
  <<: *defaults
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  asymmetry: 0.5

Navigation20D-v0:
  <<: *defaults
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  asymmetry: 0.5

Navigation50D-v0:
  <<: *defaults
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  asymmetry: 0.5

Navigation100D-v0:
  <<: *defaults
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  asymmetry: 0.5

# Gymnasium-Robotics goal task with HER (needs the 'robotics' extra)
FetchReach-v4:
  <<: *defaults
  n_timesteps: !!float 2e4
  policy: 'MultiInputPolicy'
  learning_starts: 1000
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: "dict(goal_selection_strategy='future', n_sampled_goal=4)"
  asymmetry: 0.5
