#!/usr/bin/env bash
# Sanitizer step of ./test.sh: a separate tree (build-asan/, or $TERRACUT_ASAN_BUILD_DIR) built
# with -DTERRACUT_SANITIZE=address,undefined -- only terracut and the chosen unit-test
# executables, no benchmarks -- then those tests and the hard-case suite under ASan + UBSan,
# each executable under a time limit; then a ThreadSanitizer tree for the two-thread code (see
# the end). Any sanitizer report fails the step (the first report is fatal:
# -fno-sanitize-recover=all, halt_on_error).
#   tools/sanitize.sh [test_executable ...]     default: $TERRACUT_ASAN_TESTS or the list below
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${TERRACUT_ASAN_BUILD_DIR:-$here/build-asan}"
jobs="${TERRACUT_JOBS:-$(nproc)}"
limit="${TERRACUT_ASAN_TIME_LIMIT:-900}"   # seconds per test executable
# The loaders, the level set, the FEE and the command line (which includes the hard-case
# suite): the code that hostile input reaches. The particle and renderer suites are slow under
# ASan (Bullet, OSMesa) and are left to the normal build; give them as arguments to include them.
default_tests="test_scene test_levelset test_cutting test_app"
tests=("$@")
if [ ${#tests[@]} -eq 0 ]; then read -r -a tests <<< "${TERRACUT_ASAN_TESTS:-$default_tests}"; fi

cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTERRACUT_SANITIZE=address,undefined >/dev/null
cmake --build "$build" -j "$jobs" --target terracut "${tests[@]}"

export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:abort_on_error=0:exitcode=99${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:exitcode=98${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"
# Leaks inside the system's OpenGL and Bullet libraries are not ours.
supp="$here/tools/lsan.supp"
if [ -f "$supp" ]; then export LSAN_OPTIONS="suppressions=$supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"; fi

status=0
for t in "${tests[@]}"; do
  echo "== sanitize: $t (limit ${limit} s)"
  start=$(date +%s)
  if ! (cd "$build" && timeout "$limit" "./$t" --no-intro --duration=false); then
    echo "sanitize: $t FAILED (exit status above; a sanitizer report is printed before it)"
    status=1
  fi
  echo "   $t took $(( $(date +%s) - start )) s"
done

# ThreadSanitizer over the code that runs on two threads (src/core/lanes.h, --threads 2): a
# third tree (build-tsan/, or $TERRACUT_TSAN_BUILD_DIR) with the lanes' unit tests, the carve
# in two lanes (test_levelset), the thread-invariance tests (which run the TSan-built
# terracut) and a short excavator run.
# TERRACUT_TSAN_STEP=0 skips it.
if [ "${TERRACUT_TSAN_STEP:-1}" = 1 ]; then
  tsan="${TERRACUT_TSAN_BUILD_DIR:-$here/build-tsan}"
  cmake -S "$here" -B "$tsan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTERRACUT_SANITIZE=thread -DTERRACUT_BUILD_BENCH=OFF >/dev/null
  cmake --build "$tsan" -j "$jobs" --target terracut test_core test_levelset test_sim
  export TSAN_OPTIONS="halt_on_error=1:exitcode=97${TSAN_OPTIONS:+:$TSAN_OPTIONS}"
  # A test filter (-tc) that matches nothing passes in doctest: a renamed test would leave this
  # step checking nothing, so a selection that ran no test case fails it.
  selected() {  # selected EXECUTABLE FILTER
    local log="$tsan/$1.tsan.log"
    timeout "$limit" "./$1" --no-intro --duration=false -tc="$2" 2>&1 | tee "$log"
    [ "${PIPESTATUS[0]}" = 0 ] || return 1
    if grep -Eq 'test cases: +0 \|' "$log"; then echo "sanitize (thread): no test of $1 matches '$2'"; return 1; fi
  }
  start=$(date +%s)
  echo "== sanitize (thread): test_core, the carve in two lanes, test_sim --threads cases, excavator_cut 0.6 s on 2 threads"
  if ! (cd "$tsan" && timeout "$limit" ./test_core --no-intro --duration=false &&
        selected test_levelset '*two lanes*' &&
        selected test_sim '--threads*' &&
        timeout "$limit" ./terracut run "$here/experiments/excavator_cut.json" --out "$tsan/tsan_run" --overwrite \
          --no-render --quiet --threads 2 --set duration=0.6); then
    echo "sanitize (thread): FAILED (a ThreadSanitizer report is printed above)"
    status=1
  fi
  echo "   thread sanitizer took $(( $(date +%s) - start )) s"
fi
exit $status
