#!/bin/bash
# End-to-end benchmarks: whole `sdfkit` processes timed with /usr/bin/time -v (median of RUNS),
# side-by-side baselines (dense sampling, OpenVDB's vdb_tool at the same voxel size), then the
# Google Benchmark micro benchmarks (median of 5 repetitions).
# Usage: scripts/bench.sh [path/to/sdfkit]   (make bench builds first)
#   RUNS=5 (end-to-end runs per case)  MICRO=1 (0: skip the micro benchmarks)  CITY=1 (0: skip the city)
set -euo pipefail
SDFKIT=${1:-build/apps/sdfkit}
BENCH=$(dirname "$SDFKIT")/../tests/bench/sdfkit_bench
RUNS=${RUNS:-5}
OUT=out/bench
mkdir -p "$OUT"
median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
# time_runs NAME CMD...: runs CMD $RUNS times; sets WALL and RSS (medians, s and MB); the last
# run's stdout is kept in $OUT/NAME.json.
time_runs() {
  local name=$1; shift
  local walls=() rss=()
  for i in $(seq "$RUNS"); do
    /usr/bin/time -v "$@" > "$OUT/$name.json" 2> "$OUT/$name.time"
    walls+=("$(grep 'Elapsed (wall clock)' "$OUT/$name.time" | awk '{print $NF}' | awk -F: '{ if (NF==3) print $1*3600+$2*60+$3; else print $1*60+$2 }')")
    rss+=("$(grep 'Maximum resident set size' "$OUT/$name.time" | awk '{print $NF/1024}')")
  done
  WALL=$(printf '%s\n' "${walls[@]}" | median)
  RSS=$(printf '%s\n' "${rss[@]}" | median | awk '{printf "%.0f", $1}')
}
mesh_case() {  # name, sdfkit mesh args...
  local name=$1; shift
  time_runs "$name" "$SDFKIT" mesh "$@" --json
  python3 - "$name" "$WALL" "$RSS" "$OUT/$name.json" <<'PY'
import json, sys
name, wall, rss, path = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
d = json.load(open(path))
s = d.get("seconds", {})
tri = d.get("triangles", 0)
ev = d.get("sdf_evaluations", 0)
print(f"| {name} | {wall:.2f} | {rss:.0f} | {s.get('sample', 0):.3f} | {s.get('mesh', 0):.3f} | {s.get('write', 0):.3f} | "
      f"{tri:,} | {d.get('active_voxels', 0):,} | {ev:,} | {ev / max(tri, 1):.2f} |")
PY
}
echo "## sdfkit mesh (dc), median of $RUNS"
echo
echo "| case | wall s | peak RSS MB | sample s | mesh s | write s | triangles | active voxels | sdf evaluations | evaluations per triangle |"
echo "|---|---|---|---|---|---|---|---|---|---|"
mesh_case csg-256 data/scenes/csg.json -o $OUT/csg256.glb --resolution 256
mesh_case csg-512 data/scenes/csg.json -o $OUT/csg512.glb --voxel-size 0.003125
mesh_case csg-1024 data/scenes/csg.json -o $OUT/csg1024.glb --voxel-size 0.0015625
mesh_case showcase-256 data/scenes/showcase.json -o $OUT/showcase256.glb --resolution 256
mesh_case blob-256 data/scenes/blob.json -o $OUT/blob256.glb --resolution 256
if [ "${CITY:-1}" = 1 ]; then
  mesh_case city-512 data/scenes/city.json -o $OUT/city512.glb --resolution 512
fi

echo
echo "## Side by side at the same voxel size, median of $RUNS"
echo
echo "| job | command | wall s | peak RSS MB |"
echo "|---|---|---|---|"
row() { echo "| $1 | \`$2\` | $WALL | $RSS |"; }
time_runs sample-sparse "$SDFKIT" sample data/scenes/csg.json -o $OUT/csg512.vdb --voxel-size 0.003125 --json
row "csg 512 sampling, sparse (half width 3)" "sdfkit sample csg.json --voxel-size 0.003125"
time_runs sample-dense "$SDFKIT" sample data/scenes/csg.json -o $OUT/csg512-dense.vdb --voxel-size 0.003125 --dense --json
row "csg 512 sampling, dense baseline (every voxel)" "sdfkit sample csg.json --voxel-size 0.003125 --dense"
if command -v vdb_tool > /dev/null; then
  echo '{"type": "sphere", "radius": 1}' > $OUT/sphere.json
  time_runs sphere-vdbtool vdb_tool -sphere d=512 r=1.0 c=0,0,0 w=3 -write $OUT/sphere-vdbtool.vdb
  row "sphere r=1, 512 voxels across, level set" "vdb_tool -sphere d=512 r=1.0 w=3 -write sphere.vdb"
  time_runs sphere-sdfkit "$SDFKIT" sample $OUT/sphere.json -o $OUT/sphere-sdfkit.vdb --voxel-size 0.00390625
  row "sphere r=1, 512 voxels across, level set" "sdfkit sample sphere.json --voxel-size 0.00390625"
  time_runs ls2mesh-vdbtool vdb_tool -read $OUT/csg512.vdb -ls2mesh -write $OUT/csg512-vdbtool.ply
  row "csg 512 .vdb to mesh" "vdb_tool -read csg512.vdb -ls2mesh -write out.ply"
  time_runs ls2mesh-sdfkit "$SDFKIT" mesh $OUT/csg512.vdb -o $OUT/csg512-sdfkit.ply --method vdb
  row "csg 512 .vdb to mesh" "sdfkit mesh csg512.vdb -o out.ply --method vdb"
  time_runs ls2mesh-sdfkit-glb "$SDFKIT" mesh $OUT/csg512.vdb -o $OUT/csg512-sdfkit.glb --method vdb
  row "csg 512 .vdb to mesh" "sdfkit mesh csg512.vdb -o out.glb --method vdb"
  time_runs ls2mesh-sdfkit-dc "$SDFKIT" mesh $OUT/csg512.vdb -o $OUT/csg512-sdfkit-dc.glb --method dc
  row "csg 512 .vdb to mesh" "sdfkit mesh csg512.vdb -o out.glb --method dc"
fi
python3 - $OUT/sample-sparse.json $OUT/sample-dense.json <<'PY'
import json, sys
s, d = (json.load(open(p)) for p in sys.argv[1:3])
print(f"\nSDF evaluations at csg 512: sparse {s.get('sdf_evaluations', 0):,}, dense {d.get('sdf_evaluations', 0):,}")
PY

if [ -x "$BENCH" ] && [ "${MICRO:-1}" = 1 ]; then
  echo
  echo "## Micro benchmarks (median of 5 repetitions)"
  echo
  # The same malloc tunables the sdfkit launcher sets (apps/sdfkit/launcher.cpp: huge pages, freed memory kept).
  GLIBC_TUNABLES=glibc.malloc.hugetlb=1:glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=4294967296 \
    "$BENCH" --benchmark_min_time=0.5 --benchmark_min_warmup_time=0.3 --benchmark_repetitions=5 \
    --benchmark_report_aggregates_only=true 2>&1 | grep -E "median|^Run on|^CPU"
fi
