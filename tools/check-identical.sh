#!/usr/bin/env bash
# Checks that a refactoring changed no output: simulates each scenario's log with `trolley-sim log`
# (seed 1), processes it with `trolley-process run` and compares epochs.csv, track.csv and
# summary.json byte for byte against a baseline made the same way by an earlier build. The summary
# is compared without what differs between any two runs: wall_time_s, run.dir and the paths of
# the configuration and calibration sources.
#
#   tools/check-identical.sh --write BASELINE_DIR [--build DIR] [--config FILE] [SCENARIO ...]
#       makes the baseline with the build in DIR (default build/)
#   tools/check-identical.sh BASELINE_DIR [--build DIR] [--config FILE] [SCENARIO ...]
#       compares against it; exits 1 naming every file that differs
# SCENARIO is a name under config/scenarios/ or a path to a scenario file (default: short-gps
# fwd-bwd-gps long-gps); --config passes a processing configuration to trolley-process (e.g. the
# defaults of the baseline's time, when a later change of a default is not the one checked).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)

write=0
build=build
config=()
base=""
scenarios=()
while [ $# -gt 0 ]; do
  case "$1" in
    --write) write=1 ;;
    --build) build="$2"; shift ;;
    --config) config=(--config "$2"); shift ;;
    -h|--help) sed -n 2,14p "$0"; exit 0 ;;
    -*) echo "check-identical: unknown option $1" >&2; exit 2 ;;
    *) if [ -z "$base" ]; then base="$1"; else scenarios+=("$1"); fi ;;
  esac
  shift
done
[ -n "$base" ] || { echo "check-identical: usage: tools/check-identical.sh [--write] BASELINE_DIR [--build DIR] [SCENARIO ...]" >&2; exit 2; }
[ ${#scenarios[@]} -gt 0 ] || scenarios=(short-gps fwd-bwd-gps long-gps)
SIM="$build/tools/trolley-sim/trolley-sim"
PROC="$build/processing/trolley-process/trolley-process"
for b in "$SIM" "$PROC"; do
  [ -x "$b" ] || { echo "check-identical: $b is not built (cmake --build $build --target trolley-sim trolley-process)" >&2; exit 2; }
done

# The summary less what differs between runs of the same build.
normalise() {
  python3 - "$1" "$2" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
s.pop("wall_time_s", None)
s.get("run", {}).pop("dir", None)
s.pop("config_source", None)
s.pop("calibration_source", None)
open(sys.argv[2], "w").write(json.dumps(s, indent=2, sort_keys=True) + "\n")
PY
}

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
status=0
for sc in "${scenarios[@]}"; do
  file="config/scenarios/$sc.toml"
  case "$sc" in *.toml) file="$sc"; sc=$(basename "$sc" .toml) ;; esac
  [ -f "$file" ] || { echo "check-identical: $file: no such scenario" >&2; exit 2; }
  "$SIM" log "$file" -o "$work/$sc.run" --seed 1 >/dev/null 2>"$work/$sc.sim.err" ||
    { cat "$work/$sc.sim.err" >&2; echo "check-identical: $sc: trolley-sim log failed" >&2; exit 1; }
  "$PROC" run "$work/$sc.run" -o "$work/$sc.out" "${config[@]+"${config[@]}"}" --quiet >/dev/null 2>"$work/$sc.proc.err" ||
    { cat "$work/$sc.proc.err" >&2; echo "check-identical: $sc: trolley-process failed" >&2; exit 1; }
  normalise "$work/$sc.out/summary.json" "$work/$sc.out/summary.normalised.json"
  if [ "$write" = 1 ]; then
    mkdir -p "$base/$sc"
    cp "$work/$sc.out/epochs.csv" "$work/$sc.out/track.csv" "$work/$sc.out/summary.normalised.json" "$base/$sc/"
    echo "check-identical: $sc: baseline written to $base/$sc"
    continue
  fi
  for f in epochs.csv track.csv summary.normalised.json; do
    if [ ! -f "$base/$sc/$f" ]; then
      echo "check-identical: $sc: $base/$sc/$f missing (make it with --write)" >&2; status=1
    elif cmp -s "$base/$sc/$f" "$work/$sc.out/$f"; then
      echo "check-identical: $sc: $f identical"
    else
      echo "check-identical: $sc: $f DIFFERS"; status=1
      diff "$base/$sc/$f" "$work/$sc.out/$f" | head -n 6 || true
    fi
  done
done
exit $status
