#!/usr/bin/env bash
# The test command: installs what is missing, configures, builds and runs the whole suite.
#   tools/test.sh               normal build in build/
#   tools/test.sh --sanitize    address+undefined sanitizers in build-sanitize/ (no benchmarks)
#   tools/test.sh --fuzz SEC    only the libFuzzer targets: builds them with clang in
#                               build-fuzz/ and runs each for SEC seconds (no ctest)
# Exits non-zero on any failure.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)

sanitize=0
fuzz_seconds=0
while [ $# -gt 0 ]; do
  case "$1" in
    --sanitize) sanitize=1 ;;
    --fuzz) fuzz_seconds="$2"; shift ;;
    -h|--help) sed -n 2,8p "$0"; exit 0 ;;
    *) echo "test.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done

tools/install-deps.sh
JOBS=${JOBS:-$(nproc)}

if [ "$fuzz_seconds" = 0 ]; then
if [ "$sanitize" = 1 ]; then
  BUILD=build-sanitize
  cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Debug -DTROLLEY_SANITIZE=address,undefined \
        -DTROLLEY_BUILD_BENCH=OFF
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1
  export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
else
  BUILD=build
  cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo
fi
cmake --build "$BUILD" -j "$JOBS"
# --repeat until-pass:3: a test that depends on scheduling (pty relays, Modbus timeouts on a loaded
# 2-core machine) gets two more tries; a real regression fails all three and fails the run.
ctest --test-dir "$BUILD" --output-on-failure -j "$JOBS" --timeout 600 --repeat until-pass:3
fi

if [ "$fuzz_seconds" != 0 ]; then
  FUZZ=build-fuzz
  CC=clang CXX=clang++ cmake -S . -B "$FUZZ" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
        -DTROLLEY_FUZZ=ON -DTROLLEY_BUILD_TESTS=OFF -DTROLLEY_BUILD_BENCH=OFF
  cmake --build "$FUZZ" -j "$JOBS" --target trolley_fuzzers
  for f in "$FUZZ"/fuzz/fuzz_*; do
    [ -x "$f" ] || continue
    name=$(basename "$f")
    corpus="$FUZZ/corpus/$name"
    mkdir -p "$corpus"
    echo "fuzz: $name for ${fuzz_seconds}s"
    seeds=()
    [ -d "$ROOT/tests/data/fuzz/${name#fuzz_}" ] && seeds=("$ROOT/tests/data/fuzz/${name#fuzz_}")
    if ! "$f" -max_total_time="$fuzz_seconds" -rss_limit_mb=2048 "$corpus" "${seeds[@]}" > "$FUZZ/$name.out" 2>&1; then
      tail -n 40 "$FUZZ/$name.out"; echo "fuzz: $name FAILED" >&2; exit 1
    fi
    tail -n 2 "$FUZZ/$name.out"
  done
fi
