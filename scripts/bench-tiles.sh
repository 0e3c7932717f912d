#!/bin/sh
# Tiled meshing at scale (docs/scale-out.md): csg.json at 4096^3 (voxel 1.6 / 4096 over its bounds
# [-0.8, 0.8]^3) in tiles of 1024 cells into a parts folder, and strong scaling of one fixed job
# (csg at 1024^3, 4 x 4 x 4 tiles) over 1, 2 and 4 MPI ranks on this machine. Wall time and peak RSS
# by /usr/bin/time -v (for MPI: mpirun's children, the largest rank; the JSON report has each rank's).
# Ranks are not bound to cores (--bind-to none): Open MPI binds each of up to 2 ranks to one core by default,
# which leaves a single rank one core for all its threads.
#   scripts/bench-tiles.sh build/apps/sdfkit [OUT_DIR]      (SIZES="4096", SCALING=1)
set -eu
SDFKIT=${1:-build/apps/sdfkit}
OUT=${2:-$(mktemp -d)}
SIZES=${SIZES:-4096}
SCALING=${SCALING:-1}
SCENE=$(dirname "$0")/../data/scenes/csg.json
mkdir -p "$OUT"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl=self,vader
peak() { awk -F': ' '/Maximum resident/ {printf "%.0f", $2/1024}' "$1"; }
wall() { awk -F': ' '/Elapsed \(wall/ {print $2}' "$1"; }
for n in $SIZES; do
  h=$(python3 -c "print(1.6/$n)")
  rm -rf "$OUT/csg-$n"
  /usr/bin/time -v "$SDFKIT" mesh "$SCENE" -o "$OUT/csg-$n/" --voxel-size "$h" --tile-size 1024 --json \
    >"$OUT/csg-$n.json" 2>"$OUT/csg-$n.time"
  tris=$(python3 -c "import json; print(json.load(open('$OUT/csg-$n.json'))['triangles'])")
  tiles=$(python3 -c "import json; print(json.load(open('$OUT/csg-$n.json'))['tile_count'])")
  disk=$(du -sm "$OUT/csg-$n" | cut -f1)
  echo "csg $n^3: $tiles tiles, $tris triangles, wall $(wall "$OUT/csg-$n.time"), peak $(peak "$OUT/csg-$n.time") MB, parts $disk MB on disk"
  rm -rf "$OUT/csg-$n"
done
if [ "$SCALING" = 1 ]; then
  for np in 1 2 4; do
    for threads in 0 1; do
      rm -rf "$OUT/scale"
      /usr/bin/time -v mpirun --oversubscribe --bind-to none -np $np "$SDFKIT" mesh "$SCENE" -o "$OUT/scale/" --voxel-size 0.0015625 \
        --tiles 4,4,4 --threads $threads --json >"$OUT/scale-$np-$threads.json" 2>"$OUT/scale-$np-$threads.time"
      rankpeak=$(python3 -c "import json; r=json.load(open('$OUT/scale-$np-$threads.json')); print(round(max(x['peak_rss_mb'] for x in r['ranks'])))")
      echo "csg 1024^3, 64 tiles, $np ranks, --threads $threads: wall $(wall "$OUT/scale-$np-$threads.time"), largest rank peak $rankpeak MB"
    done
  done
  rm -rf "$OUT/scale"
fi
