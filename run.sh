#!/usr/bin/env bash
# Install what is missing, build, and run the main job: the paper's experiments
# (experiments/*.json), writing frames, force logs and figures under results/.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
TERRACUT_WITH_PLOTS=1 "$here/tools/setup.sh"
build="${TERRACUT_BUILD_DIR:-$here/build}"
exec "$here/tools/run_experiments.sh" "$build/terracut" "$@"
