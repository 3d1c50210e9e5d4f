#!/bin/bash
# A one-node Slurm cluster in a folder of its own, for trying the scripts here on one machine and
# for the harness's CI test: munge and Slurm (Debian's `munge` and `slurm-wlm`) run as root with
# their keys, sockets, state, spool and logs under DIR, so nothing system-wide is touched.
#   examples/slurm/local-cluster.sh start DIR   # then: export SLURM_CONF=DIR/slurm.conf
#   examples/slurm/local-cluster.sh stop DIR    # stops the daemons it started (by their PIDs)
set -euo pipefail
usage() { echo "usage: $0 start|stop DIR" >&2; exit 2; }
[ $# -eq 2 ] || usage
ACTION=$1
DIR=$(mkdir -p "$2" && cd "$2" && pwd)

stop() {
    for pidfile in slurmd.pid slurmctld.pid munged.pid; do
        if [ -f "$DIR/$pidfile" ]; then
            kill "$(cat "$DIR/$pidfile")" 2>/dev/null || true
        fi
    done
    for pidfile in slurmd.pid slurmctld.pid munged.pid; do
        if [ -f "$DIR/$pidfile" ]; then
            pid=$(cat "$DIR/$pidfile")
            for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
            kill -9 "$pid" 2>/dev/null || true
            rm -f "$DIR/$pidfile"
        fi
    done
}

start() {
    for daemon in /usr/sbin/munged /usr/sbin/slurmctld /usr/sbin/slurmd; do
        [ -x "$daemon" ] || { echo "$daemon not found: apt-get install slurm-wlm munge" >&2; exit 1; }
    done
    [ "$(id -u)" = 0 ] || { echo "the daemons run as root here (SlurmUser=root)" >&2; exit 1; }
    chmod 700 "$DIR"
    mkdir -p "$DIR/state" "$DIR/spool" "$DIR/log"
    dd if=/dev/urandom of="$DIR/munge.key" bs=1024 count=1 status=none
    chmod 400 "$DIR/munge.key"
    /usr/sbin/munged --force --key-file="$DIR/munge.key" --socket="$DIR/munge.socket" \
        --pid-file="$DIR/munged.pid" --log-file="$DIR/log/munged.log" --seed-file="$DIR/munged.seed"
    local host cpus memory
    host=$(hostname -s)
    cpus=$(nproc)
    memory=$(( $(awk '/MemTotal/ {print int($2 / 1024)}' /proc/meminfo) - 1024 ))
    cat > "$DIR/slurm.conf" <<CONF
ClusterName=harness-local
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$DIR/munge.socket
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
NodeName=$host CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
    /usr/sbin/slurmctld -f "$DIR/slurm.conf"
    /usr/sbin/slurmd -f "$DIR/slurm.conf"
    for _ in $(seq 60); do
        if SLURM_CONF="$DIR/slurm.conf" sinfo -h -o %T 2>/dev/null | grep -q idle; then
            echo "Slurm is up: export SLURM_CONF=$DIR/slurm.conf"
            return 0
        fi
        sleep 0.5
    done
    echo "the node did not come up; logs in $DIR/log" >&2
    stop
    exit 1
}

case $ACTION in
    start) start ;;
    stop) stop ;;
    *) usage ;;
esac
