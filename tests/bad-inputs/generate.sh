#!/bin/sh
# Generates the corpus entries that are too big to commit, or derived from real outputs, into
# folder $2 with the sdfkit binary $1. Each is named in expected.tsv as gen/NAME.
set -eu
sdfkit=$(realpath "$1")
dir=$2
mkdir -p "$dir"
cd "$dir"
# A real level set and a real mesh to cut.
printf '{"sdf": {"type": "sphere", "radius": 1}}' > sphere.json
"$sdfkit" sample sphere.json -o sphere.vdb --resolution 48 >/dev/null
"$sdfkit" mesh sphere.json -o sphere.glb --resolution 24 >/dev/null
"$sdfkit" mesh sphere.json -o sphere.ply --resolution 24 >/dev/null
"$sdfkit" mesh sphere.json -o sphere.stl --resolution 24 >/dev/null
"$sdfkit" mesh sphere.json -o sphere.off --resolution 24 >/dev/null
"$sdfkit" mesh sphere.json -o sphere.obj --resolution 24 >/dev/null
head -c 200 sphere.vdb > vdb_head200.vdb
head -c 3000 sphere.vdb > vdb_head3000.vdb
size=$(wc -c < sphere.vdb)
head -c $((size - 100)) sphere.vdb > vdb_tail_cut.vdb
head -c 8 sphere.vdb > vdb_magic_only.vdb
head -c 1000 sphere.glb > glb_truncated.glb
head -c 3000 sphere.ply > ply_binary_truncated.ply
size=$(wc -c < sphere.stl)
head -c $((size - 25)) sphere.stl > stl_truncated.stl
head -c 2000 sphere.off > off_cut.off
head -c 2000 sphere.obj > obj_cut.obj
cp sphere.vdb levelset_named.json
cp sphere.json scene_named.vdb
# 20,000 nested translates and a union of a union of ... 20,000 deep.
awk 'BEGIN { for (i = 0; i < 20000; ++i) printf "{\"type\": \"translate\", \"offset\": [0.0001, 0, 0], \"child\": "; printf "{\"type\": \"sphere\"}"; for (i = 0; i < 20000; ++i) printf "}"; }' > deep_translate.json
awk 'BEGIN { for (i = 0; i < 20000; ++i) printf "{\"type\": \"union\", \"children\": ["; printf "{\"type\": \"sphere\"}"; for (i = 0; i < 20000; ++i) printf "]}"; }' > deep_union.json
awk 'BEGIN { for (i = 0; i < 200000; ++i) printf "["; for (i = 0; i < 200000; ++i) printf "]"; }' > deep_arrays.json
# A huge array where three numbers are expected (2,000,000 numbers, 4 MB).
awk 'BEGIN { printf "{\"type\": \"translate\", \"child\": {\"type\": \"sphere\"}, \"offset\": [0"; for (i = 1; i < 2000000; ++i) printf ",0"; printf "]}"; }' > huge_offset_array.json
# A polygon with 100,000 vertices (the limit is 256).
awk 'BEGIN { printf "{\"type\": \"extrude\", \"child\": {\"type\": \"polygon\", \"vertices\": [[0,0]"; for (i = 1; i < 100000; ++i) printf ",[%d,%d]", i % 300, i / 300; printf "]}}"; }' > polygon_huge.json
