#!/bin/bash
# End-to-end test of the atlas on a real Slurm: a single-node cluster on localhost.
#
#   sudo deploy/slurm/test-local.sh [PFCLAB]     (PFCLAB: the pfclab binary, default: pfclab)
#
# As root on a Debian machine: installs slurm-wlm and munge (apt-get), writes a minimal
# slurm.conf for one node on localhost (no cgroups, no systemd, no accounting), starts munged,
# slurmctld and slurmd by hand, submits deploy/slurm/atlas.sbatch as a 16-task array over a
# small 3-D atlas, waits for it (scontrol), merges the parts and checks that the merged atlas
# equals the unsharded run byte for byte (cmp), and that a merge without one part names the
# missing shard; then requeues a running task of a longer study (`scontrol requeue`) and
# checks that it resumes from its journal and that the merge is still byte-identical. Idempotent: slurmctld/slurmd of an earlier, interrupted run (this script's
# config) are reused, a munged that runs is reused. At the end it stops slurmd and slurmctld,
# and munged if it started it.
#
# Its state lives under /var/spool/pfclab-slurm, its logs under /var/log/pfclab-slurm; it
# uses its own config (SLURM_CONF) and ports 6917/6918, so a site's Slurm is not touched.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
REPO=$(cd "$HERE/../.." && pwd)
PFCLAB=$(command -v "${1:-pfclab}" || true)
[ -x "$PFCLAB" ] || { echo "test-local.sh: no pfclab binary '${1:-pfclab}' (give its path)" >&2; exit 2; }
PFCLAB=$(readlink -f "$PFCLAB")
[ "$(id -u)" -eq 0 ] || { echo "test-local.sh: needs root (installs packages, starts slurmctld/slurmd)" >&2; exit 2; }
T0=$(date +%s)
say() { echo "[slurm-test $(( $(date +%s) - T0 )) s] $*"; }

BASE=/var/spool/pfclab-slurm
LOGS=/var/log/pfclab-slurm
RUN=/run/pfclab-slurm
export SLURM_CONF=$BASE/slurm.conf
NODE=$(hostname -s)
CPUS=$(nproc)
TASKS=16

# --- install -------------------------------------------------------------------------------
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
    say "installing slurm-wlm and munge"
    # keep the packages' init scripts from starting daemons during the install
    policy_made=0
    if [ ! -e /usr/sbin/policy-rc.d ]; then
        printf '#!/bin/sh\nexit 101\n' > /usr/sbin/policy-rc.d
        chmod +x /usr/sbin/policy-rc.d
        policy_made=1
    fi
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
    [ "$policy_made" = 1 ] && rm -f /usr/sbin/policy-rc.d
fi
say "$(slurmctld -V)"

# --- config ----------------------------------------------------------------------------------
mkdir -p "$BASE/ctld" "$BASE/d" "$LOGS" "$RUN"
cat > "$SLURM_CONF.new" <<EOF
# written by deploy/slurm/test-local.sh: one node on localhost, no cgroups, no accounting
ClusterName=pfclab-test
SlurmctldHost=$NODE(127.0.0.1)
SlurmctldPort=6917
SlurmdPort=6918
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$BASE/ctld
SlurmdSpoolDir=$BASE/d
SlurmctldPidFile=$RUN/slurmctld.pid
SlurmdPidFile=$RUN/slurmd.pid
SlurmctldLogFile=$LOGS/slurmctld.log
SlurmdLogFile=$LOGS/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
SlurmdTimeout=60
MinJobAge=600
NodeName=$NODE NodeAddr=127.0.0.1 CPUs=$CPUS State=UNKNOWN
PartitionName=test Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
if ! cmp -s "$SLURM_CONF.new" "$SLURM_CONF"; then
    mv "$SLURM_CONF.new" "$SLURM_CONF"
    changed=1
else
    rm -f "$SLURM_CONF.new"
    changed=0
fi

