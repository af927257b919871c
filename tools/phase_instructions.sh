#!/usr/bin/env bash
# Instructions per step of the paper scope's phases (carve, overlap, slope, FEE), counted by
# valgrind's callgrind: a measure of work that does not depend on the machine's load, for
# side-by-side comparisons of two binaries where wall-clock medians drift (docs/performance.md,
# "Instruction counts"). One thread, particles off, render off; the count covers the first
# DURATION seconds of the experiment (0: the whole experiment). Usage:
#   tools/phase_instructions.sh [-b TERRACUT] [-d DURATION] EXPERIMENT...
# e.g. tools/phase_instructions.sh -d 1.5 flat_cut bulldozer_dome excavator_cut
# Prints one line per experiment: millions of instructions per step for each phase.
# Needs valgrind (apt-get install valgrind; exit code 77 without it) and python3; the run is
# ~50x slower than native. CTest runs it on five steps of flat_cut (phase_instructions_five_steps).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="$here/build/terracut"
duration=1.5
while getopts "b:d:" opt; do
  case "$opt" in
    b) bin="$OPTARG" ;;
    d) duration="$OPTARG" ;;
    *) echo "usage: $0 [-b TERRACUT] [-d DURATION] EXPERIMENT..." >&2; exit 2 ;;
  esac
done
shift $((OPTIND - 1))
if [ $# -eq 0 ]; then echo "usage: $0 [-b TERRACUT] [-d DURATION] EXPERIMENT..." >&2; exit 2; fi
# 77: the CTest test reports itself skipped on a machine without valgrind.
command -v valgrind >/dev/null || { echo "$0: valgrind not found (apt-get install valgrind)" >&2; exit 77; }
[ -x "$bin" ] || { echo "$0: no executable $bin (build first, or pass -b)" >&2; exit 2; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cat > "$work/phases.py" <<'EOF'
import json, re, sys
name, scene, duration = sys.argv[1], json.load(open(sys.argv[2])), float(sys.argv[3])
steps = round((duration or scene["duration"]) / scene["dt"])
want = {"carve": "terracut::carve(terracut::SparseGrid&", "evaluate": "CuttingModel::evaluate(",
        "slope": "CuttingModel::slopePhase(", "fee": "CuttingModel::feePhase("}
got = {}
for line in sys.stdin:
    m = re.match(r"\s*([\d,]+) \(.*?\)\s+\S*?:(.*)", line)
    if not m:
        continue
    for key, sig in want.items():
        if key not in got and sig in m.group(2):
            got[key] = int(m.group(1).replace(",", ""))
missing = [k for k in want if k not in got]
if missing:
    sys.exit(f"phase_instructions: no {', '.join(missing)} in the profile (symbols stripped?)")
per = {k: v / steps / 1e6 for k, v in got.items()}
overlap = per["evaluate"] - per["slope"] - per["fee"]  # overlap analysis, slicing, tip walks
scope = per["carve"] + per["evaluate"]
print(f"{name}: {steps} steps, M instructions per step: carve {per['carve']:.3f} overlap {overlap:.3f} "
      f"slope {per['slope']:.3f} fee {per['fee']:.3f} paper scope {scope:.3f}")
EOF
limit=()
[ "$duration" = 0 ] || limit=(--set "duration=$duration")
for name in "$@"; do
  scene="$here/experiments/$name.json"
  [ -f "$scene" ] || { echo "$0: no experiment $scene" >&2; exit 2; }
  valgrind --tool=callgrind --callgrind-out-file="$work/cg.out" "$bin" run "$scene" --out "$work/run" \
    --no-render --quiet --overwrite --threads 1 --set particles.enabled=false "${limit[@]}" \
    >/dev/null 2>"$work/valgrind.log" || { cat "$work/valgrind.log" >&2; exit 1; }
  callgrind_annotate --inclusive=yes "$work/cg.out" 2>/dev/null |
    python3 "$work/phases.py" "$name" "$work/run/scene.resolved.json" "$duration"
done
