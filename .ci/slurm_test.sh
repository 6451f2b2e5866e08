#!/usr/bin/env bash
# The SLURM test (issue 12): a real single-node SLURM cluster (Debian's slurm-wlm and munge,
# no accounting), the tiny workflow of tests/slurm run through profiles/slurm, and checks that
# every non-local job ran inside a SLURM job and that the outputs equal a local run's
# (tests/slurm/compare.py). Stops the daemons it started. Run from .ci/run; by hand:
#   sudo bash .ci/slurm_test.sh     (about 2-3 minutes)
# Without apt-get or root, or beside a real SLURM configuration in /etc/slurm, it prints SKIPPED
# and why, and exits 0.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT="$PWD"
PYTHON="${PYTHON:-$ROOT/.venv/bin/python}"
start=$(date +%s)

# shellcheck source=tests/slurm/cluster.sh
source tests/slurm/cluster.sh
if [ "$(id -u)" -ne 0 ]; then
    echo "slurm test: SKIPPED: needs root (it starts munged, slurmctld and slurmd);" \
        "nothing about SLURM was tested"
    exit 0
fi
if ! slurm_install; then
    echo "slurm test: SKIPPED: could not install slurm-wlm and munge with apt-get" \
        "(no apt-get here); nothing about SLURM was tested"
    exit 0
fi
if ! "$PYTHON" -c "import snakemake_executor_plugin_slurm" 2>/dev/null; then
    "$PYTHON" -m pip install --quiet -e ".[slurm]"
fi

WORK="$(mktemp -d /tmp/intrashape-slurm.XXXXXX)"
local_run=""
cleanup() {
    if [ -n "$local_run" ] && kill -0 "$local_run" 2>/dev/null; then
        kill "$local_run" 2>/dev/null || true
        wait "$local_run" 2>/dev/null || true
    fi
    slurm_stop
    if [ "${KEEP_SLURM_TEST:-}" = "" ]; then rm -rf "$WORK"; else echo "kept $WORK"; fi
}
trap cleanup EXIT
status=0
slurm_start "$WORK/cluster" || status=$?
if [ "$status" -eq 2 ]; then
    echo "slurm test: SKIPPED: this machine has a SLURM configuration of its own; nothing" \
        "about SLURM was tested"
    exit 0
elif [ "$status" -ne 0 ]; then
    echo "slurm test: FAILED: the test cluster did not start"
    exit 1
fi
echo "slurm test: cluster up ($(sinfo -h -o '%P %D node(s) %c CPUs %m MB'))"

run() {  # run DIR ARGS...: the tiny workflow in DIR
    local dir="$1"
    shift
    mkdir -p "$dir"
    "$PYTHON" -m snakemake --snakefile "$ROOT/Snakefile" --directory "$dir" \
        --configfile "$ROOT/tests/slurm/config.yaml" "$@" >"$dir.log" 2>&1 || {
        echo "slurm test: FAILED: snakemake $*; the end of $dir.log:"
        tail -40 "$dir.log"
        find "$dir/.snakemake/slurm_logs" -name '*.log' -exec tail -20 {} + 2>/dev/null || true
        return 1
    }
}

# The local reference run goes alongside the SLURM run: that one mostly waits on the queue.
t0=$(date +%s)
run "$WORK/local" --cores 2 &
local_run=$!
# The shipped profiles, as a user runs them on a cluster without accounting; --cores 2 because
# this cluster has 2 CPUs (it caps a batch of per-sample jobs at 2 cores, run 2 at a time), and
# the first status check 2 s after a submission instead of 10, to keep CI short.
run "$WORK/slurm" --workflow-profile "$ROOT/profiles/slurm" \
    --profile "$ROOT/profiles/slurm-noaccounting" --cores 2 \
    --slurm-init-seconds-before-status-checks 2
t1=$(date +%s)
wait "$local_run"
"$PYTHON" tests/slurm/compare.py "$WORK/local" "$WORK/slurm"
echo "slurm test: passed; SLURM run $((t1 - t0)) s (beside the local run)," \
    "whole test $(($(date +%s) - start)) s"
