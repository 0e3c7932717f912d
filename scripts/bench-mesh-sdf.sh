#!/bin/sh
# Sampling a mesh into a level set: `sdfkit sample MESH` next to OpenVDB's own
# `vdb_tool -mesh2ls` (libopenvdb-tools) at the same voxel size, in one run, wall time and peak RSS
# by /usr/bin/time -v (docs/benchmarks.md#meshes-as-sdfs-issue-15). vdb_tool gets sdfkit's voxel size
# (voxel=H); both use a band of 3 voxels.
#   scripts/bench-mesh-sdf.sh build/apps/sdfkit      (RES="256 512", MESH=armadillo, RUNS=3)
set -eu
SDFKIT=${1:-build/apps/sdfkit}
RES=${RES:-"256 512"}
MESH=${MESH:-armadillo}
RUNS=${RUNS:-3}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
tar xzf /usr/share/doc/libcgal-dev/data.tar.gz -C "$T" "data/meshes/$MESH.off"
OFF="$T/data/meshes/$MESH.off"
# vdb_tool reads obj/ply/stl: the same vertices and triangles as an ASCII PLY.
awk 'NR==1{next} NR==2{v=$1; f=$2; print "ply\nformat ascii 1.0\nelement vertex " v "\nproperty float x\nproperty float y\nproperty float z\nelement face " f "\nproperty list uchar int vertex_indices\nend_header"; next}
     NF>0 && n<v {print $1, $2, $3; n++; next} NF>0 {print}' "$OFF" > "$T/$MESH.ply"
measure() {  # label, command...: prints "label wall_s peak_MB" (median of RUNS by wall)
  label=$1; shift
  for i in $(seq "$RUNS"); do
    /usr/bin/time -v "$@" > /dev/null 2> "$T/time.txt"
    w=$(grep "Elapsed (wall" "$T/time.txt" | awk '{print $NF}' | awk -F: '{ if (NF==3) print $1*3600+$2*60+$3; else print $1*60+$2 }')
    m=$(grep "Maximum resident" "$T/time.txt" | awk '{print $NF}')
    echo "$w $m"
  done | sort -n | awk -v l="$label" -v r="$RUNS" 'NR==int((r+1)/2){printf "%-34s %8.2f s %8.0f MB\n", l, $1, $2/1024}'
}
for r in $RES; do
  measure "sdfkit sample --resolution $r" "$SDFKIT" sample "$OFF" -o "$T/s.vdb" --resolution "$r"
  h=$("$SDFKIT" sample "$OFF" -o "$T/s.vdb" --resolution "$r" --json | sed -n 's/.*"voxel_size": *\([0-9.e+-]*\).*/\1/p')
  measure "vdb_tool -mesh2ls voxel=$h" vdb_tool -read "$T/$MESH.ply" -mesh2ls voxel="$h" -write "$T/v.vdb"
  printf "  voxel sizes: sdfkit %s, vdb_tool %s; active voxels: sdfkit %s, vdb_tool %s\n" \
    "$(vdb_print -l "$T/s.vdb" | grep -i 'voxel size' | head -1 | awk '{print $NF}')" \
    "$(vdb_print -l "$T/v.vdb" | grep -i 'voxel size' | head -1 | awk '{print $NF}')" \
    "$(vdb_print -l "$T/s.vdb" | grep -i 'active voxel' | head -1 | awk '{print $NF}')" \
    "$(vdb_print -l "$T/v.vdb" | grep -i 'active voxel' | head -1 | awk '{print $NF}')"
done
