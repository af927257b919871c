#!/usr/bin/env bash
# Runs every benchmark program (bench/*.cpp) once and stores its JSON output under
# results/bench/. Benchmarks report figures; they assert nothing. Usage:
#   tools/run_benchmarks.sh [BUILD_DIR]        (default: build/)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$here/build}"
out="$here/results/bench"
mkdir -p "$out"
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
for b in "$build"/bench_*; do
  [ -x "$b" ] || continue
  name="$(basename "$b")"
  echo "== $name"
  start=$(date +%s)
  "$b" > "$out/$name.json.tmp"
  mv "$out/$name.json.tmp" "$out/$name.json"
  echo "   $(( $(date +%s) - start )) s -> results/bench/$name.json"
done
