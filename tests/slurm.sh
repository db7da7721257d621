#!/usr/bin/env bash
# A sweep on a real Slurm (one node, started here): `exosynth sweep --slurm` writes a 3-task
# job array for a 9-job sweep, submit.sh submits it with its merge, one task is requeued while
# it runs, and the merged folder must be byte-identical to a plain `exosynth sweep` of the same
# file (every file but manifest.json), with `verify` finding nothing and the requeued task
# having resumed. Then a merge of an incomplete set must refuse with exit code 4.
#
# Linux and root only, as CI is (.ci/run runs it after the tests). slurm-wlm and munge are
# installed if absent. Every wait is bounded; the daemons are stopped by their pids at the
# end, also on failure, and a failure prints their logs.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "$(uname -s)" != Linux ] || [ "$(id -u)" != 0 ]; then
  echo "tests/slurm.sh: needs Linux and root (as CI is); not run here" >&2
  exit 0
fi
started=$(date +%s)
EXE=${EXOSYNTH:-${CARGO_TARGET_DIR:-$PWD/target}/release/exosynth}
if [ ! -x "$EXE" ]; then
  cargo build --release --quiet
fi
[ -x "$EXE" ] || { echo "tests/slurm.sh: FAILED: no exosynth binary at $EXE" >&2; exit 1; }
EXE=$(readlink -f "$EXE")

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
  echo "tests/slurm.sh: installing slurm-wlm and munge"
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y -q --no-install-recommends slurm-wlm munge >/dev/null 2>&1 ||
    { apt-get update -q >/dev/null && apt-get install -y -q --no-install-recommends slurm-wlm munge >/dev/null; }
fi

