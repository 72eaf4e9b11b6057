#!/bin/bash
# A campaign as a Slurm job array: task i runs shard i+1 of N of the
# (scenario, run) pairs. Submit from the repository root:
#   sbatch --array=0-3 deploy/slurm/campaign.sbatch SCENARIOS OUTDIR
# then merge: bto-sim report merge OUTDIR/shard-*.json --out all.json --junit all.xml
# (deploy/slurm/local-cluster.sh runs all of it on a one-node cluster.)
#SBATCH --job-name=bto-sim-campaign
#SBATCH --cpus-per-task=1
#SBATCH --output=slurm-%A_%a.out
set -u
scenarios=${1:?scenario files or folder}
out=${2:?output folder}
bin=${BTO_SIM:-target/debug/bto-sim}
mkdir -p "$out"
k=$((SLURM_ARRAY_TASK_ID + 1))
"$bin" headless "$scenarios" --shard "$k/$SLURM_ARRAY_TASK_COUNT" --report "$out/shard-$SLURM_ARRAY_TASK_ID.json"
code=$?
# 1: some run missed its [expect] — a result for the merge, not an error.
if [ "$code" -le 1 ]; then exit 0; else exit "$code"; fi
