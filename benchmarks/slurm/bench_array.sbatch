#!/usr/bin/env bash
# One shard of a suite per task of a Slurm job array; all tasks share one results folder (on a shared file system).
# `sb3-stabq bench` reads its shard from SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT (counted from
# SLURM_ARRAY_TASK_MIN), so the array's size is the number of shards. Runs are locked and never trained twice;
# resubmitting the same array resumes the suite. The last task to finish writes the report (or: sb3-stabq report).
#
#   sbatch --array=1-8 benchmarks/slurm/bench_array.sbatch zoo_configs/mujoco_small.yml results/mujoco_small
#
#SBATCH --job-name=sb3-stabq-bench
#SBATCH --cpus-per-task=2
#SBATCH --mem=16G
#SBATCH --time=24:00:00
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
suite="${1:?usage: sbatch --array=1-N bench_array.sbatch SUITE.yml RESULTS_FOLDER}"
results="${2:?usage: sbatch --array=1-N bench_array.sbatch SUITE.yml RESULTS_FOLDER}"
# Activate the environment that has sb3-stabq installed, e.g.: source ~/venvs/sb3-stabq/bin/activate
sb3-stabq bench "$suite" --results "$results" --jobs "${SLURM_CPUS_PER_TASK:-1}"