work=$(mktemp -d /tmp/exosynth-slurm.XXXXXX)
pids=()
ok=0
cleanup() {
  # our controller's jobs only (SLURM_CONF names it), then the daemons
  [ -n "${SLURM_CONF:-}" ] && timeout 10 scancel -u root 2>/dev/null || true
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null || true
  done
  if [ "$ok" != 1 ]; then
    for f in "$work"/*.log "$work"/out/slurm-sweep/slurm/logs/*.log; do
      [ -f "$f" ] && { echo "----- $f"; tail -n 40 "$f"; }
    done
  fi
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "tests/slurm.sh: FAILED: $*" >&2; exit 1; }
# waits up to $1 seconds for the command after it to succeed
wait_for() {
  local limit=$1; shift
  local end=$(( $(date +%s) + limit ))
  until "$@"; do
    [ "$(date +%s)" -lt "$end" ] || return 1
    sleep 0.2
  done
}

# munge: its own key, socket and files in the work folder; Slurm on ports of its own, so that
# a real Slurm on the machine is left alone
dd if=/dev/urandom of="$work/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge.key"
mkdir -p "$work/munge"
chmod 755 "$work/munge"
munged --foreground --force --key-file="$work/munge.key" --socket="$work/munge/munge.sock" \
  --pid-file="$work/munged.pid" --log-file="$work/munged.log" --seed-file="$work/munge.seed" &
pids+=($!)
wait_for 20 test -S "$work/munge/munge.sock" || fail "munged did not come up"

host=$(hostname -s)
mkdir -p "$work/state" "$work/spool"
cat > "$work/slurm.conf" <<EOF
ClusterName=exosynth-test
SlurmctldHost=$host
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge/munge.sock
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
ReturnToService=2
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
NodeName=$host CPUs=2 State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$work/slurm.conf"
slurmctld -D -i -f "$SLURM_CONF" >>"$work/slurmctld.log" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" >>"$work/slurmd.log" 2>&1 &
pids+=($!)
node_up() { sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; }
wait_for 60 node_up || fail "the Slurm node did not come up"
echo "tests/slurm.sh: Slurm up after $(( $(date +%s) - started )) s"

# a 9-job sweep, each job a few seconds
mkdir -p "$work/problems"
cp problems/leg-synthesis.toml "$work/problems/"
cp -r problems/gait problems/seeds "$work/problems/"
cat > "$work/problems/slurm-sweep.toml" <<EOF
name = "slurm-sweep"
problem = "leg-synthesis.toml"
seeds = [1]
evaluations = 60000

[patients]
heights_mm = { from = 1500.0, to = 1900.0, step = 50.0 }

[slurm]
sbatch = ["--comment=exosynth-test"]
EOF
sweep="$work/problems/slurm-sweep.toml"
root="$work/out/slurm-sweep"
"$EXE" sweep "$sweep" --slurm --shards 3 --parallel 2 --cpus-per-task 1 --out "$work/out" --quiet
grep -q -- '--array=1-3%2' "$root/slurm/array.sbatch" || fail "array.sbatch: $(cat "$root/slurm/array.sbatch")"
grep -q -- '--comment=exosynth-test' "$root/slurm/array.sbatch" || fail "the [slurm] line is missing"
submitted=$("$root/slurm/submit.sh")
echo "tests/slurm.sh: $submitted"
array=$(echo "$submitted" | sed -n 's/^array job \([0-9]*\).*/\1/p')
merge=$(echo "$submitted" | sed -n 's/.*merge job \([0-9]*\).*/\1/p')
[ -n "$array" ] && [ -n "$merge" ] || fail "submit.sh printed: $submitted"

# task 2, once it has committed a job and is still running, is requeued
task_state() { scontrol -o show job "${array}_2" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p'; }
committed() { find "$root/shards/2" -name job.json 2>/dev/null | wc -l; }
mid_job() { [ "$(task_state)" = RUNNING ] && [ "$(committed)" -ge 1 ]; }
wait_for 120 mid_job || fail "task 2 never ran with a job committed (state $(task_state), $(committed) jobs)"
before=$(committed)
scontrol requeue "${array}_2"
sleep 1
scontrol update jobid="${array}_2" StartTime=now
echo "tests/slurm.sh: task 2 requeued with $before of its 3 jobs committed"

merge_done() {
  local s
  s=$(scontrol -o show job "$merge" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p')
  case "$s" in COMPLETED|FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY) return 0 ;; *) return 1 ;; esac
}
wait_for 400 merge_done || fail "the merge job did not end within 400 s"
state=$(scontrol -o show job "$merge" | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p')
[ "$state" = COMPLETED ] || fail "the merge job ended $state"
grep -q "0 findings" "$root"/slurm/logs/merge-*.log || fail "verify found something"
grep -q '"jobs_skipped_on_resume": [1-9]' "$root"/shards/2/slurm-sweep/manifest.json ||
  fail "task 2 did not resume: $(cat "$root"/shards/2/slurm-sweep/manifest.json)"

# the merged folder against a plain run of the same file
"$EXE" sweep "$sweep" --out "$work/plain" --quiet
listing() { (cd "$1" && find . \( -path ./shards -o -path ./slurm \) -prune -o -type f ! -name manifest.json -print | sort); }
diff <(listing "$work/plain/slurm-sweep") <(listing "$root") || fail "the merged folder holds other files"
while read -r f; do
  cmp -s "$work/plain/slurm-sweep/$f" "$root/$f" || fail "$f differs from a plain sweep"
done < <(listing "$root")
files=$(listing "$root" | wc -l)

# an incomplete set: shards 1 and 3 alone
set +e
out=$("$EXE" merge "$root/shards/1/slurm-sweep" "$root/shards/3/slurm-sweep" -o "$work/partial" 2>&1)
code=$?
set -e
[ "$code" = 4 ] || fail "a merge of shards 1 and 3 exited $code: $out"
echo "$out" | grep -q "no folder for shard 2" || fail "the refusal does not name shard 2: $out"
echo "$out" | grep -q "h1550/base" || fail "the refusal does not name a job of shard 2: $out"
ok=1
echo "tests/slurm.sh: passed in $(( $(date +%s) - started )) s ($files files identical to a plain sweep)"
