#!/usr/bin/env bash
# Slurm job array: one shard per array task, then a dependent merge job.
#   sbatch --array=0-15 examples/campaign/slurm-array.sh
#   sbatch --dependency=afterok:<array job id> --wrap 'adkit montecarlo merge campaign/shard-* --out campaign/merged'
#SBATCH --job-name=adkit-mc
#SBATCH --cpus-per-task=8
#SBATCH --time=00:30:00
set -euo pipefail
RUNS=${RUNS:-2000}
SEED=${SEED:-1}
N=${SLURM_ARRAY_TASK_COUNT:?run as a job array}
K=${SLURM_ARRAY_TASK_ID:?run as a job array}
RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1} \
  adkit montecarlo --scenario "${SCENARIO:-examples/paper/scenario.toml}" \
    --runs "$RUNS" --seed "$SEED" --shard "$K/$N" --out "campaign/shard-$K" --quiet
