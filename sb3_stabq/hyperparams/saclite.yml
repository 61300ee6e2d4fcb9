# RL Zoo hyperparameters for SACLite (sb3-stabq). Every entry merges the package's defaults below (`<<: *defaults`,
# the same values as SACLite's class defaults), so that a run's config.yml records what it trained with; an entry's
# own keys override them. An entry sets the budget (thesis: 1e6 steps for MuJoCo, DMC and Box2D; 1e5 for
# Navigation) and what differs. GroupNorm's groups follow the thesis' rule (16 for width 256;
# sb3_stabq.networks.layers.group_count).
#
# The thesis' configuration (section 3.2): lr 3e-4, batch 256, buffer 1e6, learning_starts 1e4, gamma 0.99, tau
# 0.005, [256, 256] with GroupNorm(16) critics and an actor without normalization. `--algo saclite_thesis` reads these
# same entries on it instead (saclite_thesis.py beside this file); the suites committed before the defaults changed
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
  ent_coef: 'auto'
  target_entropy: 'auto'
  policy_kwargs: "dict(net_arch=[256, 256], n_critics=2, critic_norm='group', actor_norm=None)"

# The package's defaults: the thesis' configuration with TD2GN's levers, which benchmarks/results/saclite_recipe_1e5
# kept for SACLite too (docs/modules/saclite.md, "Defaults"): learning rate 1e-3, tau 0.02, and GroupNorm after the
# actor's hidden layers too.
package-defaults: &defaults
  <<: *thesis
  learning_rate: !!float 1e-3
  tau: 0.02
  policy_kwargs: "dict(net_arch=[256, 256], n_critics=2, critic_norm='group', actor_norm='group')"

# Any environment without an entry of its own (the zoo reads `default`): the package's one configuration for every
# task, at its MuJoCo/DMC/Box2D budget of 1e6 steps. Box action spaces only; a discrete one is refused.
default:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'

# ent_coef 'auto' (thesis ch. 2 uses automatic tuning unless stated; table 2.3 also reports a fixed 1e-7).
# quick check: solves Pendulum within about 1e4 steps
Pendulum-v1:
  <<: *defaults
  n_timesteps: !!float 2e4
  policy: 'MlpPolicy'
  learning_starts: 1000

HalfCheetah-v4:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'

HalfCheetah-v5:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'

Hopper-v4:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'

Hopper-v5:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'

Walker2d-v4:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'

Walker2d-v5:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'

Ant-v4:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'

Ant-v5:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'

Humanoid-v4:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'

Humanoid-v5:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'

BipedalWalker-v3:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy
dm_control/acrobot-swingup-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy
dm_control/finger-turn_hard-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy
dm_control/hopper-hop-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy
dm_control/fish-swim-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy
dm_control/cheetah-run-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy
dm_control/walker-run-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy
dm_control/quadruped-run-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy
dm_control/swimmer-swimmer15-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy
dm_control/humanoid-stand-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy
dm_control/humanoid-run-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy
dm_control/dog-run-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation

# DMC (thesis tables 2.3 / 3.1) through shimmy; observations flattened to float32 for MlpPolicy
dm_control/humanoid_CMU-run-v0:
  <<: *defaults
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  env_wrapper: sb3_stabq.envs.dmc.FlattenFloat32Observation

# Navigation-ND (thesis 3.2, fig. 3.1: 1e5 steps)
Navigation1D-v0:
  <<: *defaults
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'

Navigation2D-v0:
  <<: *defaults
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'

Navigation5D-v0:
  <<: *defaults
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'

Navigation10D-v0:
  <<: *defaults
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'

Navigation20D-v0:
  <<: *defaults
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'

Navigation50D-v0:
  <<: *defaults
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'

Navigation100D-v0:
  <<: *defaults
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'

# Gymnasium-Robotics goal task with HER (needs the 'robotics' extra)
FetchReach-v4:
  <<: *defaults
  n_timesteps: !!float 2e4
  policy: 'MultiInputPolicy'
  learning_starts: 1000
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: "dict(goal_selection_strategy='future', n_sampled_goal=4)"
