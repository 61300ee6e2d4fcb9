#!/usr/bin/env bash
# One shard of a suite per task of a Slurm job array; all tasks share one results folder (on a shared file system).
# `sb3-stabq bench` reads its shard from SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT (counted from
# SLURM_ARRAY_TASK_MIN), so the array's size is the number of shards. Runs are locked and never trained twice;
# resubmitting the same array resumes the suite. The last task to finish writes the report (or: sb3-stabq report).
#
#   sbatch --array=1-8 benchmarks/tools/slurm/bench_array.sbatch zoo_configs/mujoco_small.yml results/mujoco_small
#
# Preemption and time limits: Slurm sends SIGTERM to this script 120 s before it stops the task (--signal), this
# script passes it on to the runner, every zoo run writes a checkpoint and exits, and the task is requeued
# (--requeue; `scontrol requeue` of this task where the time limit, not a preemption, ends it). The requeued task
# starts again once Slurm lets it (AuthInfo's cred_expire + 1 s: 121 s by default) and resumes its runs from their
# checkpoints. Slurm may send the signal up to a minute before the 120 s (sbatch's manual). Exit status 75:
# interrupted, resumable. Tested on a real single-node Slurm 22.05: tests/test_slurm.py.
#
#SBATCH --job-name=sb3-stabq-bench
#SBATCH --cpus-per-task=2
#SBATCH --mem=16G
#SBATCH --time=24:00:00
#SBATCH --output=slurm-%A_%a.out
#SBATCH --open-mode=append
#SBATCH --requeue
#SBATCH --signal=B:TERM@120
set -euo pipefail
suite="${1:?usage: sbatch --array=1-N bench_array.sbatch SUITE.yml RESULTS_FOLDER}"
results="${2:?usage: sbatch --array=1-N bench_array.sbatch SUITE.yml RESULTS_FOLDER}"
# Activate the environment that has sb3-stabq installed, e.g.: source ~/venvs/sb3-stabq/bin/activate
sb3-stabq bench "$suite" --results "$results" --jobs "${SLURM_CPUS_PER_TASK:-1}" &
runner=$!
trap 'kill -TERM "$runner" 2>/dev/null || true' TERM
status=0
wait "$runner" || status=$?
while kill -0 "$runner" 2>/dev/null; do # `wait` returned for the signal: wait for the checkpoints to be written
    status=0
    wait "$runner" || status=$?
done
if [ "$status" -eq 75 ] && [ -n "${SLURM_JOB_ID:-}" ]; then
    # This task alone: in an array, one task's SLURM_JOB_ID is also the array's id, and `scontrol requeue <array id>`
    # requeues every task of the array, running or finished (seen on Slurm 22.05).
    task="${SLURM_ARRAY_JOB_ID:+${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}}"
    task="${task:-$SLURM_JOB_ID}"
    echo "interrupted: requeueing job $task, which resumes its runs from their checkpoints"
    scontrol requeue "$task" || true # already requeued by a preemption
fi
exit "$status"
