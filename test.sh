#!/usr/bin/env bash
# Install what is missing, build, and run the whole test suite through CTest.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
"$here/tools/setup.sh"
build="${TERRACUT_BUILD_DIR:-$here/build}"
cd "$build"
ctest --output-on-failure -j "${TERRACUT_JOBS:-$(nproc)}" "$@"
