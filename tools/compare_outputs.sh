#!/usr/bin/env bash
# Runs a fixed set of adkit commands and compares their outputs with a
# baseline folder made the same way: the text identical and every number
# equal to 1e-12 relative (tools/compare_numbers.py; REL=... to change the
# tolerance, REL=0 for byte for byte).
#
#   tools/compare_outputs.sh --record BASELINE_DIR [ADKIT_BIN]   # make a baseline
#   tools/compare_outputs.sh BASELINE_DIR [ADKIT_BIN] [OUT_DIR]  # compare
#
# ADKIT_BIN defaults to $CARGO_TARGET_DIR/release/adkit (or target/release/adkit);
# build it first with `cargo build --release -p adkit-cli`. OUT_DIR defaults
# to a fresh temporary folder. Each command's stdout, stderr and exit code are
# saved (NAME.out, NAME.err, NAME.rc), and `--out` folders are kept whole
# (NAME.d/); all of them are compared.
# Exit status: 0 when every output agrees, 1 on any difference, 2 on a
# usage error.
set -u

record=0
if [ "${1:-}" = "--record" ]; then
    record=1
    shift
fi
if [ $# -lt 1 ] || [ $# -gt 3 ]; then
    sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
fi
baseline=$1
bin=${2:-${CARGO_TARGET_DIR:-target}/release/adkit}
if [ ! -x "$bin" ]; then
    echo "compare_outputs: no adkit binary at $bin (cargo build --release -p adkit-cli)" >&2
    exit 2
fi
bin=$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")

if [ $record = 1 ]; then
    out=$baseline
    if [ -e "$out" ] && [ -n "$(ls -A "$out")" ]; then
        echo "compare_outputs: $out exists and is not empty; remove it first" >&2
        exit 2
    fi
else
    if [ ! -d "$baseline" ]; then
        echo "compare_outputs: no baseline folder $baseline (make one with --record)" >&2
        exit 2
    fi
    out=${3:-$(mktemp -d "${TMPDIR:-/tmp}/adkit-compare.XXXXXX")}
    rm -rf "$out"
fi
mkdir -p "$out"

# name | arguments (the --out folder, when any, is NAME.d inside the output folder)
run() {
    local name=$1
    shift
    local args=()
    for a in "$@"; do
        args+=("${a//@OUT@/$out/$name.d}")
    done
    "$bin" "${args[@]}" >"$out/$name.out" 2>"$out/$name.err"
    echo $? >"$out/$name.rc"
    # Messages that name the --out folder name it as @OUT@, so that runs into
    # different folders compare equal.
    sed -i "s|$out/$name.d|@OUT@|g" "$out/$name.out" "$out/$name.err"
}

run keepout_json keepout --json
run covariance_json covariance --json
run keepout_out keepout --out @OUT@
run covariance_out covariance --out @OUT@
run mission_json mission --json
run montecarlo_json montecarlo --runs 5 --json
run placement_json placement --json
run keepout_dated_json keepout --start 2026-01-01T00:00:00 --end 2026-01-15T00:00:00 --json
run keepout_text keepout
run covariance_text covariance
run covariance_per_tracker_json covariance --set filter.measurement=per-tracker --set gyro.scale_factor_ppm_3sigma=100 --set gyro.misalignment_arcsec_3sigma=20 --json
run montecarlo_text montecarlo --runs 5
run montecarlo_out montecarlo --runs 5 --out @OUT@
run placement_text placement
run keepout_dated_text keepout --start 2026-01-01T00:00:00 --end 2026-01-15T00:00:00
run mission_text mission --set mission.duration_days=5
run ephem_json ephem --epoch 2026-03-20T12:00:00+10:00 --step 1h --count 5 --json
run scenario_show scenario show
examples=$(cd "$(dirname "$0")/../examples" && pwd)
run low_grade_covariance_json covariance --scenario "$examples/low-grade/scenario.toml" --json
run fixed_placement_keepout_json keepout --scenario "$examples/paper-fixed-placement/scenario.toml" --json
run filter_out filter --scenario "$examples/filter/scenario.toml" --gyro "$examples/filter/gyro.csv" --tracker "$examples/filter/tracker.csv" --out @OUT@
# The main command: the whole HTML report folder (it embeds no time or path).
run report_out report --quiet --runs 6 --set mission.duration_days=3 --out @OUT@
# Every filter kind: direction channels alone and beside trackers, carried
# calibration states in the Monte Carlo and the replay.
run kompsat_montecarlo_json montecarlo --scenario "$examples/kompsat/scenario.toml" --runs 4 --json
run kompsat_tracker_montecarlo_json montecarlo --scenario "$examples/kompsat-tracker/scenario.toml" --runs 4 --json
run carried_montecarlo_json montecarlo --runs 4 --set filter.measurement=per-tracker --set gyro.scale_factor_ppm_3sigma=100 --set gyro.misalignment_arcsec_3sigma=20 --set filter.estimate.gyro_scale_factor=estimate --set filter.estimate.gyro_misalignment=consider --set filter.estimate.tracker_bias=estimate --json
run carried_filter_out filter --scenario "$examples/filter/scenario.toml" --gyro "$examples/filter/gyro.csv" --tracker "$examples/filter/tracker.csv" --set gyro.scale_factor_ppm_3sigma=100 --set filter.estimate.gyro_scale_factor=estimate --out @OUT@

# stdout, stderr, exit codes and --out folders are all compared.
if [ $record = 1 ]; then
    echo "compare_outputs: baseline written to $out"
    exit 0
fi
# Monte Carlo error statistics of runs whose filter arithmetic was
# reordered (the merged filter's propagation for direction channels and
# carried states) are compared at 1e-9: an attitude error q̂ ⊖ q_true of a
# few arcsec (1e-5 rad) holds only ~1e-11 of its own value above one ulp of
# the unit quaternions it is the difference of, and a run accumulates such
# last-bit differences over its steps (measured up to 1.6e-10).
loose="kompsat_montecarlo_json.out kompsat_tracker_montecarlo_json.out carried_montecarlo_json.out"
status=0
here=$(cd "$(dirname "$0")" && pwd)
for f in "$baseline"/*.out "$baseline"/*.err "$baseline"/*.rc "$baseline"/*.d; do
    name=$(basename "$f")
    if [ "${REL:-1e-12}" = 0 ]; then
        if [ -d "$f" ]; then diff -r -q "$f" "$out/$name" >/dev/null 2>&1; else cmp -s "$f" "$out/$name"; fi
        same=$?
        why="bytes differ"
    else
        rel=${REL:-1e-12}
        case " $loose " in *" $name "*) rel=1e-9 ;; esac
        why=$(python3 "$here/compare_numbers.py" --rel "$rel" "$f" "$out/$name")
        same=$?
    fi
    if [ $same = 0 ]; then
        echo "agrees: $name"
    else
        echo "DIFFERENT: $name"
        echo "$why" | sed 's/^/    /'
        status=1
    fi
done
if [ $status = 0 ]; then
    echo "compare_outputs: all outputs agree ($out)"
else
    echo "compare_outputs: outputs differ ($out)"
fi
exit $status