# --- daemons ---------------------------------------------------------------------------------
alive() { [ -f "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }
started=()
stop_all() {
    local rc=$?
    local i d pid
    for (( i=${#started[@]}-1; i>=0; i-- )); do
        d=${started[i]}
        case $d in
            munged) pid=$(cat /run/munge/munged.pid 2>/dev/null || true) ;;
            *) pid=$(cat "$RUN/$d.pid" 2>/dev/null || true) ;;
        esac
        if [ -n "${pid:-}" ] && kill "$pid" 2>/dev/null; then
            for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
            say "stopped $d"
        fi
    done
    exit $rc
}
trap stop_all EXIT

if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    say "munged already running"
else
    if [ ! -s /etc/munge/munge.key ]; then
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    fi
    chown munge:munge /etc/munge/munge.key
    chmod 400 /etc/munge/munge.key
    mkdir -p /run/munge /var/lib/munge /var/log/munge
    chown munge:munge /run/munge /var/lib/munge /var/log/munge
    chmod 755 /run/munge
    runuser -u munge -- /usr/sbin/munged
    started+=(munged)
    munge -n | unmunge >/dev/null
    say "started munged"
fi

# daemons of an earlier run with another config are restarted
if [ "$changed" = 1 ]; then
    for d in slurmd slurmctld; do alive "$RUN/$d.pid" && kill "$(cat "$RUN/$d.pid")" && sleep 1; done
fi
# slurmctld and slurmd of this config are this script's: stopped at the end even when an
# earlier, interrupted run left them running
if alive "$RUN/slurmctld.pid"; then
    say "slurmctld already running (reused)"
    started+=(slurmctld)
else
    rm -rf "${BASE:?}/ctld/"*
    slurmctld -i
    started+=(slurmctld)
    say "started slurmctld"
fi
if alive "$RUN/slurmd.pid"; then
    say "slurmd already running (reused)"
    started+=(slurmd)
else
    slurmd -N "$NODE"
    started+=(slurmd)
    say "started slurmd"
fi
for i in $(seq 60); do
    state=$(scontrol show node "$NODE" 2>/dev/null | sed -n 's/.*State=\([A-Z+_]*\).*/\1/p' | head -1)
    case $state in IDLE*|MIXED*|ALLOCATED*) break ;; esac
    [ "$i" = 60 ] && { echo "node $NODE not up (state '$state'); logs in $LOGS" >&2; tail -20 "$LOGS"/*.log >&2; exit 1; }
    sleep 1
done
say "node $NODE is $state ($CPUS CPUs)"

# the states of the tasks of array job $1 (e.g. " 15 COMPLETED 1 RUNNING"), and whether any is
# not finished yet (exit status 0 while some still pend or run)
states_of() { scontrol show job "$1" -o 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | sort | uniq -c | tr -s ' \n' ' '; }
# (a query that fails or says nothing, as while the controller is busy, counts as busy)
busy() {
    local out
    out=$(scontrol show job "$1" -o 2>/dev/null) || return 0
    [ -n "$out" ] || return 0
    grep -qE 'JobState=(PENDING|RUNNING|CONFIGURING|COMPLETING|SUSPENDED|REQUEUED|RESIZING|STAGE_OUT)' <<<"$out"
}
# waits for array job $1 to finish (at most $2 s), and fails unless every task completed
wait_done() {
    local i
    for i in $(seq "$2"); do
        sleep 1
        busy "$1" || break
        [ "$i" = "$2" ] && { echo "array job $1 did not finish in $2 s: $(states_of "$1")" >&2; exit 1; }
    done
    if scontrol show job "$1" -o | grep -vq 'JobState=COMPLETED'; then
        echo "some tasks of $1 did not complete:" >&2
        scontrol show job "$1" -o | grep -v 'JobState=COMPLETED' | sed 's/ .*JobState=/ /; s/ Reason.*//' >&2
        tail -n 5 "$WORK"/logs/*.log >&2 || true
        exit 1
    fi
}

# --- the atlas ---------------------------------------------------------------------------------
WORK=$(mktemp -d /tmp/pfclab-slurm-test.XXXXXX)
ARGS=(--grid tau_st=0.5:1.5:4 --grid J2=0.8:1.2:3 --grid beta=0.5:1.5:2 --n 30 --t-end 10 --rtol 1e-3 --atol 1e-4)
SCEN=$REPO/scenarios/scenario1-tracking.toml
cd "$WORK"
"$PFCLAB" atlas "$SCEN" "${ARGS[@]}" --quiet --jobs "$CPUS" --out full.jsonl > full.txt
say "unsharded run: $(tail -1 full.txt)"
# PFCLAB is passed to the tasks by sbatch's default --export=ALL
export PFCLAB
mkdir -p "$WORK/logs"
jobid=$(sbatch --parsable --array=1-$TASKS --cpus-per-task=1 --output="$WORK/logs/%a.log" --chdir="$WORK" \
    "$REPO/deploy/slurm/atlas.sbatch" "$SCEN" "$WORK/parts" "${ARGS[@]}")
say "submitted array job $jobid ($TASKS tasks)"
wait_done "$jobid" 600
say "array job $jobid done: $(states_of "$jobid")"
nparts=$(ls "$WORK"/parts/part-*-of-$TASKS.jsonl | wc -l)
[ "$nparts" -eq "$TASKS" ] || { echo "expected $TASKS parts, found $nparts" >&2; exit 1; }
"$PFCLAB" atlas merge "$WORK"/parts/part-*.jsonl --out merged.jsonl > merged.txt
cmp full.jsonl merged.jsonl
say "merged $nparts parts = the unsharded atlas, byte for byte ($(wc -l < merged.jsonl) lines, $(stat -c %s merged.jsonl) bytes)"
# a missing task is named by the merge
mv "$WORK/parts/part-7-of-$TASKS.jsonl" "$WORK/missing.jsonl"
if "$PFCLAB" atlas merge "$WORK"/parts/part-*.jsonl --out broken.jsonl > /dev/null 2> merge-err.txt; then
    echo "merge without shard 7 succeeded" >&2
    exit 1
fi
grep -q "shards missing or incomplete: 7 " merge-err.txt || { echo "merge error does not name shard 7:" >&2; cat merge-err.txt >&2; exit 1; }
say "merge without part 7 fails and names it: $(cut -c1-90 merge-err.txt)…"

# --- a requeued task ---------------------------------------------------------------------------
# A longer study in 4 tasks: task 1 is requeued (`scontrol requeue`: killed, then run again)
# once its journal holds finished points; it resumes from the journal (its log says how many
# points it took over), and the merged atlas is still the unsharded one byte for byte.
ARGS2=(--grid tau_st=0.5:1.5:16 --grid J2=0.5:1.5:40 --t-end 60 --rtol 1e-3 --atol 1e-4)
"$PFCLAB" atlas "$SCEN" "${ARGS2[@]}" --quiet --jobs "$CPUS" --out full2.jsonl > full2.txt
say "unsharded run of the longer study: $(tail -1 full2.txt)"
jobid=$(sbatch --parsable --array=1-4 --cpus-per-task=1 --open-mode=append --output="$WORK/logs/requeue-%a.log" \
    --chdir="$WORK" "$REPO/deploy/slurm/atlas.sbatch" "$SCEN" "$WORK/parts2" "${ARGS2[@]}")
journal="$WORK/parts2/part-1-of-4.jsonl.journal"
for i in $(seq 600); do
    # the marker, header and shard lines, then at least two finished points
    [ -f "$journal" ] && [ "$(wc -l < "$journal")" -ge 5 ] && break
    [ "$i" = 600 ] && { echo "task 1 of $jobid journaled no points in 120 s: $(states_of "$jobid")" >&2; exit 1; }
    sleep 0.2
done
scontrol requeue "${jobid}_1"
say "requeued task 1 of $jobid with $(( $(wc -l < "$journal") - 3 )) points in its journal"
wait_done "$jobid" 600
grep -q "^resuming: [1-9][0-9]* of [0-9]* points were finished" "$WORK/logs/requeue-1.log" || {
    echo "the requeued task did not resume from its journal:" >&2; cat "$WORK/logs/requeue-1.log" >&2; exit 1; }
"$PFCLAB" atlas merge "$WORK"/parts2/part-*.jsonl --out merged2.jsonl > /dev/null
cmp full2.jsonl merged2.jsonl
[ -z "$(ls "$WORK"/parts2/*.journal 2>/dev/null)" ] || { echo "journals left behind: $(ls "$WORK"/parts2)" >&2; exit 1; }
took=$(sed -n 's/^resuming: \([0-9]* of [0-9]*\) points were finished.*/\1/p' "$WORK/logs/requeue-1.log" | head -1)
say "the requeued task took over $took points from its journal; merged = unsharded, byte for byte"
cd /
rm -rf "$WORK"
say "passed in $(( $(date +%s) - T0 )) s"
