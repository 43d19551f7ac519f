#!/usr/bin/env bash
# The unit's exposure as systemd rates it: fails when `systemd-analyze security` puts it above
# 2.0 (threshold 20 on its 0..100 scale). Reads the unit as it is installed (the configured copy,
# with its trolleyd.service.d/ drop-ins beside it). Skips (77) without systemd-analyze.
#   check_unit_exposure.sh UNIT_FILE
set -euo pipefail
unit=$1
if ! command -v systemd-analyze >/dev/null 2>&1; then
  echo "skipped: systemd-analyze not installed (Debian package systemd)"
  exit 77
fi
set +e
out=$(systemd-analyze security --offline=yes --threshold=20 "$unit" 2>&1)
rc=$?
set -e
printf '%s\n' "$out" | grep -E '✗|Overall exposure' || true
if [ "$rc" != 0 ]; then
  echo "check_unit_exposure: $unit is above exposure 2.0 (or systemd-analyze failed, exit $rc)" >&2
  exit 1
fi
