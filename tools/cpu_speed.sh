#!/usr/bin/env bash
# Speed of each CPU the process may run on: the same CPU-bound loop pinned to each one in
# turn (taskset), ROUNDS times, and the ratio of the slowest CPU's median to the fastest's.
# Run it before and after a wall-clock comparison of two binaries on two threads
# (docs/performance.md "Measuring on a virtual machine"): on this project's 2-vCPU virtual
# machines one vCPU has run at half the speed of the other for an hour at a time, and a
# two-thread step is then as slow as its lane on that vCPU. Usage:
#   tools/cpu_speed.sh [ROUNDS]      (default 3)
# Prints one line per CPU (its times in seconds) and a last line "slowest/fastest R".
# Needs taskset (util-linux) and awk.
set -euo pipefail
rounds="${1:-3}"
case "$rounds" in
  '' | *[!0-9]*) echo "usage: $0 [ROUNDS]  (a positive integer)" >&2; exit 2 ;;
esac
[ "$rounds" -ge 1 ] || { echo "usage: $0 [ROUNDS]  (a positive integer)" >&2; exit 2; }
command -v taskset >/dev/null || { echo "$0: taskset not found (apt-get install util-linux)" >&2; exit 2; }
# The CPUs of this process's affinity mask, e.g. "0-1" or "0,2-3".
list="$(taskset -cp $$ | sed 's/.*: *//')"
cpus=()
IFS=',' read -ra parts <<< "$list"
for p in "${parts[@]}"; do
  if [[ "$p" == *-* ]]; then
    for ((c = ${p%-*}; c <= ${p#*-}; c++)); do cpus+=("$c"); done
  else
    cpus+=("$p")
  fi
done
loop() { awk 'BEGIN { x = 0; for (i = 0; i < 2e7; i++) x += i % 7; if (x < 0) print x }'; }
medians=()
for c in "${cpus[@]}"; do
  times=()
  for ((r = 0; r < rounds; r++)); do
    t0=$(date +%s.%N)
    taskset -c "$c" bash -c "$(declare -f loop); loop"
    t1=$(date +%s.%N)
    times+=("$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }')")
  done
  median="$(printf '%s\n' "${times[@]}" | sort -n | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }')"
  medians+=("$median")
  echo "cpu $c: ${times[*]} s (median $median)"
done
printf '%s\n' "${medians[@]}" | sort -n | awk '{ v[NR] = $1 } END { printf "slowest/fastest %.2f\n", v[NR] / v[1] }'
