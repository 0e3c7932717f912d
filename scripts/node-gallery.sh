#!/bin/bash
# Renders docs/gallery/nodes/: one thumbnail per node type of the scene language, each with its
# default parameters (primitives alone, combinators over a sphere and a box, transforms and
# modifiers over a box, 2D shapes extruded), and writes docs/gallery/nodes.md.
#   scripts/node-gallery.sh [path/to/sdfkit]
set -euo pipefail
SDFKIT=${1:-build/apps/sdfkit}
OUT=docs/gallery/nodes
mkdir -p "$OUT"
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
TYPES=$(sed -n '/kTypeNames\[\] = {/,/};/p' lib/sdf/node.cpp | grep -o '"[a-z_0-9]*"' | tr -d '"')
KIDS='[{"type": "sphere", "radius": 0.55}, {"type": "translate", "offset": [0.45, 0.25, 0.1], "child": {"type": "box", "half_extents": [0.4, 0.35, 0.45]}}]'
BOX='{"type": "box", "half_extents": [0.45, 0.6, 0.3]}'
page="# Node gallery

Every node type with its default parameters (\`scripts/node-gallery.sh\`): primitives alone,
combinators over a sphere and a box, transforms and modifiers over a box, 2D shapes extruded.
Parameters, formulas and Lipschitz constants: [scene-format.md](../scene-format.md).

"
row=""
n=0
for t in $TYPES; do
  made=""
  special=""
  case "$t" in
    polygon) special='{"type": "extrude", "child": {"type": "polygon", "vertices": [[-0.6, -0.4], [0.6, -0.5], [0.3, 0.2], [0.5, 0.6], [-0.4, 0.5]]}}' ;;
    repeat) special='{"type": "repeat", "spacing": [0.5, 0.5, 0.5], "limit": [1, 1, 1], "child": {"type": "sphere", "radius": 0.2}}' ;;
  esac
  for body in ${special:+"$special"} "{\"type\": \"$t\"}" "{\"type\": \"$t\", \"children\": $KIDS}" "{\"type\": \"$t\", \"child\": $BOX}" \
              "{\"type\": \"extrude\", \"child\": {\"type\": \"$t\"}}" "{\"type\": \"revolve\", \"child\": {\"type\": \"translate\", \"offset\": [0.5, 0, 0], \"child\": {\"type\": \"$t\"}}}"; do
    printf '{"bounds": {"min": [-1.3, -1.3, -1.3], "max": [1.3, 1.3, 1.3]}, "camera": {"eye": [2.4, 1.8, 3.0], "target": [0, 0, 0], "fov": 45}, "sdf": %s}\n' "$body" > "$TMP/$t.json"
    if "$SDFKIT" render "$TMP/$t.json" -o "$OUT/$t.png" --width 200 --height 150 --shadows --ao >/dev/null 2>"$TMP/err"; then made=yes; break; fi
  done
  if [ -z "$made" ]; then
    echo "node-gallery: $t: $(tail -1 "$TMP/err")" >&2
    continue
  fi
  row="$row| ![$t](nodes/$t.png)<br>\`$t\` "
  n=$((n + 1))
  if [ $((n % 5)) = 0 ]; then page="$page$row|
"; [ "$n" = 5 ] && page="$page|---|---|---|---|---|
"; row=""; fi
done
[ -n "$row" ] && page="$page$row|
"
printf '%s' "$page" > docs/gallery/nodes.md
echo "node-gallery: $n thumbnails in $OUT, page docs/gallery/nodes.md" >&2
