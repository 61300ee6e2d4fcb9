#!/usr/bin/env bash
# Train suites one after another on N lanes (one zoo run per lane, so N cores), each suite in
# benchmarks/results/<suite>:
#
#     nohup setsid benchmarks/tools/queue.sh 2 halfcheetah_1m auto_asymmetry_1e5 chapter3_ablations_1e5 > queue.log 2>&1 &
#
# Every lane runs `sb3-stabq bench zoo_configs/<suite>.yml --jobs 1` for each suite in turn. The runs' locks keep
# two lanes off the same run, so a lane that finds nothing left to start in a suite (the rest finished, or trained by
# the other lane) moves on to the next suite instead of idling until the last run of the first one ends.
# Stop it with `kill -TERM -- -<pid>`: every running run writes a checkpoint and the lanes exit with 75
# ("interrupted, resumable"); the same command resumes. BENCH_ARGS is passed on to every `sb3-stabq bench`
# (e.g. BENCH_ARGS=--restart-lost: train again the runs whose checkpoints did not come with this checkout;
# BENCH_ARGS="--labels A,B": only those labels' runs).
#
# CODE=<commit> trains with the package as it was at that commit (a detached `git worktree` in
# ${TMPDIR:-/tmp}/sb3-stabq-code/<commit>, put first on PYTHONPATH), while the suites and results stay in this
# checkout: the package can then change here while a suite trains without changing what its remaining runs compute.
# Each run records the commit it trained with (run.json "commits").
set -u
lanes=$1
shift
if [ -n "${CODE:-}" ]; then
    code_dir="${TMPDIR:-/tmp}/sb3-stabq-code/$(git rev-parse --verify "$CODE^{commit}")" || exit 2
    if [ ! -d "$code_dir" ]; then
        git worktree add --detach "$code_dir" "$CODE" || exit 2
    fi
    export PYTHONPATH="$code_dir${PYTHONPATH:+:$PYTHONPATH}"
    echo "training with the package of $CODE: $code_dir"
fi
lane() {
    trap 'true' TERM INT  # outlive the runner's checkpoints (a trapped signal waits for the foreground runner)
    for suite in "$@"; do
        sb3-stabq bench "zoo_configs/$suite.yml" --results "benchmarks/results/$suite" --jobs 1 ${BENCH_ARGS:-}
        status=$?
        if [ "$status" -eq 75 ]; then
            exit 75
        fi
        echo "lane $BASHPID: $suite ended with status $status"
    done
}
pids=()
for _ in $(seq "$lanes"); do
    lane "$@" &
    pids+=($!)
    sleep 5  # the first lane claims its run before the next one looks
done
# A signal to this script alone reaches the runners (a second one, as from `kill -- -<pid>`, is ignored by them).
trap 'for pid in "${pids[@]}"; do pkill -TERM -P "$pid"; done' TERM INT
status=0
for pid in "${pids[@]}"; do
    while kill -0 "$pid" 2>/dev/null; do  # `wait` returns early when the trap runs: wait again for the checkpoints
        wait "$pid"
        status=$?
    done
done
exit "$status"
