#!/usr/bin/env bash
# A Monte Carlo campaign split into shards, run here one after another, then
# merged. Each shard is exactly what one task of a Slurm job array or one pod
# of a Kubernetes indexed job runs (see slurm-array.sh, k8s-indexed-job.yaml).
# The merged result is identical, to the last digit, to one process running
# every run: each run's random stream depends only on (seed, run index), and
# the statistics are exact fixed-point sums.
set -euo pipefail
ADKIT=${ADKIT:-adkit}
RUNS=${RUNS:-200}
SHARDS=${SHARDS:-4}
SEED=${SEED:-1}
OUT=${OUT:-campaign}
rm -rf "$OUT"
for ((k = 0; k < SHARDS; k++)); do
  "$ADKIT" montecarlo --runs "$RUNS" --seed "$SEED" --shard "$k/$SHARDS" --out "$OUT/shard-$k" --quiet "$@"
done
"$ADKIT" montecarlo merge "$OUT"/shard-* --out "$OUT/merged"
