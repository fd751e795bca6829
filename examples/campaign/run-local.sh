#!/usr/bin/env bash
# A campaign split into shards, run here one after another, then merged.
# Each shard is exactly what one task of the Slurm job array
# (slurm-array.sh) or one pod of the Kubernetes indexed job
# (k8s-indexed-job.yaml) runs.
#
#   examples/campaign/run-local.sh montecarlo --runs 200 --seed 1
#   SHARDS=3 examples/campaign/run-local.sh sweep examples/sweep/gyro_tracker.toml --set covariance.orbits=2
#
# The first argument is the study (montecarlo or sweep); every other
# argument is passed to each shard as given. Environment:
#   ADKIT   the adkit binary (default: adkit on PATH), e.g. ADKIT=target/release/adkit
#   SHARDS  the number of shards N (default 4)
#   OUT     the campaign folder (default campaign): shard K is written to
#           $OUT/shard-K, the merged result to $OUT/merged
set -euo pipefail
ADKIT=${ADKIT:-adkit}
SHARDS=${SHARDS:-4}
OUT=${OUT:-campaign}
usage="usage: [ADKIT=adkit] [SHARDS=N] [OUT=DIR] run-local.sh montecarlo|sweep [ARGS...]"
STUDY=${1:?$usage}
shift
case $STUDY in
  montecarlo | sweep) ;;
  *) echo "run-local.sh: the study is montecarlo or sweep, not '$STUDY'; $usage" >&2; exit 2 ;;
esac
if ! [[ $SHARDS =~ ^[1-9][0-9]*$ ]]; then
  echo "run-local.sh: SHARDS=$SHARDS: expected a whole number of at least 1" >&2
  exit 2
fi
dirs=()
for ((k = 0; k < SHARDS; k++)); do
  "$ADKIT" "$STUDY" "$@" --shard "$k/$SHARDS" --out "$OUT/shard-$k" --quiet
  dirs+=("$OUT/shard-$k")
done
# The shards of this run only (not a shard-* left by a larger earlier one).
"$ADKIT" "$STUDY" merge "${dirs[@]}" --out "$OUT/merged"
