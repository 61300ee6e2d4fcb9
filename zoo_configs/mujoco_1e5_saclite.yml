# SACLite (thesis ch. 2, algorithm 2) as the fourth algorithm of mujoco_1e5: the same tasks, budget, evaluation and
# seeds, so its runs compare with that suite's SAC runs (same machine, same runner). Hyperparameters: its own YAML
# entry unchanged (`hyperparams/saclite.yml`, the thesis defaults; learning_starts 10000 like the other three).
# (The thesis' configuration was SACLite's default then; since saclite_recipe_1e5 it is `--algo saclite_thesis`.)
# 6 runs, about 45 minutes with --jobs 2 here.
# Claim (thesis section 2.1: SACLite was "presented as an empirically-found successor to the SAC algorithm", removing
# the critic's entropy term "resulted in more stable training"): SACLite is at least on par with SB3 SAC.
# Verdict, fixed before the runs, the rule of mujoco_1e5: per environment, on the final-score IQM and its 95%
# bootstrap interval over seeds: held if SACLite's interval is not entirely below the interval of mujoco_1e5's SAC,
# did not hold if it is; with 3 seeds, overlapping intervals are read as 'on par at this budget', not as a win.
name: mujoco_1e5_saclite
envs: [HalfCheetah-v4, Hopper-v4]
seeds: 3
budget: {n_timesteps: 100000, eval_freq: 10000, eval_episodes: 10}
algorithms:
  SACLite: {algo: saclite_thesis}
