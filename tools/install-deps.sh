#!/usr/bin/env bash
# Installs every Debian 12 package trolley builds, tests or runs with. Idempotent: installs only
# what is missing and runs `apt-get update` at most once. Needs root (or sudo).
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake ninja-build pkg-config g++ clang libclang-rt-14-dev git
  # libraries
  libeigen3-dev libgeographiclib-dev libmodbus-dev libgpiod-dev gpiod libtomlplusplus-dev
  nlohmann-json3-dev pps-tools libsystemd-dev libcli11-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev python3 python3-pymodbus python3-serial
  # nodejs on these machines ships npm itself (Debian's npm package conflicts with it)
  systemd chromium nodejs util-linux procps
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
# npm: the nodejs of these machines (NodeSource) ships npm itself and conflicts with Debian's
# npm package; Debian's own nodejs does not, so take Debian's npm only where the command is absent.
if ! command -v npm >/dev/null 2>&1 && ! dpkg-query -W -f='${Status}' npm 2>/dev/null | grep -q "install ok installed"; then
  missing+=(npm)
fi
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
