#!/bin/sh
# The cone pre-pass (docs/rendering.md, "Cone pre-pass"): every example scene but the city with
# the enhanced tracer at 1280 x 720 (no shadows or AO, so the primary rays are most of the work),
# without (--no-cones) and with the pre-pass, alternately, RUNS times each; prints the median
# render seconds (the report's "seconds": rays, shading, not the PNG write) and the counts
# (identical between runs) as a Markdown table.
#   scripts/bench-cones.sh [build/apps/sdfkit]   (RUNS=3, WIDTH=1280, HEIGHT=720)
set -eu
SDFKIT=${1:-build/apps/sdfkit}
RUNS=${RUNS:-3}
W=${WIDTH:-1280}
H=${HEIGHT:-720}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
med() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
echo "| scene | hits without / with | trace evaluations without | with (of which cones) | fewer | seconds without | with | change |"
echo "|---|---|---:|---:|---:|---:|---:|---:|"
for s in blob csg gyroid mandelbulb materials pillars rocky showcase twisted warped; do
  for r in $(seq "$RUNS"); do
    for c in no-cones cones; do
      "$SDFKIT" render "data/scenes/$s.json" -o "$T/x.png" --tracer enhanced --width "$W" --height "$H" "--$c" --json > "$T/$c.json"
      jq -r .seconds "$T/$c.json" >> "$T/$s-$c.t"
    done
  done
  a=$(jq -r '[.hits, .trace_evaluations] | @tsv' "$T/no-cones.json")
  b=$(jq -r '[.hits, .trace_evaluations, .cone_evaluations] | @tsv' "$T/cones.json")
  ta=$(med < "$T/$s-no-cones.t"); tb=$(med < "$T/$s-cones.t")
  echo "$s $a $b $ta $tb" | awk '{printf "| %s | %d / %d | %d | %d (%d) | %.1f %% | %.3f | %.3f | %+.0f %% |\n", $1, $2, $4, $3, $5, $6, 100*(1-$5/$3), $7, $8, 100*($8/$7-1)}'
done
