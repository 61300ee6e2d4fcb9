# Does TD2GN learn as well with precision="bf16" as in float32 (issue 37)? bf16 runs the same gradient step under
# bfloat16 autocast: the matrix products take bfloat16 inputs; the weights, their gradients and Adam's moments stay
# float32 (sb3_stabq/update/precision.py). Trained on a CPU that multiplies bfloat16 natively (AVX512-BF16; on one
# without, bf16 is emulated at about 10x the cost, benchmarks/results/bf16_update.md).
#   fp32   TD2GN's defaults (recipe_1e5's Chosen: the thesis' configuration with learning rate 1e-3, tau 0.02 and a
#          GroupNorm actor; `--algo td2gn` trains the same), written as recipe_1e5 writes them so that its
#          HalfCheetah-v4 and dm_control/cheetah-run-v0 runs are reused (benchmarks/tools/reuse_runs.py: the same
#          command; they trained with baf1c11's package, as this suite does, but on the machines of earlier sessions).
#          Trained here on Pendulum-v1 (its zoo entry: learning_starts 1000).
#   bf16   the same with precision="bf16", trained with fbf00f8's package, whose output layers ran in bfloat16
#   bf16-fp32-outputs
#          the same with precision="bf16", trained with the package that runs every output layer in float32
#          (sb3_stabq.networks.layers.float32_output). Added after bf16's first run, Pendulum-v1 seed 0, ended
#          at -1451.4, no evaluation above -1240.7 (fp32's seed 0: -176.2, every evaluation above -177). Its actor
#          had saturated in the first few hundred updates, as fp32's does, and never came back: tanh in bfloat16
#          rounds to exactly 1 from about 3.5 on, where its gradient is exactly 0. bf16's other 8 runs were not
#          trained (the queue passes --labels); the rule below applies to this label, and to bf16 only if all its
#          runs were trained.
# on Pendulum-v1, HalfCheetah-v4 and dm_control/cheetah-run-v0, 3 seeds, the chapter-3 protocol (1e5 steps, 10
# deterministic evaluation episodes every 1e4 steps); the update compiled (compile_update="auto" compiles a learn()
# call of 2e4 training steps or more).
#
# Rule, fixed before the first run (the issue's): learning is equal if bf16's final IQM lies within fp32's 95%
# stratified-bootstrap interval on each of the 3 environments; outside it on any (above or below) it is not. If it
# is equal on all three, the package decides whether precision="auto" (bf16 where the hardware has it) becomes the
# default, and says why in docs/modules/td2gn.md.
name: bf16_1e5
envs: [Pendulum-v1, HalfCheetah-v4, dm_control/cheetah-run-v0]
seeds: 3
budget: {n_timesteps: 100000, eval_freq: 10000, eval_episodes: 10, checkpoint_freq: 10000}
algorithms:
  fp32:
    algo: td2gn_thesis
    hyperparams:
      learning_rate: 0.001
      tau: 0.02
      policy_kwargs: "dict(net_arch=[256, 256], n_critics=2, critic_norm='group', actor_norm='group')"
  bf16:
    algo: td2gn_thesis
    hyperparams:
      learning_rate: 0.001
      tau: 0.02
      policy_kwargs: "dict(net_arch=[256, 256], n_critics=2, critic_norm='group', actor_norm='group')"
      precision: bf16
  bf16-fp32-outputs:
    algo: td2gn_thesis
    hyperparams:
      learning_rate: 0.001
      tau: 0.02
      policy_kwargs: "dict(net_arch=[256, 256], n_critics=2, critic_norm='group', actor_norm='group')"
      precision: bf16
claims:
  - title: "bf16 with float32 output layers learns as fp32: its final IQM lies within fp32's interval on all 3 environments"
    compare: [{label: bf16-fp32-outputs, point: true}, fp32]
    verdicts: {above: "did not hold (above fp32's interval)", overlap: held, below: did not hold}
    over_envs: all
  - title: "Reported: bf16-fp32-outputs' interval against fp32's"
    compare: [bf16-fp32-outputs, fp32]
    verdicts: none
  - title: "bf16 learns as fp32: bf16's final IQM lies within fp32's interval on all 3 environments"
    compare: [{label: bf16, point: true}, fp32]
    verdicts: {above: "did not hold (above fp32's interval)", overlap: held, below: did not hold}
    over_envs: all
  - title: "Reported: bf16's interval against fp32's"
    compare: [bf16, fp32]
    verdicts: none
figures:
  - {file: curves.png, curves: [fp32, bf16-fp32-outputs], title: "TD2GN in float32 and with bfloat16 matrix products"}
