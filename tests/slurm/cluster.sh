#!/usr/bin/env bash
# A single-node SLURM cluster in a private folder, for tests: munge and slurm from Debian's
# packages, a slurm.conf with the node line of `slurmd -C`, no accounting, loopback only.
#   source tests/slurm/cluster.sh; slurm_start DIR; ...; slurm_stop
# slurm_start writes the configuration to /etc/slurm/slurm.conf, where srun inside a job looks
# (the jobstep plugin drops SLURM_CONF from the job's environment), refusing to replace one
# that it did not write; it records the pids of the daemons it started, and slurm_stop ends
# exactly those and removes the file again.
SLURM_MARK="# written by intrashape tests/slurm/cluster.sh"
SLURM_ETC=/etc/slurm/slurm.conf

slurm_install() {
    if command -v sbatch >/dev/null && command -v slurmd >/dev/null && command -v munged >/dev/null; then
        return 0
    fi
    if ! command -v apt-get >/dev/null; then
        return 1
    fi
    local sudo=""
    if [ "$(id -u)" -ne 0 ]; then sudo="sudo -n"; fi
    $sudo apt-get update -qq || return 1
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
        slurm-wlm munge >/dev/null || return 1
}

slurm_start() {
    SLURM_DIR="$1"
    mkdir -p "$SLURM_DIR"/{state,spool,log}
    SLURM_DIR="$(cd "$SLURM_DIR" && pwd)"
    local node ctld_port slurmd_port
    node="$(slurmd -C | head -1)"
    ctld_port="${SLURM_TEST_PORT:-16817}"
    slurmd_port="$((ctld_port + 1))"
    # A private munge key and socket: nothing of the machine's own munge is used or changed.
    dd if=/dev/urandom of="$SLURM_DIR/munge.key" bs=1024 count=1 status=none
    chmod 600 "$SLURM_DIR/munge.key"
    munged --force --key-file="$SLURM_DIR/munge.key" --socket="$SLURM_DIR/munge.socket" \
        --pid-file="$SLURM_DIR/munged.pid" --log-file="$SLURM_DIR/log/munged.log" \
        --seed-file="$SLURM_DIR/munge.seed"
    if [ -e "$SLURM_ETC" ] && ! grep -qF "$SLURM_MARK" "$SLURM_ETC"; then
        echo "slurm: $SLURM_ETC exists and is not this test's; not replacing it" >&2
        return 2
    fi
    cat >"$SLURM_DIR/slurm.conf" <<CONF
$SLURM_MARK
ClusterName=intrashape-test
SlurmctldHost=$(hostname -s)(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=$(id -un)
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$SLURM_DIR/munge.socket
CredType=cred/munge
StateSaveLocation=$SLURM_DIR/state
SlurmdSpoolDir=$SLURM_DIR/spool
SlurmctldPidFile=$SLURM_DIR/slurmctld.pid
SlurmdPidFile=$SLURM_DIR/slurmd.pid
SlurmctldLogFile=$SLURM_DIR/log/slurmctld.log
SlurmdLogFile=$SLURM_DIR/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
DefMemPerCPU=1000
MpiDefault=none
ReturnToService=2
SchedulerParameters=sched_interval=1
# Finished jobs stay visible to squeue/scontrol for an hour (the checks read them).
MinJobAge=3600
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
    mkdir -p "$(dirname "$SLURM_ETC")"
    cp "$SLURM_DIR/slurm.conf" "$SLURM_ETC"
    export SLURM_CONF="$SLURM_ETC"
    slurmctld -f "$SLURM_CONF"
    slurmd -f "$SLURM_CONF"
    local k
    for k in $(seq 1 60); do
        if sinfo -h -o %T 2>/dev/null | grep -q idle; then
            return 0
        fi
        sleep 1
    done
    echo "slurm: the node did not become idle; logs:" >&2
    tail -20 "$SLURM_DIR"/log/*.log >&2
    return 1
}

slurm_stop() {
    [ -n "${SLURM_DIR:-}" ] || return 0
    local f pid
    for f in slurmd.pid slurmctld.pid munged.pid; do
        if [ -f "$SLURM_DIR/$f" ]; then
            pid="$(cat "$SLURM_DIR/$f")"
            kill "$pid" 2>/dev/null || true
            for _ in $(seq 1 20); do kill -0 "$pid" 2>/dev/null || break; sleep 0.5; done
        fi
    done
    if [ -e "$SLURM_ETC" ] && grep -qF "$SLURM_MARK" "$SLURM_ETC"; then rm -f "$SLURM_ETC"; fi
}
