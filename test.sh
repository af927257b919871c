#!/usr/bin/env bash
# Install what is missing, build, and run the whole test suite through CTest; then (unless
# arguments select tests, or TERRACUT_SANITIZE_STEP=0 / TERRACUT_FUZZ_STEP=0) the sanitizer
# step (tools/sanitize.sh: a separate ASan + UBSan tree, unit tests and the hard-case suite)
# and the fuzzing step (tools/fuzz.sh: each libFuzzer harness for TERRACUT_FUZZ_SECONDS s).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
extra=1
if [ $# -gt 0 ]; then extra=0; fi
# Each step prints its wall time, so that a slow CI run shows where its minutes went.
step_start=$(date +%s)
step_done() { echo "== test.sh: $1 took $(( $(date +%s) - step_start )) s"; step_start=$(date +%s); }
# matplotlib: the CTest test of tools/plot_study.py (plot_study_without_positive_errors), skipped
# without it (it was, in every CI run until 2026-12-25).
TERRACUT_NEED_CLANG="${TERRACUT_FUZZ_STEP:-$extra}" TERRACUT_NEED_PYTHON=1 TERRACUT_WITH_PLOTS=1 "$here/tools/setup.sh"
step_done "set-up and build"
build="${TERRACUT_BUILD_DIR:-$here/build}"
(cd "$build" && ctest --output-on-failure -j "${TERRACUT_JOBS:-$(nproc)}" "$@")
step_done "ctest"
if [ "${TERRACUT_SANITIZE_STEP:-$extra}" = 1 ]; then "$here/tools/sanitize.sh"; step_done "sanitizer step"; fi
if [ "${TERRACUT_FUZZ_STEP:-$extra}" = 1 ]; then "$here/tools/fuzz.sh"; step_done "fuzzing step"; fi
