#!/bin/sh
# Accuracy table of the meshers: meshes every example scene (data/scenes/*.json) at each
# resolution with each method, measures the mesh against its scene with
# `sdfkit check --json`, and prints markdown tables of the Hausdorff distance in voxels
# and of the time taken.
#
# Usage: scripts/accuracy-table.sh [path/to/sdfkit]
# Variables (all optional):
#   METHODS      meshers to compare (default "vdb"; when `sdfkit mesh --help` lists
#                --method, "vdb mc dc")
#   RESOLUTIONS  default "64 128 256"
#   SAMPLES      points per measured direction (default 100000)
#   SEED         sampling seed (default 1)
#   SCENES       scene files (default data/scenes/*.json)
# A cell reads "fail" when meshing or checking failed (stderr is kept in the log folder
# printed at the end), and "n/a" for a method other than vdb when `sdfkit mesh` has no
# --method option.
set -eu
cd "$(dirname "$0")/.."
SDFKIT=${1:-build/apps/sdfkit}
RESOLUTIONS=${RESOLUTIONS:-"64 128 256"}
SAMPLES=${SAMPLES:-100000}
SEED=${SEED:-1}
HAS_METHOD=no
if "$SDFKIT" mesh --help 2>/dev/null | grep -q -- '--method'; then HAS_METHOD=yes; fi
if [ -z "${METHODS:-}" ]; then
  METHODS=vdb
  if [ "$HAS_METHOD" = yes ]; then METHODS="vdb mc dc"; fi
fi
WORK=$(mktemp -d "${TMPDIR:-/tmp}/sdfkit-accuracy.XXXXXX")
trap 'rm -f "$WORK"/*.glb' EXIT

# Reads a number field from the one-object JSON report (printed by dump(2), one key a line).
field() { sed -n "s/^  \"$1\": \([-0-9.eE+]*\),*$/\1/p" "$2" | head -n 1; }

header="| scene | resolution |"
rule="| --- | ---: |"
for m in $METHODS; do header="$header $m |"; rule="$rule ---: |"; done
TABLE="$header
$rule"
TIMES="| scene | resolution |"
trule="| --- | ---: |"
for m in $METHODS; do TIMES="$TIMES $m mesh s | $m check s | $m triangles |"; trule="$trule ---: | ---: | ---: |"; done
TIMES="$TIMES
$trule"

for scene in ${SCENES:-data/scenes/*.json}; do
  name=$(basename "$scene" .json)
  for res in $RESOLUTIONS; do
    row="| $name | $res |"
    trow="| $name | $res |"
    for m in $METHODS; do
      out="$WORK/$name-$res-$m.glb"
      flag=""
      if [ "$HAS_METHOD" = yes ]; then flag="--method $m"; fi
      cell=fail
      tm=""; tc=""; tri=""
      if [ "$HAS_METHOD" = no ] && [ "$m" != vdb ]; then
        # This sdfkit has only the OpenVDB mesher: never label its output with another name.
        row="$row n/a |"
        trow="$trow | | |"
        echo "  $name at $res with $m: n/a (sdfkit mesh has no --method)" >&2
        continue
      fi
      # shellcheck disable=SC2086
      if "$SDFKIT" mesh "$scene" -o "$out" --resolution "$res" $flag --json >"$WORK/$name-$res-$m.mesh.json" 2>"$WORK/$name-$res-$m.mesh.err"; then
        tm=$(sed -n 's/^    "total": \([-0-9.eE+]*\),*$/\1/p' "$WORK/$name-$res-$m.mesh.json" | head -n 1)
        tri=$(field triangles "$WORK/$name-$res-$m.mesh.json")
        set +e
        "$SDFKIT" check "$scene" "$out" --resolution "$res" --samples "$SAMPLES" --seed "$SEED" --json \
          >"$WORK/$name-$res-$m.check.json" 2>"$WORK/$name-$res-$m.check.err"
        rc=$?
        set -e
        if [ "$rc" -eq 0 ]; then
          h=$(field hausdorff_voxels "$WORK/$name-$res-$m.check.json")
          tc=$(sed -n 's/^    "total": \([-0-9.eE+]*\),*$/\1/p' "$WORK/$name-$res-$m.check.json" | head -n 1)
          cell=$(printf '%.3f' "$h")
        fi
      fi
      row="$row $cell |"
      trow="$trow $(printf '%.2f' "${tm:-0}") | $(printf '%.2f' "${tc:-0}") | ${tri:-} |"
      echo "  $name at $res with $m: $cell voxels" >&2
    done
    TABLE="$TABLE
$row"
    TIMES="$TIMES
$trow"
  done
done

echo "Hausdorff distance between each mesh and its scene, in voxels (sdfkit check, $SAMPLES samples per direction, seed $SEED):"
echo
echo "$TABLE"
echo
echo "Time to mesh (sdfkit mesh, total) and to check (sdfkit check, total), seconds, and triangle counts:"
echo
echo "$TIMES"
echo
echo "(reports and logs: $WORK)" >&2
