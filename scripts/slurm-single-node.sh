#!/usr/bin/env bash
# A throw-away single-node Slurm cluster on loopback (munged, slurmctld, slurmd, all as root, all
# files in DIR): to try `spacemind campaign run NAME --executor slurm` on one machine, and what the
# Slurm test runs against. Debian 12 packages: slurmctld slurmd slurm-client munge.
#
#   scripts/slurm-single-node.sh start DIR [CTLD_PORT SLURMD_PORT]   prints SLURM_CONF=DIR/slurm.conf
#   scripts/slurm-single-node.sh stop DIR
#
# Then `export SLURM_CONF=DIR/slurm.conf` for sbatch, squeue and scancel (and spacemind).
set -euo pipefail
cmd="${1:-}"
dir="${2:-}"
[ -n "$cmd" ] && [ -n "$dir" ] || { echo "usage: $0 start|stop DIR [CTLD_PORT SLURMD_PORT]" >&2; exit 64; }

stop() {
  local pids=()
  for d in slurmd slurmctld munged; do  # the pids first: a daemon removes its pid file as it starts to stop
    [ -s "$dir/$d.pid" ] && pids+=("$(cat "$dir/$d.pid")")
  done
  [ ${#pids[@]} -gt 0 ] || return 0
  kill "${pids[@]}" 2>/dev/null || true
  for _ in $(seq 100); do  # waiting for the daemons to exit: bounded (10 s)
    alive=0
    for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ "$alive" = 0 ] && break
    sleep 0.1
  done
  for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done
  rm -f "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munged.pid"
}

if [ "$cmd" = stop ]; then
  stop
  exit 0
fi
[ "$cmd" = start ] || { echo "usage: $0 start|stop DIR" >&2; exit 64; }
[ "$(id -u)" = 0 ] || { echo "$0: the daemons run as root (SlurmUser=root); run as root" >&2; exit 77; }
for p in munged slurmctld slurmd sbatch squeue scancel sinfo; do
  command -v "$p" > /dev/null || { echo "$0: $p is not installed (Debian: slurmctld slurmd slurm-client munge)" >&2; exit 77; }
done
ctld_port="${3:-26817}"
slurmd_port="${4:-26818}"
dir="$(mkdir -p "$dir" && cd "$dir" && pwd)"
mkdir -p "$dir/state" "$dir/spool"
host="$(hostname -s)"
head -c 1024 /dev/urandom > "$dir/munge.key"
chmod 600 "$dir/munge.key"
: > "$dir/plugstack.conf"
cat > "$dir/slurm.conf" <<EOF
ClusterName=spacemind
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
AuthType=auth/munge
AuthInfo=socket=$dir/munge.sock
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
PlugStackConfig=$dir/plugstack.conf
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
SchedulerType=sched/builtin
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=1000 State=UNKNOWN
PartitionName=local Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
trap 'stop' ERR
munged --socket="$dir/munge.sock" --key-file="$dir/munge.key" --pid-file="$dir/munged.pid" \
  --log-file="$dir/munged.log" --seed-file="$dir/munge.seed" --force
slurmctld -f "$dir/slurm.conf"
slurmd -f "$dir/slurm.conf" -N "$host"
export SLURM_CONF="$dir/slurm.conf"
for _ in $(seq 300); do  # waiting for the node to register: bounded (30 s)
  state="$(sinfo --noheader --format %T 2>/dev/null || true)"
  [ "$state" = idle ] && { echo "SLURM_CONF=$dir/slurm.conf"; exit 0; }
  sleep 0.1
done
echo "$0: the node did not come up (state '${state:-none}'); see $dir/slurmctld.log and $dir/slurmd.log" >&2
stop
exit 1
