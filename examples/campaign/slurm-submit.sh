#!/usr/bin/env bash
# Submits a sharded campaign to Slurm: a job array of SHARDS tasks (task K
# runs shard K, see slurm-array.sh), then the merge job, which starts once
# every task has succeeded (and is cancelled if one fails).
#
#   SHARDS=16 CPUS_PER_TASK=8 examples/campaign/slurm-submit.sh sweep examples/sweep/gyro_tracker.toml --set covariance.orbits=2
#   SHARDS=16 examples/campaign/slurm-submit.sh montecarlo --runs 2000 --seed 1
#
# The first argument is the study (montecarlo or sweep); every other
# argument is passed to each shard as given. Environment: ADKIT, OUT and
# ADKIT_THREADS as slurm-array.sh reads them, and
#   SHARDS         the number of shards N (default 16)
#   CPUS_PER_TASK  CPUs per array task (sbatch --cpus-per-task; default:
#                  Slurm's, usually 1); the task runs that many threads
#   SBATCH         the sbatch command (default sbatch)
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
SBATCH=${SBATCH:-sbatch}
SHARDS=${SHARDS:-16}
export ADKIT=${ADKIT:-adkit} OUT=${OUT:-campaign} SHARDS
usage="usage: [SHARDS=N] [CPUS_PER_TASK=C] slurm-submit.sh montecarlo|sweep [ARGS...]"
STUDY=${1:?$usage}
case $STUDY in
  montecarlo | sweep) ;;
  *) echo "slurm-submit.sh: the study is montecarlo or sweep, not '$STUDY'; $usage" >&2; exit 2 ;;
esac
if ! [[ $SHARDS =~ ^[1-9][0-9]*$ ]]; then
  echo "slurm-submit.sh: SHARDS=$SHARDS: expected a whole number of at least 1" >&2
  exit 2
fi
cpus=()
if [[ -n ${CPUS_PER_TASK:-} ]]; then
  cpus=(--cpus-per-task="$CPUS_PER_TASK")
fi
# --parsable prints "jobid" or "jobid;cluster".
array=$("$SBATCH" --parsable --export=ALL --array="0-$((SHARDS - 1))" ${cpus[@]+"${cpus[@]}"} \
  "$here/slurm-array.sh" "$@")
array=${array%%;*}
merge=$("$SBATCH" --parsable --export=ALL --dependency="afterok:$array" --kill-on-invalid-dep=yes \
  "$here/slurm-array.sh" "$STUDY" merge)
merge=${merge%%;*}
echo "shards: job array $array (tasks 0-$((SHARDS - 1)) into $OUT/shard-K); merge: job $merge (into $OUT/merged)"
