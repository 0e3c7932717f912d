#!/bin/bash
# Mesh file writers and readers (issue 18): whole `sdfkit mesh SCENE --resolution RES -o x.EXT`
# processes for glb, stl, ply (binary), obj and off, timed with /usr/bin/time -v (wall, peak RSS)
# and by the --json report (seconds.write: the write phase alone); then reading each file back
# (`sdfkit check x.EXT --no-self-intersections --json`: seconds.load is the reader alone).
# Runs are interleaved (run 1 of every case, then run 2, ...); medians of RUNS. Outputs go to a
# tmpfs folder (mktemp -d -p /dev/shm) so that disk writeback adds no noise.
# With a second binary (e.g. a build of the commit before the change, which wrote and read STL,
# PLY, OBJ and OFF through OpenMesh), every case runs with both, interleaved; the reads of both
# binaries read the files the first binary wrote (same bytes).
# Usage: scripts/bench-io.sh [SDFKIT] [BASELINE_SDFKIT]
#   RUNS=5 SCENE=data/scenes/csg.json RES=512 FORMATS="glb stl ply obj off" READS=1 (0: no reads)
set -euo pipefail
SDFKIT=$(realpath "${1:-build/apps/sdfkit}")
BASE=${2:-}
[[ -n "$BASE" ]] && BASE=$(realpath "$BASE")
RUNS=${RUNS:-5}
SCENE=${SCENE:-data/scenes/csg.json}
RES=${RES:-512}
FORMATS=${FORMATS:-"glb stl ply obj off"}
READS=${READS:-1}
T=$(mktemp -d -p /dev/shm)
trap 'rm -rf "$T"' EXIT
bins=(new)
[[ -n "$BASE" ]] && bins+=(base)
binary() { [[ $1 == new ]] && echo "$SDFKIT" || echo "$BASE"; }
median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
# timed LOG CMD...: runs CMD under /usr/bin/time -v; stdout to LOG.json; appends "wall rss_mb" to LOG.
timed() {
  local log=$1; shift
  /usr/bin/time -v "$@" > "$log.json" 2> "$log.time"
  local wall rss
  wall=$(grep 'Elapsed (wall clock)' "$log.time" | awk '{print $NF}' | awk -F: '{ if (NF==3) print $1*3600+$2*60+$3; else print $1*60+$2 }')
  rss=$(grep 'Maximum resident set size' "$log.time" | awk '{printf "%.0f", $NF/1024}')
  echo "$wall $rss" >> "$log"
}
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval('d' + sys.argv[2]))" "$1" "$2"; }

echo "# $(date -u +%FT%TZ) $(uname -n), $(nproc) cores, load average at start: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "# scene $SCENE, resolution $RES, $RUNS runs, interleaved; outputs in $T (tmpfs)"
for r in $(seq "$RUNS"); do
  for ext in $FORMATS; do
    for b in "${bins[@]}"; do
      timed "$T/mesh-$b-$ext" "$(binary "$b")" mesh "$SCENE" --resolution "$RES" -o "$T/$b.$ext" --json
      json "$T/mesh-$b-$ext.json" "['seconds']['write']" >> "$T/write-$b-$ext"
    done
  done
  if [[ $READS == 1 ]]; then
    for ext in $FORMATS; do
      for b in "${bins[@]}"; do
        timed "$T/read-$b-$ext" "$(binary "$b")" check "$T/new.$ext" --no-self-intersections --json
        json "$T/read-$b-$ext.json" "['seconds']['load']" >> "$T/load-$b-$ext"
      done
    done
  fi
done
tri=$(json "$T/mesh-new-glb.json" "['triangles']" 2>/dev/null || echo "?")
echo "# triangles: $tri; load average at end: $(cut -d' ' -f1-3 /proc/loadavg)"
echo
echo "| output | binary | whole process (s) | peak RSS (MB) | write phase (s) | write / glb write | whole / glb whole | file (MB) |"
echo "|---|---|---|---|---|---|---|---|"
for b in "${bins[@]}"; do
  gw=$(median < "$T/write-$b-glb" 2>/dev/null || echo 0)
  gt=$(awk '{print $1}' "$T/mesh-$b-glb" 2>/dev/null | median || echo 0)
  for ext in $FORMATS; do
    w=$(awk '{print $1}' "$T/mesh-$b-$ext" | median)
    m=$(awk '{print $2}' "$T/mesh-$b-$ext" | median)
    wr=$(median < "$T/write-$b-$ext")
    size=$(stat -c %s "$T/$b.$ext" | awk '{printf "%.1f", $1/1e6}')
    awk -v e="$ext" -v b="$b" -v w="$w" -v m="$m" -v wr="$wr" -v gw="$gw" -v gt="$gt" -v s="$size" 'BEGIN {
      printf "| .%s | %s | %.2f | %s | %.3f | %s | %s | %s |\n", e, b, w, m, wr,
        (gw > 0 ? sprintf("%.2f", wr / gw) : "-"), (gt > 0 ? sprintf("%+.0f %%", 100 * (w / gt - 1)) : "-"), s }'
  done
done
if [[ $READS == 1 ]]; then
  echo
  echo "| file | reader | load (s, seconds.load) | whole check process (s) | peak RSS (MB) |"
  echo "|---|---|---|---|---|"
  for ext in $FORMATS; do
    for b in "${bins[@]}"; do
      l=$(median < "$T/load-$b-$ext")
      w=$(awk '{print $1}' "$T/read-$b-$ext" | median)
      m=$(awk '{print $2}' "$T/read-$b-$ext" | median)
      printf '| .%s | %s | %.3f | %.2f | %s |\n' "$ext" "$b" "$l" "$w" "$m"
    done
  done
fi
