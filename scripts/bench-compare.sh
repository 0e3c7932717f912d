#!/bin/sh
# Before/after in one run: the same cases with two sdfkit binaries, runs interleaved (A B A B ...)
# so that the VM's drift hits both alike; prints the median wall time and peak RSS of each.
#   scripts/bench-compare.sh OLD/sdfkit NEW/sdfkit        RUNS=5 (runs per case and binary)
set -eu
A=$1
B=$2
RUNS=${RUNS:-5}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
run() {  # binary label args... -> appends "seconds rss_kb" to $OUT/label
  bin=$1; label=$2; shift 2
  /usr/bin/time -f "%e %M" -o "$OUT/t" "$bin" "$@" >/dev/null 2>&1
  cat "$OUT/t" >> "$OUT/$label"
}
case_() {
  name=$1; shift
  i=0
  while [ $i -lt "$RUNS" ]; do
    run "$A" "$name.a" "$@"
    run "$B" "$name.b" "$@"
    i=$((i + 1))
  done
  python3 - "$name" "$OUT/$name.a" "$OUT/$name.b" <<'PY'
import statistics, sys
name, fa, fb = sys.argv[1:]
def load(f):
    rows = [tuple(map(float, l.split())) for l in open(f) if l.strip()]
    return statistics.median(r[0] for r in rows), statistics.median(r[1] for r in rows) / 1024
(ta, ma), (tb, mb) = load(fa), load(fb)
print(f"| {name} | {ta:.2f} s, {ma:.0f} MB | {tb:.2f} s, {mb:.0f} MB | {100 * (tb - ta) / ta:+.1f} % |")
PY
}
echo "| case | before (median of $RUNS) | after (median of $RUNS) | time change |"
echo "|---|---|---|---|"
case_ csg-512 mesh data/scenes/csg.json -o "$OUT/x.glb" --voxel-size 0.003125
case_ csg-1024 mesh data/scenes/csg.json -o "$OUT/x.glb" --voxel-size 0.0015625
case_ city-512 mesh data/scenes/city.json -o "$OUT/x.glb" --resolution 512
