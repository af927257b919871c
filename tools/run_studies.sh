#!/usr/bin/env bash
# Run the studies of experiments/studies/ with `terracut study` and copy their tables and
# figures (study.json, study.csv, study.md, pareto.png, convergence.png, manifest.csv) into
# results/studies/<name>/. The run folders stay in the work folder (default /tmp/terracut_studies).
#   tools/run_studies.sh [name ...]     (default: every plan in experiments/studies/)
# Environment: TERRACUT_BIN (default build/terracut), TERRACUT_STUDY_WORK, TERRACUT_JOBS (2),
# TERRACUT_REPORT_ONLY=1 (judge the runs already in the work folder, run nothing).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${TERRACUT_BIN:-$here/build/terracut}"
work="${TERRACUT_STUDY_WORK:-/tmp/terracut_studies}"
jobs="${TERRACUT_JOBS:-2}"
names=("$@")
if [ ${#names[@]} -eq 0 ]; then
  for p in "$here"/experiments/studies/*.json; do names+=("$(basename "$p" .json)"); done
fi
for n in "${names[@]}"; do
  echo "== $n" >&2
  rc=0
  mode=(--jobs "$jobs" --resume)
  [ "${TERRACUT_REPORT_ONLY:-0}" = 1 ] && mode=(--report-only)
  "$bin" study "$here/experiments/studies/$n.json" --out "$work/$n" "${mode[@]}" --quiet || rc=$?
  dst="$here/results/studies/$n"
  mkdir -p "$dst"
  # A file the study did not write this time (convergence.png without a numeric axis) must
  # not survive from an earlier run of it.
  for f in study.json study.csv study.md pareto.png convergence.png manifest.csv; do
    rm -f "$dst/$f"
    if [ -f "$work/$n/$f" ]; then cp "$work/$n/$f" "$dst/"; fi
  done
  echo "$n: exit $rc, results in $dst" >&2
done
