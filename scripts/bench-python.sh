#!/bin/sh
# Python against the command line, and a NumPy-written SDF meshed by sdfkit against fogleman/sdf's
# approach (NumPy on every grid point, then skimage's marching cubes), side by side in one run
# with the runs interleaved; median wall time and peak RSS of the whole process (/usr/bin/time).
#   scripts/bench-python.sh [BUILD]        RUNS=9; needs `make python` and python3-skimage
set -eu
BUILD=${1:-build}
RUNS=${RUNS:-9}
SRC=$(cd "$(dirname "$0")/.." && pwd)
PY=/usr/bin/python3
# Outputs go to memory (tmpfs): written to the disk, each run's time depends on the kernel's
# writeback of the previous run's 78 MB, which has nothing to do with who wrote it.
if [ -d /dev/shm ] && [ -w /dev/shm ]; then OUT=$(mktemp -d -p /dev/shm); else OUT=$(mktemp -d); fi
trap 'rm -rf "$OUT"' EXIT
export PYTHONPATH="$BUILD/python"
if ! $PY -c "import skimage" 2>/dev/null; then  # only the comparison needs it
  SUDO=""; [ "$(id -u)" != 0 ] && SUDO=sudo
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends python3-skimage
fi
run() {  # label command... -> appends "seconds rss_kb" to $OUT/label, the case's JSON to $OUT/label.i
  label=$1; shift
  /usr/bin/time -f "%e %M" -o "$OUT/t" "$@" > "$OUT/$label.$i" 2>/dev/null
  cat "$OUT/t" >> "$OUT/$label"
}
i=0
while [ $i -lt "$RUNS" ]; do
  run cli512 "$BUILD/apps/sdfkit" mesh "$SRC/data/scenes/csg.json" -o "$OUT/cli.glb" --voxel-size 0.003125 --json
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
    for i, line in enumerate(open(f"{out}/{label}")):
        sec, rss = line.split()
        with open(f"{out}/{label}.{i}") as f:
            rows.append((float(sec), float(rss) / 1024, json.load(f)))
    return rows
print("| case | wall s (median; all runs) | peak RSS MB | triangles | zero-area triangles |")
print("|---|---|---|---|---|")
rows = {}
for label, name in (("cli512", "csg 512, CLI `sdfkit mesh`"), ("py512", "csg 512, Python `sdfkit.load(...).save(...)`"),
                    ("np256", "NumPy CSG at 256, `sdfkit.custom` (dc)"), ("sk256", "NumPy CSG at 256, NumPy grid + skimage marching cubes")):
    rows[label] = load(label)
    t = statistics.median(r[0] for r in rows[label])
    m = statistics.median(r[1] for r in rows[label])
    j = rows[label][-1][2]
    print(f"| {name} | {t:.2f} ({', '.join(f'{r[0]:.2f}' for r in rows[label])}) | {m:.0f} | {j.get('triangles', '')} | {j.get('zero_area', '')} |")
# The job alone, inside the process: the CLI's own total (--json: from reading the scene to the
# file written) against Python's from sdfkit.load() to save() returning (after the import).
cli = statistics.median(r[2]["seconds"]["total"] for r in rows["cli512"])
py = statistics.median(r[2]["job_seconds"] for r in rows["py512"])
print(f"\nThe job inside the process (median): CLI {cli:.3f} s, Python {py:.3f} s ({100 * (py / cli - 1):+.1f} %)")
wall_cli = statistics.median(r[0] for r in rows["cli512"])
wall_py = statistics.median(r[0] for r in rows["py512"])
print(f"Whole process (median): CLI {wall_cli:.2f} s, Python {wall_py:.2f} s ({100 * (wall_py / wall_cli - 1):+.1f} %)")
imp = statistics.median(r[2]["seconds"] for r in rows["py512"])
print(f"Python from before `import sdfkit` to save() returning (median): {imp:.3f} s, against the CLI's whole process "
      f"{wall_cli:.2f} s ({100 * (imp / wall_cli - 1):+.1f} %); the rest of Python's process is the interpreter's own start and exit")
print(f"Python and CLI .glb identical: {same}")
PY
