#!/usr/bin/env bash
# A single-node SLURM cluster on this machine, for the SLURM workflow test.
#
#   tests/cluster/slurm_up.sh start DIR     install (if missing), configure and start; wait for an idle node
#   tests/cluster/slurm_up.sh stop DIR      stop every daemon started from DIR
#   tests/cluster/slurm_up.sh run DIR -- COMMAND...   start, run COMMAND with SLURM_CONF set, stop on exit
#
# DIR holds slurm.conf, the daemons' state, logs and pid files; the clients find the
# cluster through SLURM_CONF=DIR/slurm.conf (printed by `start`), and /etc/slurm/slurm.conf
# links to it (srun inside a job reads that path; an existing slurm.conf not written
# by this script is never replaced). One node (this
# host, its CPUs), two partitions: `cpu` (default) and `gpu` (no GRES here: the
# test profile sends GPU rules to it without asking for GPUs). No accounting
# database: job states come from squeue, which keeps finished jobs for
# MinJobAge seconds. Needs root (apt-get, munged as the munge user, slurmd).
# Debian packages: slurm-wlm (slurmctld, slurmd, slurm-client) and munge.
set -euo pipefail

cmd=${1:?usage: slurm_up.sh start|stop|run DIR [-- COMMAND...]}
dir=${2:?usage: slurm_up.sh start|stop|run DIR [-- COMMAND...]}
mkdir -p "$dir"
dir=$(cd "$dir" && pwd)
conf=$dir/slurm.conf

log() { echo "slurm_up: $*" >&2; }

install() {
    if command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v munged >/dev/null; then
        return
    fi
    log "installing slurm-wlm and munge (apt-get)"
    export DEBIAN_FRONTEND=noninteractive
    # exit 3: the packages cannot be installed here (the test skips, saying why)
    apt-get update -qq >/dev/null || { log "apt-get update failed"; exit 3; }
    apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null || { log "apt-get install failed"; exit 3; }
}

start_munge() {
    if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
        return  # a munged already answers
    fi
    mkdir -p /etc/munge /run/munge /var/lib/munge /var/log/munge
    if [ ! -s /etc/munge/munge.key ]; then
        if command -v mungekey >/dev/null; then mungekey --create --keyfile=/etc/munge/munge.key --force
        else dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none; fi
    fi
    chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge
    chmod 0700 /etc/munge /var/lib/munge /var/log/munge
    chmod 0400 /etc/munge/munge.key
    chmod 0755 /run/munge
    runuser -u munge -- /usr/sbin/munged
    for _ in $(seq 50); do munge -n </dev/null >/dev/null 2>&1 && return; sleep 0.1; done
    log "munged did not start"; exit 1
}

write_conf() {
    local host cpus mem
    host=$(hostname -s)
    cpus=$(nproc)
    mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 1024 ))
    mkdir -p "$dir/ctld" "$dir/d" "$dir/log"
    cat > "$conf" <<EOF
# written by tests/cluster/slurm_up.sh: one node, no accounting
ClusterName=orbsfm-test
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$dir/ctld
SlurmdSpoolDir=$dir/d
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldPort=6917
SlurmdPort=6918
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
ReturnToService=2
# finished jobs stay in squeue for 10 minutes: the executor reads their states there
MinJobAge=600
SchedulerParameters=defer_batch
SlurmdParameters=config_overrides
InactiveLimit=0
KillWait=5
Waittime=0
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=cpu Nodes=$host Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
PartitionName=gpu Nodes=$host MaxTime=INFINITE State=UP OverSubscribe=NO
EOF
}

start() {
    install
    start_munge
    stop_daemons 2>/dev/null || true
    # a test cluster left by an earlier run (another DIR) holds the ports: stop it too
    pkill -f "^slurm(ctld|d) -f .*/slurm.conf" 2>/dev/null && sleep 1 || true
    write_conf
    # the SLURM executor clears SLURM_* variables inside its jobs, so srun there reads the
    # default path: point it at this cluster (never over a slurm.conf that is not ours)
    mkdir -p /etc/slurm
    if [ -e /etc/slurm/slurm.conf ] && ! grep -q "written by tests/cluster/slurm_up.sh" /etc/slurm/slurm.conf; then
        log "/etc/slurm/slurm.conf belongs to another cluster: not starting a test cluster over it"; exit 1
    fi
    ln -sfn "$conf" /etc/slurm/slurm.conf
    export SLURM_CONF=$conf
    slurmctld -f "$conf" -i
    slurmd -f "$conf"
    log "slurmctld and slurmd started (logs in $dir/log)"
    for _ in $(seq 150); do
        if sinfo -h -o '%T' 2>/dev/null | grep -qx idle; then
            log "node idle; export SLURM_CONF=$conf"
            echo "$conf"
            return
        fi
        scontrol update nodename="$(hostname -s)" state=resume >/dev/null 2>&1 || true
        sleep 0.2
    done
    log "the node did not come up idle: $(sinfo 2>&1 | tail -2)"
    tail -5 "$dir/log/slurmctld.log" "$dir/log/slurmd.log" >&2 || true
    exit 1
}

stop_daemons() {
    local pidfile pid
    for pidfile in "$dir/slurmd.pid" "$dir/slurmctld.pid"; do
        [ -s "$pidfile" ] || continue
        pid=$(cat "$pidfile")
        kill "$pid" 2>/dev/null || true
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        rm -f "$pidfile"
    done
}

case "$cmd" in
    start) start ;;
    stop) stop_daemons ;;
    run)
        shift 2
        [ "${1:-}" = "--" ] && shift
        start >/dev/null
        trap stop_daemons EXIT
        SLURM_CONF=$conf "$@"
        ;;
    *) echo "usage: slurm_up.sh start|stop|run DIR [-- COMMAND...]" >&2; exit 2 ;;
esac
