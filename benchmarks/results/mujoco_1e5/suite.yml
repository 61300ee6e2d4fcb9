# TD2GN against SB3's TD3 and SAC with the RL Zoo's tuned hyperparameters on MuJoCo at 1e5 steps (a tenth of the
# thesis' 1e6; 3 seeds, the thesis 12). Each algorithm keeps the learning_starts of its own YAML entry (10000 for all
# three). 18 runs, about 2.5 hours with --jobs 2 here at the measured rates (TD2GN 129, TD3 123, SAC 77 steps/s).
# Claim: TD2GN is at least on par with TD3. Verdict, fixed before the runs: per environment, on the final-score IQM
# and its 95% bootstrap interval over seeds: held if TD2GN's interval is not entirely below TD3's, did not hold if it
# is; with 3 seeds, overlapping intervals are read as 'on par at this budget', not as a win.
name: mujoco_1e5
envs: [HalfCheetah-v4, Hopper-v4]
seeds: 3
budget: {n_timesteps: 100000, eval_freq: 10000, eval_episodes: 10}
algorithms:
  TD2GN: {algo: td2gn_thesis}
  TD3: {algo: td3}
  SAC: {algo: sac}
