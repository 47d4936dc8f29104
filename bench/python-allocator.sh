#!/usr/bin/env bash
# CPU per trial of the Python port of `nearest` (examples/python-allocator/nearest.py, through the PYTHON
# plugin) against the built-in C++ `nearest`, in-process and over DDS, on the first N (default 50) study
# trials. CPU is user + system of mrtb and every process it waited for (workers, world, agents), from
# /usr/bin/time; the load average is printed with it because a loaded machine slows every figure.
#   bench/python-allocator.sh [BUILD_DIR] [N]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$here/build}" && pwd)
n=${2:-50}
work=$(mktemp -d "${TMPDIR:-/tmp}/mrtb-bench-python.XXXXXX")
trap 'rm -rf "$work"' EXIT
cfg() {  # cfg NAME ALLOCATOR-FLOW
  cat >"$work/$1.yaml" <<YAML
mission: {grid_size: 19, robots: 4, layout: edge_even, scenario_file: $here/configs/scenarios/known_visit_10target_300.csv, num_trials: $n}
allocator: $2
channel: {model: bernoulli, p: 0.25, delay: {kind: uniform, mean_s: 0.04, jitter_s: 0.01}, protected: [collision_intent]}
testbed: {clock: virtual}
YAML
}
cfg cpp "{name: nearest}"
cfg python "{name: python, module: nearest, class: Nearest, path: $here/examples/python-allocator}"
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg) ($(nproc) cpus)"
printf '%-8s %-8s %14s %14s\n' allocator transport "cpu total s" "cpu/trial ms"
for transport in inproc dds; do
  for a in cpp python; do
    /usr/bin/time -f '%U %S' -o "$work/time" "$build/bin/mrtb" run "$work/$a.yaml" --transport "$transport" \
      --quiet --out "$work/run-$a-$transport" >/dev/null
    read -r u s <"$work/time"
    awk -v a="$a" -v t="$transport" -v u="$u" -v s="$s" -v n="$n" \
      'BEGIN { printf "%-8s %-8s %14.2f %14.1f\n", a, t, u + s, 1000 * (u + s) / n }'
  done
  # the two allocators' tables agree (the algorithm column and the condition id aside)
  for f in trial_summary system_performance robot_performance; do
    cmp -s <(sed 's/,NEAREST,/,X,/; s/,nearest_h/,X_h/' "$work/run-cpp-$transport/$f.csv") \
           <(sed 's/,PYTHON,/,X,/; s/,plugin_h/,X_h/' "$work/run-python-$transport/$f.csv") ||
      { echo "tables differ: $f ($transport)" >&2; exit 1; }
  done
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
