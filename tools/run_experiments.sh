#!/usr/bin/env bash
# Runs every experiment of the main job and draws its figures.
#   tools/run_experiments.sh PATH/TO/terracut [experiment-name ...]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="$1"; shift
runs="$here/results/runs"
mkdir -p "$runs"
names=("$@")
if [ ${#names[@]} -eq 0 ]; then names=(flat_cut); fi
start=$(date +%s)
for name in "${names[@]}"; do
  scene="$here/experiments/$name.json"
  echo "== $name: $scene"
  "$bin" run "$scene" --out "$runs/$name" --slices
done
if [ -x /usr/bin/python3 ] && /usr/bin/python3 -c 'import matplotlib' 2>/dev/null; then
  /usr/bin/python3 "$here/tools/plot_forces.py" "$runs" "$here/results" "${names[@]}"
else
  echo "python3-matplotlib is missing: figures skipped"
fi
echo "== done in $(( $(date +%s) - start )) s; outputs under $runs, figures under $here/results"
