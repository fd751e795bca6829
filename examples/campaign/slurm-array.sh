#!/usr/bin/env bash
# One shard of a campaign per task of a Slurm job array, and the merge as a
# job that depends on the array. slurm-submit.sh submits both:
#
#   SHARDS=16 CPUS_PER_TASK=8 examples/campaign/slurm-submit.sh sweep examples/sweep/gyro_tracker.toml
#
# or by hand (the array starts at 0: task K runs shard K of N):
#
#   jid=$(sbatch --parsable --export=ALL,SHARDS=16 --array=0-15 --cpus-per-task=8 \
#           examples/campaign/slurm-array.sh sweep examples/sweep/gyro_tracker.toml)
#   sbatch --export=ALL,SHARDS=16 --dependency=afterok:${jid%%;*} --kill-on-invalid-dep=yes \
#           examples/campaign/slurm-array.sh sweep merge
#
# The first argument is the study (montecarlo or sweep); every other
# argument is passed to each shard as given. As the merge job, the second
# argument is `merge` (and nothing follows). Environment (sbatch passes the
# submitting shell's on with --export=ALL):
#   ADKIT          the adkit binary (default: adkit on PATH)
#   SHARDS         N, the number of shards; must equal the array's task count
#                  (default: SLURM_ARRAY_TASK_COUNT; the merge job needs it)
#   OUT            the campaign folder (default campaign, relative to the
#                  submit directory): $OUT/shard-K and $OUT/merged
#   ADKIT_THREADS  threads per task (default: SLURM_CPUS_PER_TASK, which
#                  `sbatch --cpus-per-task=C` sets, else 1)
# There is no #SBATCH --cpus-per-task here: a fixed count pends forever on a
# cluster whose nodes have fewer CPUs. Give it on the command line (or as
# CPUS_PER_TASK to slurm-submit.sh); options on the command line also
# override the time limit below.
#SBATCH --job-name=adkit-campaign
#SBATCH --time=02:00:00
set -euo pipefail
ADKIT=${ADKIT:-adkit}
OUT=${OUT:-campaign}
usage="usage: sbatch --array=0-(N-1) slurm-array.sh montecarlo|sweep [ARGS...]; the merge job: slurm-array.sh montecarlo|sweep merge"
die() {
  echo "slurm-array.sh: $*" >&2
  exit 2
}
STUDY=${1:?$usage}
shift
case $STUDY in
  montecarlo | sweep) ;;
  *) die "the study is montecarlo or sweep, not '$STUDY'; $usage" ;;
esac
THREADS=${ADKIT_THREADS:-${SLURM_CPUS_PER_TASK:-1}}
export RAYON_NUM_THREADS=$THREADS
# srun does not inherit sbatch's --cpus-per-task (Slurm 22.05 and later):
# give it the task's CPUs again.
step=(srun --ntasks=1)
if [[ -n ${SLURM_CPUS_PER_TASK:-} ]]; then
  step+=(--cpus-per-task="$SLURM_CPUS_PER_TASK")
fi
whole() { [[ $1 =~ ^[0-9]+$ ]]; }

if [[ ${1:-} == merge ]]; then
  (($# == 1)) || die "the merge job takes no arguments after 'merge' (the shards have them)"
  N=${SHARDS:?the merge job needs SHARDS=N (slurm-submit.sh passes it)}
  whole "$N" && ((N >= 1)) || die "SHARDS=$N: expected a whole number of at least 1"
  dirs=()
  for ((k = 0; k < N; k++)); do dirs+=("$OUT/shard-$k"); done
  exec "${step[@]}" "$ADKIT" "$STUDY" merge "${dirs[@]}" --out "$OUT/merged"
fi

K=${SLURM_ARRAY_TASK_ID:?not a job array task; $usage}
N=${SHARDS:-${SLURM_ARRAY_TASK_COUNT:?not a job array task; $usage}}
whole "$N" && ((N >= 1)) || die "SHARDS=$N: expected a whole number of at least 1"
# Task K is shard K: the array must be exactly 0..N-1 (no offset, step or list).
if [[ ${SLURM_ARRAY_TASK_MIN:-0} != 0 || ${SLURM_ARRAY_TASK_MAX:-$((N - 1))} != $((N - 1)) ||
  ${SLURM_ARRAY_TASK_COUNT:-$N} != "$N" ]]; then
  die "the array must be --array=0-$((N - 1)) for SHARDS=$N; this one has ${SLURM_ARRAY_TASK_COUNT:-?} tasks from ${SLURM_ARRAY_TASK_MIN:-?} to ${SLURM_ARRAY_TASK_MAX:-?}"
fi
exec "${step[@]}" "$ADKIT" "$STUDY" "$@" --shard "$K/$N" --out "$OUT/shard-$K" --quiet
