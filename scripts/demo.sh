#!/bin/sh
# The main job on the shipped examples: scene -> sparse OpenVDB level set -> mesh -> glTF.
set -eu
SDFKIT=${1:-build/apps/sdfkit}
mkdir -p out
echo "== converting data/scenes/showcase.json to glTF (resolution 256)"
"$SDFKIT" mesh data/scenes/showcase.json -o out/showcase.glb --resolution 256 --topology
echo "== the CSG solid at resolution 256, and its level set"
"$SDFKIT" mesh data/scenes/csg.json -o out/csg.glb --resolution 256 --topology
"$SDFKIT" sample data/scenes/csg.json -o out/csg.vdb --resolution 256
echo "== compact glTF for the web and a browser preview (open out/showcase.html)"
"$SDFKIT" mesh data/scenes/showcase.json -o out/showcase-web.glb --resolution 256 --quantize --compress \
  --vertex-colors --preview out/showcase.html -q
echo "== the other examples"
for s in blob materials; do
  "$SDFKIT" mesh "data/scenes/$s.json" -o "out/$s.glb" --resolution 192
done
echo "== outputs"
ls -l out/
