#!/usr/bin/env bash
# Fuzzing step of ./test.sh: builds the libFuzzer harnesses of fuzz/ with clang in
# build-fuzz/ (or $TERRACUT_FUZZ_BUILD_DIR) and runs each for $TERRACUT_FUZZ_SECONDS (default
# 30) seconds, starting from the seed corpus fuzz/corpus/<name>/ and the regression corpus
# fuzz/regressions/<name>/. New coverage goes to build-fuzz/corpus/<name>/ (not committed);
# a crash, leak, timeout or sanitizer report is written to build-fuzz/findings/ and fails the
# step: copy the file into fuzz/regressions/<name>/, fix the bug, and the normal test
# tests/app/test_fuzz_regressions.cpp replays it from then on.
#   tools/fuzz.sh [name ...]     names: scene_loader set_parser obj_loader pgm_loader
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${TERRACUT_FUZZ_BUILD_DIR:-$here/build-fuzz}"
jobs="${TERRACUT_JOBS:-$(nproc)}"
seconds="${TERRACUT_FUZZ_SECONDS:-30}"
names=("$@")
if [ ${#names[@]} -eq 0 ]; then names=(scene_loader set_parser obj_loader pgm_loader); fi
cxx="${TERRACUT_FUZZ_CXX:-clang++}"
if ! command -v "$cxx" >/dev/null; then
  echo "fuzz: $cxx not found (install clang and libclang-rt-14-dev)" >&2
  exit 1
fi

cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER="$cxx" -DTERRACUT_FUZZ=ON >/dev/null
targets=()
for n in "${names[@]}"; do targets+=("fuzz_$n"); done
cmake --build "$build" -j "$jobs" --target "${targets[@]}"

mkdir -p "$build/findings"
status=0
for n in "${names[@]}"; do
  mkdir -p "$build/corpus/$n"
  echo "== fuzz: $n for $seconds s"
  if ! "$build/fuzz_$n" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
       -print_final_stats=1 -artifact_prefix="$build/findings/$n-" \
       "$build/corpus/$n" "$here/fuzz/corpus/$n" "$here/fuzz/regressions/$n" 2> "$build/fuzz_$n.log"; then
    tail -n 60 "$build/fuzz_$n.log"
    echo "fuzz: $n found a problem: see $build/findings/ and $build/fuzz_$n.log"
    status=1
  else
    grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb|^#[0-9]+.*DONE" "$build/fuzz_$n.log" | tr '\n' ' '
    echo
  fi
done
exit $status
