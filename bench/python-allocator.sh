#!/usr/bin/env bash
# CPU per trial of the Python ports (examples/python-allocator, through the PYTHON plugin) against their
# C++ originals, in-process and over DDS, on the first N (default 50) study trials: `nearest.py`
# against the built-in `nearest`, and `hipc.py` against the built-in HIPC (B = 3). CPU is user + system
# of mrtb and every process it waited for (workers, world, agents), from /usr/bin/time; the load
# average is printed with it because a loaded machine slows every figure. Each pair's tables are
# checked to agree.
#   bench/python-allocator.sh [BUILD_DIR] [N]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$here/build}" && pwd)
n=${2:-50}
work=$(mktemp -d "${TMPDIR:-/tmp}/mrtb-bench-python.XXXXXX")
trap 'rm -rf "$work"' EXIT
examples=$here/examples/python-allocator
cfg() {  # cfg NAME ALLOCATOR-FLOW
  cat >"$work/$1.yaml" <<YAML
mission: {grid_size: 19, robots: 4, layout: edge_even, scenario_file: $here/configs/scenarios/known_visit_10target_300.csv, num_trials: $n}
allocator: $2
channel: {model: bernoulli, p: 0.25, delay: {kind: uniform, mean_s: 0.04, jitter_s: 0.01}, protected: [collision_intent]}
testbed: {clock: virtual}
YAML
}
cfg nearest-cpp "{name: nearest}"
cfg nearest-python "{name: python, module: nearest, class: Nearest, path: $examples}"
cfg hipc-cpp "{name: hipc, bundle_length: 3}"
cfg hipc-python "{name: python, module: hipc, class: Hipc, path: $examples, bundle_length: 3}"
# What differs between a C++ allocator's tables and its port's: the algorithm column, the condition id
# (named by the allocator level) and, for HIPC, the topic of its messages (hipc_entry / plugin).
normalise() {  # normalise ALGORITHM CONDITION-PREFIX FILE
  sed "s/,$1,/,X,/; s/,$2_h/,X_h/; s/hipc_entry:/plugin:/" "$3"
}
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg) ($(nproc) cpus)"
printf '%-16s %-8s %14s %14s\n' allocator transport "cpu total s" "cpu/trial ms"
for pair in "nearest NEAREST nearest nearest\.Nearest" "hipc HIPC hipc hipc\.Hipc"; do
  read -r name cpp_alg cpp_level py_alg <<<"$pair"
  for transport in inproc dds; do
    for a in cpp python; do
      /usr/bin/time -f '%U %S' -o "$work/time" "$build/bin/mrtb" run "$work/$name-$a.yaml" \
        --transport "$transport" --quiet --out "$work/run-$name-$a-$transport" >/dev/null
      read -r u s <"$work/time"
      awk -v a="$name-$a" -v t="$transport" -v u="$u" -v s="$s" -v n="$n" \
        'BEGIN { printf "%-16s %-8s %14.2f %14.1f\n", a, t, u + s, 1000 * (u + s) / n }'
    done
    for f in trial_summary system_performance robot_performance; do
      cmp -s <(normalise "$cpp_alg" "$cpp_level" "$work/run-$name-cpp-$transport/$f.csv") \
             <(normalise "$py_alg" plugin "$work/run-$name-python-$transport/$f.csv") ||
        { echo "tables differ: $name $f ($transport)" >&2; exit 1; }
    done
  done
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
