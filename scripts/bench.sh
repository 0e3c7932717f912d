#!/bin/bash
# End-to-end benchmarks: whole `sdfkit mesh` processes timed with /usr/bin/time -v,
# median of 5 runs, plus the Google Benchmark micro benchmarks.
# Usage: scripts/bench.sh [path/to/sdfkit]   (make bench builds first)
set -euo pipefail
SDFKIT=${1:-build/apps/sdfkit}
BENCH=$(dirname "$SDFKIT")/../tests/bench/sdfkit_bench
RUNS=${RUNS:-5}
mkdir -p out/bench
median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
run_case() {  # name, args...
  local name=$1; shift
  local walls=() rss=()
  for i in $(seq "$RUNS"); do
    /usr/bin/time -v "$SDFKIT" "$@" --json > out/bench/$name.json 2> out/bench/$name.time
    walls+=("$(grep 'Elapsed (wall clock)' out/bench/$name.time | awk '{print $NF}' | awk -F: '{ if (NF==3) print $1*3600+$2*60+$3; else print $1*60+$2 }')")
    rss+=("$(grep 'Maximum resident set size' out/bench/$name.time | awk '{print $NF/1024}')")
  done
  local w r
  w=$(printf '%s\n' "${walls[@]}" | median)
  r=$(printf '%s\n' "${rss[@]}" | median)
  python3 - "$name" "$w" "$r" out/bench/$name.json <<'PY'
import json, sys
name, wall, rss, path = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
d = json.load(open(path))
s = d.get("seconds", {})
print(f"| {name} | {wall:.2f} | {rss:.0f} | {s.get('sample', 0):.3f} | {s.get('mesh', 0):.3f} | {s.get('write', 0):.3f} | "
      f"{d.get('triangles', 0):,} | {d.get('active_voxels', 0):,} | {d.get('sdf_evaluations', 0):,} |")
PY
}
echo "| case | wall s (median of $RUNS) | peak RSS MB | sample s | mesh s | write s | triangles | active voxels | sdf evaluations |"
echo "|---|---|---|---|---|---|---|---|---|"
run_case csg-256 mesh data/scenes/csg.json -o out/bench/csg256.glb --resolution 256
run_case csg-512 mesh data/scenes/csg.json -o out/bench/csg512.glb --voxel-size 0.003125
run_case csg-1024 mesh data/scenes/csg.json -o out/bench/csg1024.glb --voxel-size 0.0015625
run_case showcase-256 mesh data/scenes/showcase.json -o out/bench/showcase256.glb --resolution 256
run_case blob-256 mesh data/scenes/blob.json -o out/bench/blob256.glb --resolution 256
if [ -x "$BENCH" ] && [ "${MICRO:-1}" = 1 ]; then
  echo
  "$BENCH" --benchmark_min_time=0.5
fi
