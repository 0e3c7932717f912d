#!/bin/sh
# Renders docs/gallery/: every example scene ray-marched from its SDF and ray-traced from
# its sampled level set (resolution 256), the per-pixel step heatmaps of every tracer, and
# prints the tracer table of docs/rendering.md (Markdown) on stdout.
#   scripts/gallery.sh [path/to/sdfkit]
set -eu
SDFKIT=${1:-build/apps/sdfkit}
OUT=docs/gallery
# Every example scene but the 10,000-primitive city (a meshing benchmark).
SCENES=${SCENES:-$(for f in data/scenes/*.json; do b=$(basename "$f" .json); [ "$b" = city ] || printf "%s " "$b"; done)}
TRACERS="sphere enhanced segment vdb"
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT INT TERM
mkdir -p "$OUT/heatmaps"

for s in $SCENES; do
  "$SDFKIT" render "data/scenes/$s.json" -o "$OUT/$s.png" --width 640 --height 360 --samples 2 --shadows --ao >&2
  "$SDFKIT" render "data/scenes/$s.json" -o "$OUT/${s}_vdb.png" --tracer vdb --resolution 256 \
    --width 640 --height 360 --samples 2 --shadows --ao >&2
done

# value of a key in sdfkit's pretty-printed --json report
field() { sed -n "s/^  \"$1\": \([^,]*\),*$/\1/p" "$2"; }

echo "| scene | tracer | mean steps | max steps | trace evaluations | per ray | all SDF evaluations | Mrays/s |"
echo "|---|---|---:|---:|---:|---:|---:|---:|"
for s in $SCENES; do
  for t in $TRACERS; do
    "$SDFKIT" render "data/scenes/$s.json" -o "$TMP/x.png" --tracer "$t" --width 640 --height 360 \
      --heatmap "$OUT/heatmaps/${s}_$t.png" --heatmap-max 40 --json > "$TMP/r.json"
    rays=$(field rays "$TMP/r.json")
    trace=$(field trace_evaluations "$TMP/r.json")
    printf '| %s | %s | %.3f | %s | %s | %.3f | %s | %.2f |\n' "$s" "$t" "$(field mean_steps "$TMP/r.json")" \
      "$(field max_steps "$TMP/r.json")" "$trace" "$(awk "BEGIN{print $trace/$rays}")" \
      "$(field sdf_evaluations "$TMP/r.json")" "$(field mrays_per_s "$TMP/r.json")"
  done
done
