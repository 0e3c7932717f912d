#!/bin/sh
# Prints "sha256  scene/job" for every example scene through every mesher, the sampler and
# every tracer, at small sizes. Used to check that a refactor keeps output bytes:
#   scripts/scene-hashes.sh build/apps/sdfkit > before.txt   (then again after; diff)
# SCENES and RES may be set to narrow the run.
set -eu
SDFKIT=${1:-build/apps/sdfkit}
RES=${RES:-64}
SCENES=${SCENES:-"blob csg gyroid mandelbulb materials pillars rocky showcase twisted warped city"}
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
for s in $SCENES; do
  f="$ROOT/data/scenes/$s.json"
  for m in dc mc vdb; do
    "$SDFKIT" mesh "$f" -o "$T/$s-$m.glb" --resolution "$RES" --method "$m" >/dev/null 2>&1
    echo "$(sha256sum < "$T/$s-$m.glb" | cut -c1-64)  $s/mesh-$m.glb"
  done
  "$SDFKIT" sample "$f" -o "$T/$s.vdb" --resolution "$RES" >/dev/null 2>&1
  echo "$(sha256sum < "$T/$s.vdb" | cut -c1-64)  $s/sample.vdb"
  for t in sphere enhanced segment vdb; do
    # --resolution applies to the vdb tracer only (the others never read it; it is an error for them)
    res=""
    [ "$t" = vdb ] && res="--resolution $RES"
    # shellcheck disable=SC2086
    "$SDFKIT" render "$f" -o "$T/$s-$t.png" --width 96 --height 64 --tracer "$t" $res --shadows --ao >/dev/null 2>&1
    echo "$(sha256sum < "$T/$s-$t.png" | cut -c1-64)  $s/render-$t.png"
  done
done
