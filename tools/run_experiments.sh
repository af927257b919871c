#!/usr/bin/env bash
# Runs the experiments of the main job, then draws their figures and picks key frames.
#   tools/run_experiments.sh PATH/TO/terracut [experiment-name ...]
# Default: the paper's two experiments (excavator_cut, bulldozer_dome with its no-surcharge
# rerun) and the default flat_cut. Runs go to results/runs/<name>/ (not committed), figures
# and key frames to results/. Where ffmpeg exists, each frame sequence also becomes
# results/runs/<name>/<name>.mp4. At the end, tools/timing_summary.py prints each run's median
# step timings (summary.json) against the paper's 5 ms and the 0.5 ms target.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="$1"; shift
runs="$here/results/runs"
mkdir -p "$runs"
names=("$@")
if [ ${#names[@]} -eq 0 ]; then names=(excavator_cut bulldozer_dome flat_cut); fi
start=$(date +%s)

run_one() {  # run_one NAME SCENE OUTDIR [extra args...]
  local name="$1" scene="$2" out="$3"; shift 3
  local t0; t0=$(date +%s)
  echo "== $name: $scene -> $out"
  "$bin" run "$scene" --out "$out" --slices "$@"
  echo "   $name took $(( $(date +%s) - t0 )) s"
}

for name in "${names[@]}"; do
  scene="$here/experiments/$name.json"
  run_one "$name" "$scene" "$runs/$name"
  if [ "$name" = bulldozer_dome ]; then
    # Paper Fig. 5-b-bottom: the same scene without particles, hence without surcharge.
    run_one "${name}_nosurcharge" "$scene" "$runs/${name}_nosurcharge" \
      --set particles.enabled=false --no-render
  fi
  if [ -d "$runs/$name/frames" ]; then
    if command -v ffmpeg >/dev/null 2>&1; then
      ffmpeg -loglevel error -y -framerate 20 -i "$runs/$name/frames/frame_%05d.png" \
        -c:v libx264 -pix_fmt yuv420p "$runs/$name/$name.mp4"
      echo "   video: $runs/$name/$name.mp4"
    else
      echo "   ffmpeg not found: no MP4 for $name (frames are in $runs/$name/frames/)"
    fi
  fi
done

if [ -x /usr/bin/python3 ] && /usr/bin/python3 -c 'import matplotlib' 2>/dev/null; then
  /usr/bin/python3 "$here/tools/plot_forces.py" "$runs" "$here/results" "${names[@]}"
else
  echo "python3-matplotlib is missing: figures skipped"
fi
if command -v python3 >/dev/null 2>&1; then
  echo "== step timings (summary.json of each run; docs/performance.md for the side-by-side figures)"
  timing_names=()
  for name in "${names[@]}"; do
    timing_names+=("$name")
    if [ "$name" = bulldozer_dome ]; then timing_names+=("${name}_nosurcharge"); fi
  done
  python3 "$here/tools/timing_summary.py" "$runs" "${timing_names[@]}" || true
fi
echo "== done in $(( $(date +%s) - start )) s"
echo "   runs (forces.json, summary.json, frames/): $runs/<name>/"
echo "   figures and key frames: $here/results/*_forces.png, $here/results/*_frame_*.png"
