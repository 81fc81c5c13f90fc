#!/bin/bash
# One shard of a pfclab atlas per task of a Slurm job array.
#
#   sbatch --array=1-N deploy/slurm/atlas.sbatch SCENARIO OUTDIR ATLAS-ARGS...
#
# e.g. a Sobol design of 10^5 points over five parameters in 64 shards:
#
#   sbatch --array=1-64 deploy/slurm/atlas.sbatch scenarios/scenario1-tracking.toml parts \
#       --sample sobol:100000 --seed 1 --param tau_st=0.5:1.5 --param tau_co=0.5:1.5 \
#       --param beta=0.5:1.5 --param J1=0.5:1.5 --param J2=0.5:1.5 --rtol 1e-4 --atol 1e-5
#
# Task K writes OUTDIR/part-K-of-N.jsonl (K = SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN + 1,
# N = SLURM_ARRAY_TASK_COUNT: `pfclab atlas --shard auto`; the array must be contiguous, e.g.
# 1-64 or 0-63). Afterwards, e.g. in a job submitted with --dependency=afterany:<jobid>:
#
#   pfclab atlas merge OUTDIR/part-*.jsonl --out atlas.jsonl --csv atlas.csv
#
# (--save ATLAS.rrd needs the default build with Rerun; on a batch build make the recording
# later from the merged file: pfclab atlas merge atlas.jsonl --out view.jsonl --save atlas.rrd.)
#
# The merge names the shards that are missing (a failed, timed-out or cancelled task leaves
# no part: a part is written under a temporary name and renamed when complete). Re-run shards 3 and 7
# of 64 alone with the same arguments, the shard count given explicitly:
#
#   sbatch --array=3,7 --export=ALL,PFCLAB_SHARDS=64 deploy/slurm/atlas.sbatch SCENARIO OUTDIR ATLAS-ARGS...
#
# A task that is killed (preempted, timed out, node failure) and requeued resumes: `--resume`
# takes the points its journal (PART.journal, synced every second) holds and computes only the
# ones that were in flight, and the part is the one an uninterrupted task writes.
#
# PFCLAB: the pfclab binary (default: pfclab from PATH). Sizing: docs/src/atlas.md.
#SBATCH --job-name=pfclab-atlas
#SBATCH --requeue
#SBATCH --array=1-16
#SBATCH --cpus-per-task=2
#SBATCH --output=atlas-%A_%a.log
set -euo pipefail
if [ $# -lt 2 ]; then
    echo "usage: sbatch --array=1-N $0 SCENARIO OUTDIR ATLAS-ARGS..." >&2
    exit 2
fi
scenario=$1
outdir=$2
shift 2
mkdir -p "$outdir"
if [ -n "${PFCLAB_SHARDS:-}" ]; then
    shard="${SLURM_ARRAY_TASK_ID:?not in a Slurm array task}/$PFCLAB_SHARDS"
else
    shard=auto
fi
exec "${PFCLAB:-pfclab}" atlas "$scenario" "$@" --jobs "${SLURM_CPUS_PER_TASK:-1}" --quiet \
    --shard "$shard" --out "$outdir/part-{K}-of-{N}.jsonl" --resume
