#!/usr/bin/env bash
# The README's "Run" command: the whole acquisition chain against the simulated trolley.
#   1. installs what is missing (tools/install-deps.sh) and builds (build/, with device emulation)
#   2. starts `trolley-sim devices config/scenarios/short-gps.toml` (GPS on a pty, ADC and
#      odometers on Modbus TCP 127.0.0.1:1502, PPS on a Unix socket)
#   3. starts trolleyd with config/sim.toml, data directory and control socket under ./demo-out
#   4. records the scenario with `trolleyctl start` / `stop`, prints `trolley-log info` of the run
#   5. processes the run with trolley-process and names the output files (a failure fails the demo)
# Usage: tools/demo.sh [SCENARIO]   (default config/scenarios/short-gps.toml; about 3 minutes)
# Environment: BUILD (default build), OUT (default ./demo-out), JOBS.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
SCENARIO=${1:-config/scenarios/short-gps.toml}
BUILD=${BUILD:-build}
OUT=${OUT:-$ROOT/demo-out}
JOBS=${JOBS:-$(nproc)}

say() { printf '\n== %s\n' "$*"; }

say "dependencies"
tools/install-deps.sh

say "build ($BUILD)"
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTROLLEY_SIM_DEVICES=ON >/dev/null
targets=(trolleyd trolleyctl trolley-sim trolley-log trolley-process)
cmake --build "$BUILD" -j "$JOBS" --target "${targets[@]}"
SIM=$BUILD/tools/trolley-sim/trolley-sim
DAEMON=$BUILD/daq/trolleyd/trolleyd
CTL=$BUILD/tools/trolleyctl/trolleyctl
LOGTOOL=$BUILD/tools/trolley-log/trolley-log
PROC=$BUILD/processing/trolley-process/trolley-process

mkdir -p "$OUT" /tmp/trolley-sim
SOCK=$OUT/control.sock
DATA=$OUT/runs
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap cleanup EXIT

# The simulated trolley's calibration (what a calibration of this trolley would have found) is
# snapshotted into the run like a real one, so the run processes without any other file.
"$SIM" calibration "$SCENARIO" -o "$OUT/calibration.toml"

say "trolley-sim devices $SCENARIO"
# Devices come up at once; the scenario starts playing 8 s later, when trolleyd is recording.
"$SIM" devices "$SCENARIO" --lead-ms 8000 2>"$OUT/trolley-sim.log" &
SIMPID=$!
pids+=($SIMPID)
for _ in $(seq 100); do [ -e /tmp/trolley-sim/gps ] && break; sleep 0.1; done

say "trolleyd (config/sim.toml, data $DATA)"
"$DAEMON" --check-config config/sim.toml
"$DAEMON" --config config/sim.toml --data-dir "$DATA" --socket "$SOCK" --calibration "$OUT/calibration.toml" \
  2>"$OUT/trolleyd.log" &
pids+=($!)
for _ in $(seq 100); do "$CTL" --socket "$SOCK" status >/dev/null 2>&1 && break; sleep 0.1; done
"$CTL" --socket "$SOCK" status >/dev/null

NAME=demo-$(date -u +%Y%m%dT%H%M%SZ)
say "recording $NAME"
"$CTL" --socket "$SOCK" start --name "$NAME"
sleep 8
"$CTL" --socket "$SOCK" status
"$CTL" --socket "$SOCK" mark "demo: first status check"
# The simulator exits when the scenario has played.
while kill -0 "$SIMPID" 2>/dev/null; do
  sleep 15
  kill -0 "$SIMPID" 2>/dev/null && "$CTL" --socket "$SOCK" status | head -n 2
done
wait "$SIMPID" || true
"$CTL" --socket "$SOCK" status
"$CTL" --socket "$SOCK" stop
"$CTL" --socket "$SOCK" runs

say "trolley-log info $DATA/$NAME"
"$LOGTOOL" info "$DATA/$NAME"

say "trolley-process"
if [ ! -x "$PROC" ]; then
  echo "demo: trolley-process was not built" >&2
  exit 1
fi
mkdir -p "$OUT/products/$NAME"
if ! "$PROC" run "$DATA/$NAME" -o "$OUT/products/$NAME"; then
  echo "demo: trolley-process failed on $DATA/$NAME" >&2
  exit 1
fi
echo "outputs:"
find "$OUT/products/$NAME" -type f | sort | sed 's/^/  /'
say "done: run in $DATA/$NAME, daemon log $OUT/trolleyd.log"
