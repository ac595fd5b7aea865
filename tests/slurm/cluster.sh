#!/usr/bin/env bash
# A one-node SLURM cluster on this machine, for the tests (tests/test_slurm_cluster.py):
#
#   tests/slurm/cluster.sh start DIR   install slurm-wlm and munge from Debian's packages where they
#                                      are missing, write DIR/slurm.conf for this machine (its cores
#                                      and memory), start munged, slurmctld and slurmd as this
#                                      script's own processes and wait until the node is idle;
#                                      prints `export SLURM_CONF=DIR/slurm.conf`
#   tests/slurm/cluster.sh stop DIR    stop them by the PIDs recorded in DIR/*.pid
#
# Like a site without accounting (AccountingStorageType=none: `sacct` fails, the profile's status
# command is squeue) and with the site default MpiDefault=none (plain `srun` starts unconnected
# copies of an MPI program: the solvers refuse to run that way, the profile launches srun
# --mpi=pmi2). Everything (state, spool, logs, the munge key and socket) lives under DIR.
set -euo pipefail

cmd=${1:?usage: cluster.sh start|stop DIR}
dir=${2:?usage: cluster.sh start|stop DIR}
mkdir -p "$dir"
dir=$(cd "$dir" && pwd)

# The clients inside a job must find this cluster's config without SLURM_CONF (Snakemake's
# slurm-jobstep executor drops every SLURM_* variable before its nested srun): the default path
# /etc/slurm/slurm.conf becomes a link to DIR/slurm.conf while the cluster runs, unless the machine
# has a config of its own there (then this script refuses to start rather than touch it).
SYSCONF=${SLURM_SYSCONF:-/etc/slurm/slurm.conf}

stop() {
    if [ -L "$SYSCONF" ] && [ "$(readlink "$SYSCONF")" = "$dir/slurm.conf" ]; then
        rm -f "$SYSCONF"
    fi
    for name in slurmd slurmctld munged; do
        if [ -f "$dir/$name.pid" ]; then
            pid=$(cat "$dir/$name.pid")
            kill "$pid" 2>/dev/null || true
            for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
            kill -9 "$pid" 2>/dev/null || true
            rm -f "$dir/$name.pid"
        fi
    done
}

fail() {
    echo "cluster.sh: $*" >&2
    for f in "$dir"/*.log; do [ -f "$f" ] && { echo "--- $f" >&2; tail -n 20 "$f" >&2; }; done
    stop
    exit 1
}

if [ "$cmd" = stop ]; then
    stop
    exit 0
fi
[ "$cmd" = start ] || { echo "usage: cluster.sh start|stop DIR" >&2; exit 2; }

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null \
        || ! command -v sbatch >/dev/null; then
    if ! command -v apt-get >/dev/null || [ "$(id -u)" != 0 ]; then
        fail "slurm-wlm and munge are not installed and this is not a root Debian machine: install them" \
             "(apt-get install slurm-wlm munge) and rerun"
    fi
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -q --no-install-recommends slurm-wlm munge >"$dir/apt.log" 2>&1 \
        || { apt-get update -q >>"$dir/apt.log" 2>&1 || true
             apt-get install -y -q --no-install-recommends slurm-wlm munge >>"$dir/apt.log" 2>&1; } \
        || fail "apt-get install slurm-wlm munge failed (see $dir/apt.log)"
fi

stop  # a cluster left over from an earlier run in the same folder
host=$(hostname -s)
# the machine's CPUs available to us (GNU nproc also obeys OMP_NUM_THREADS, which a library of the
# calling process may have set)
cpus=$(env -u OMP_NUM_THREADS -u OMP_THREAD_LIMIT nproc)
mem_mb=$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)
user=$(id -un)
mkdir -p "$dir/state" "$dir/spool" "$dir/munge"
chmod 700 "$dir/munge"

# munge: a key of our own, a socket in DIR
if [ ! -s "$dir/munge/munge.key" ]; then
    dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
fi
chmod 400 "$dir/munge/munge.key"
socket="$dir/munge/munge.socket"
munged --force --socket="$socket" --key-file="$dir/munge/munge.key" \
    --pid-file="$dir/munge/munged.pid" --log-file="$dir/munged.log" \
    --seed-file="$dir/munge/munge.seed" >/dev/null 2>&1 || fail "munged did not start"
for _ in $(seq 50); do [ -s "$dir/munge/munged.pid" ] && break; sleep 0.1; done
cp "$dir/munge/munged.pid" "$dir/munged.pid"

cat >"$dir/slurm.conf" <<CONF
# one-node test cluster written by tests/slurm/cluster.sh
ClusterName=tsunamicity-test
SlurmctldHost=$host
SlurmUser=$user
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
SlurmctldPort=${SLURMCTLD_PORT:-16817}
SlurmdPort=${SLURMD_PORT:-16818}
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
ReturnToService=2
MinJobAge=300
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
NodeName=$host CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$dir/slurm.conf"
if { [ -e "$SYSCONF" ] || [ -L "$SYSCONF" ]; } && ! { [ -L "$SYSCONF" ] && [ "$(readlink "$SYSCONF")" = "$SLURM_CONF" ]; }; then
    if [ -L "$SYSCONF" ] && { [ ! -e "$(readlink "$SYSCONF")" ] \
            || grep -q "written by tests/slurm/cluster.sh" "$SYSCONF" 2>/dev/null; }; then
        rm -f "$SYSCONF"  # a link left by an earlier test cluster
    else
        fail "$SYSCONF exists (a SLURM installation of this machine's own): the test cluster" \
             "needs that path -- run the test on a machine without one, or set SLURM_SYSCONF to" \
             "the default config path of this SLURM build if it differs"
    fi
fi
mkdir -p "$(dirname "$SYSCONF")"
ln -sfn "$SLURM_CONF" "$SYSCONF"

slurmctld -D -i -f "$SLURM_CONF" >>"$dir/slurmctld.log" 2>&1 &
echo $! >"$dir/slurmctld.pid.own"
slurmd -D -f "$SLURM_CONF" >>"$dir/slurmd.log" 2>&1 &
echo $! >"$dir/slurmd.pid.own"
# the daemons write their PID files themselves; keep ours (the processes we started) as the truth
mv "$dir/slurmctld.pid.own" "$dir/slurmctld.pid"
mv "$dir/slurmd.pid.own" "$dir/slurmd.pid"

for _ in $(seq 120); do
    state=$(sinfo -h -N -o '%T' 2>/dev/null | head -n 1 || true)
    case "$state" in idle*) break ;; esac
    kill -0 "$(cat "$dir/slurmctld.pid")" 2>/dev/null || fail "slurmctld exited"
    kill -0 "$(cat "$dir/slurmd.pid")" 2>/dev/null || fail "slurmd exited"
    sleep 0.5
done
case "$state" in idle*) ;; *) fail "the node did not become idle (state '$state')" ;; esac
echo "export SLURM_CONF=$SLURM_CONF"
