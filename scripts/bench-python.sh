#!/bin/sh
# Python against the command line, and a NumPy-written SDF meshed by sdfkit against fogleman/sdf's
# approach (NumPy on every grid point, then skimage's marching cubes), side by side in one run
# with the runs interleaved; median wall time and peak RSS of the whole process (/usr/bin/time).
#   scripts/bench-python.sh [BUILD]        RUNS=5; needs `make python` and python3-skimage
set -eu
BUILD=${1:-build}
RUNS=${RUNS:-5}
SRC=$(cd "$(dirname "$0")/.." && pwd)
PY=/usr/bin/python3
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
export PYTHONPATH="$BUILD/python"
if ! $PY -c "import skimage" 2>/dev/null; then  # only the comparison needs it
  SUDO=""; [ "$(id -u)" != 0 ] && SUDO=sudo
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends python3-skimage
fi
run() {  # label command... -> appends "seconds rss_kb" and the case's JSON line
  label=$1; shift
  /usr/bin/time -f "%e %M" -o "$OUT/t" "$@" > "$OUT/j" 2>/dev/null
  echo "$(cat "$OUT/t") $(tail -n 1 "$OUT/j")" >> "$OUT/$label"
}
i=0
while [ $i -lt "$RUNS" ]; do
  run cli512 "$BUILD/apps/sdfkit" mesh "$SRC/data/scenes/csg.json" -o "$OUT/cli.glb" --voxel-size 0.003125
  run py512 $PY "$SRC/scripts/bench_python.py" csg-python 512 "$OUT/py.glb"
  run np256 $PY "$SRC/scripts/bench_python.py" numpy-sdfkit 256 "$OUT/np.stl"
  run sk256 $PY "$SRC/scripts/bench_python.py" numpy-skimage 256 "$OUT/sk.stl"
  i=$((i + 1))
done
cmp -s "$OUT/cli.glb" "$OUT/py.glb" && same=yes || same=NO
$PY - "$OUT" "$same" <<'PY'
import json, statistics, sys
out, same = sys.argv[1], sys.argv[2]
def load(label):
    rows = []
    for line in open(f"{out}/{label}"):
        sec, rss, rest = line.split(" ", 2)
        rows.append((float(sec), float(rss) / 1024, json.loads(rest) if rest.strip().startswith("{") else {}))
    return rows
print("| case | wall s (median; all runs) | peak RSS MB | triangles | zero-area triangles |")
print("|---|---|---|---|---|")
for label, name in (("cli512", "csg 512, CLI `sdfkit mesh`"), ("py512", "csg 512, Python `sdfkit.load(...).save(...)`"),
                    ("np256", "NumPy CSG at 256, `sdfkit.custom` (dc)"), ("sk256", "NumPy CSG at 256, NumPy grid + skimage marching cubes")):
    rows = load(label)
    t = statistics.median(r[0] for r in rows)
    m = statistics.median(r[1] for r in rows)
    j = rows[-1][2]
    print(f"| {name} | {t:.2f} ({', '.join(f'{r[0]:.2f}' for r in rows)}) | {m:.0f} | {j.get('triangles', '')} | {j.get('zero_area', '')} |")
print(f"\nPython and CLI .glb identical: {same}")
PY
