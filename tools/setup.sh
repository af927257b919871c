#!/usr/bin/env bash
# Shared set-up for ./run.sh and ./test.sh: install the Debian packages that are missing
# (only those), then configure and build a Release tree in build/.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

packages=(cmake g++ make pkg-config libeigen3-dev libbullet-dev libosmesa6-dev libstb-dev
          nlohmann-json3-dev doctest-dev libcli11-dev)
# The fuzzing step of ./test.sh (tools/fuzz.sh) needs clang and its libFuzzer runtime.
if [ "${TERRACUT_NEED_CLANG:-0}" = 1 ]; then packages+=(clang libclang-rt-14-dev); fi
if [ "${TERRACUT_WITH_PLOTS:-0}" = 1 ]; then packages+=(python3-matplotlib); fi
# The tests of tools/ab_rounds.py and tools/same_forces.py (./test.sh) run them with python3.
if [ "${TERRACUT_NEED_PYTHON:-0}" = 1 ]; then packages+=(python3); fi

missing=()
for p in "${packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "terracut: installing missing packages: ${missing[*]}"
  if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

build="${TERRACUT_BUILD_DIR:-$here/build}"
jobs="${TERRACUT_JOBS:-$(nproc)}"
cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j "$jobs"
