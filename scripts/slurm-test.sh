#!/usr/bin/env bash
# The README's job array on a real SLURM cluster: a one-node cluster on this machine
# (munged, slurmctld and slurmd on loopback, a generated slurm.conf in a temporary folder), the
# chart sweep submitted as an array with `sbatch --wait`, `uru3 chart merge`, and the merged
# table checked against an unsharded run of the same sweep (every column but `seconds`).
#
#   scripts/slurm-test.sh [URU3_BINARY]       # default target/release/uru3
#
# Installs Debian's slurm-wlm and munge when missing (apt-get; root). Stops every daemon it
# started, by the PID it recorded, on any exit. Prints the sharded and unsharded wall times.
# Exit status 0 when the tables agree, 1 otherwise. URU3_SKIP_SLURM=1 skips it (CI never sets it).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${URU3_SKIP_SLURM:-}" = 1 ]; then
  echo "SKIPPED slurm test: URU3_SKIP_SLURM=1"
  exit 0
fi
URU3=$(realpath "${1:-target/release/uru3}")
[ -x "$URU3" ] || { echo "slurm-test: no uru3 binary at $URU3 (cargo build --release)" >&2; exit 1; }
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q
  apt-get install -y -q slurm-wlm munge
fi

# The sweep: 4 points, 2 shards.
SWEEP=(--xi-x-max 0.4,0.6 --zeta 0,0.3 --budget 20 --seed 1)
SHARDS=2

work=$(mktemp -d /tmp/uru3-slurm.XXXXXX)
chmod 0755 "$work"
pids=()
cleanup() {
  for pid in "${pids[@]}"; do
    kill "$pid" 2>/dev/null || true
  done
  for pid in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null || true
  done
  if [ -n "${KEEP:-}" ]; then echo "slurm-test: kept $work"; else rm -rf "$work"; fi
}
trap cleanup EXIT

# munge: its own key, socket, pid, log and seed files.
mkdir -p "$work/munge" && chmod 0700 "$work/munge"
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 0400 "$work/munge/munge.key"
munged --force --key-file="$work/munge/munge.key" --socket="$work/munge/munge.socket" \
  --pid-file="$work/munge/munged.pid" --log-file="$work/munge/munged.log" \
  --seed-file="$work/munge/munged.seed"
# A daemon's PID file, waited for up to 60 s (a loaded machine can take more than a few seconds
# to start one); a daemon that never writes it stops the test with its log's end.
wait_for_pid() {
  local file=$1 log=$2
  for _ in $(seq 600); do [ -s "$file" ] && break; sleep 0.1; done
  if [ ! -s "$file" ]; then
    echo "slurm-test: no PID file $file after 60 s" >&2
    tail -5 "$log" >&2 || true
    exit 1
  fi
  pids+=("$(cat "$file")")
}
wait_for_pid "$work/munge/munged.pid" "$work/munge/munged.log"

# slurm.conf: one node (this machine, its CPUs), one partition, no accounting, no cgroups.
host=$(hostname -s)
cpus=$(nproc)
mkdir -p "$work/spool/ctld" "$work/spool/d" "$work/log"
conf="$work/slurm.conf"
cat > "$conf" <<EOF
ClusterName=uru3test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$((20000 + RANDOM % 10000))
SlurmdPort=$((30000 + RANDOM % 10000))
SlurmUser=$(id -un)
SlurmdUser=$(id -un)
AuthType=auth/munge
AuthInfo=socket=$work/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$work/spool/ctld
SlurmdSpoolDir=$work/spool/d
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$conf"
slurmctld -f "$conf"
wait_for_pid "$work/slurmctld.pid" "$work/log/slurmctld.log"
slurmd -f "$conf" -N "$host"
wait_for_pid "$work/slurmd.pid" "$work/log/slurmd.log"
# The node up and idle.
for _ in $(seq 100); do
  state=$(sinfo -h -n "$host" -o %T 2>/dev/null || true)
  [ "$state" = idle ] && break
  sleep 0.2
done
if [ "$state" != idle ]; then
  echo "slurm-test: the node is '$state', not idle" >&2
  tail -5 "$work/log/slurmctld.log" "$work/log/slurmd.log" >&2 || true
  exit 1
fi
echo "slurm-test: one-node cluster up ($host, $cpus CPUs, $(sinfo -V))"

# The array: one CPU per task, so that both shards run at once on this machine.
cd "$work"
t0=$(date +%s.%N)
job=$(URU3="$URU3" sbatch --parsable --wait --array=0-$((SHARDS - 1)) --cpus-per-task=1 \
  "$OLDPWD/examples/slurm/chart-array.sh" "" "${SWEEP[@]}")
t1=$(date +%s.%N)
# The tasks' own span, first start to last end, from the controller (sbatch --wait polls at
# growing intervals, so its return comes later).
span=$(scontrol -o show job "${job%%;*}" | grep -o 'StartTime=[^ ]*\|EndTime=[^ ]*' |
  awk -F= '{ cmd = "date -d " $2 " +%s"; cmd | getline t; close(cmd)
             if ($1 == "StartTime" && (lo == "" || t < lo)) lo = t
             if ($1 == "EndTime" && t > hi) hi = t } END { print hi - lo }')
for k in $(seq 0 $((SHARDS - 1))); do
  [ -s "shards/$k/chart.csv" ] || { echo "slurm-test: shard $k wrote no table" >&2; cat slurm-*_"$k".out >&2 || true; exit 1; }
done
"$URU3" chart merge --out merged shards/* > /dev/null
t2=$(date +%s.%N)
"$URU3" chart "${SWEEP[@]}" --quiet --out whole > /dev/null
t3=$(date +%s.%N)

# Every column but `seconds`.
strip_seconds() {
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "seconds") s = i }
           { out = ""; for (i = 1; i <= NF; i++) if (i != s) out = out (out == "" ? "" : ",") $i; print out }' "$1"
}
if ! diff <(strip_seconds merged/chart.csv) <(strip_seconds whole/chart.csv); then
  echo "slurm-test: the merged table differs from the unsharded run" >&2
  exit 1
fi
rows=$(($(wc -l < whole/chart.csv) - 1))
printf 'slurm-test: merged %d shards: %d rows equal to the unsharded run (all columns but seconds)\n' "$SHARDS" "$rows"
printf 'slurm-test: array of %d tasks %s s from the first start to the last end (sbatch --wait returned after %.1f s), merge %.1f s; unsharded run %.1f s\n' \
  "$SHARDS" "$span" "$(awk "BEGIN { print $t1 - $t0 }")" "$(awk "BEGIN { print $t2 - $t1 }")" \
  "$(awk "BEGIN { print $t3 - $t2 }")"
