#!/bin/sh
# sdfkit mesh --tiles over MPI ranks on loopback (docs/scale-out.md): 2 and 4 ranks give the
# bytes of one process; a parts folder gets its index; a killed rank fails the job, names the
# rank and leaves no index. Usage: mpi_tiles_test.sh SDFKIT SOURCE_DIR WORK_DIR
set -u
SDFKIT=$1
SRC=$2
WORK=$3
rm -rf "$WORK"
mkdir -p "$WORK"
fail() { echo "FAIL: $*"; exit 1; }
command -v mpirun >/dev/null 2>&1 || fail "mpirun missing (scripts/install-deps.sh installs openmpi-bin)"
# CI runs as root; Open MPI refuses that unless told. Loopback only, shared memory between ranks.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_btl=self,vader OMPI_MCA_plm=isolated OMPI_MCA_rmaps_base_oversubscribe=1
# A per-test session folder, so parallel tests never share Open MPI's files.
export TMPDIR="$WORK/tmp"
mkdir -p "$TMPDIR"
MPIRUN="mpirun --oversubscribe"

for scene in csg gyroid showcase; do
  JOB="mesh $SRC/data/scenes/$scene.json --resolution 72 --tiles 3,1,2"
  $SDFKIT $JOB -o "$WORK/$scene-1.glb" >/dev/null 2>"$WORK/$scene-1.err" || fail "$scene: one process"
  grep '^sdfkit: warning' "$WORK/$scene-1.err" | sort >"$WORK/$scene-1.warnings"
  for np in 2 4; do
    $MPIRUN -np $np $SDFKIT $JOB -o "$WORK/$scene-$np.glb" --json >"$WORK/$scene-$np.json" 2>"$WORK/$scene-$np.err" ||
      fail "$scene: mpirun -np $np: $(cat "$WORK/$scene-$np.err")"
    cmp -s "$WORK/$scene-1.glb" "$WORK/$scene-$np.glb" || fail "$scene: $np ranks differ from one process"
    # The same warnings, word for word (the thin-feature one names the same tiles).
    grep '^sdfkit: warning' "$WORK/$scene-$np.err" | sort | cmp -s - "$WORK/$scene-1.warnings" ||
      fail "$scene: the warnings of $np ranks differ: $(cat "$WORK/$scene-$np.err") vs $(cat "$WORK/$scene-1.warnings")"
    python3 - "$WORK/$scene-$np.json" "$np" <<'PY' || fail "$scene: report of $np ranks"
import json, sys
r = json.load(open(sys.argv[1])); np_ = int(sys.argv[2])
assert r["rank_count"] == np_, r["rank_count"]
ranks = r["ranks"]
assert len(ranks) == np_ and sorted(x["rank"] for x in ranks) == list(range(np_))
tiles = sorted(t for x in ranks for t in x["tiles"])
assert tiles == list(range(6)), tiles
assert all(x["ok"] and x["peak_rss_mb"] > 0 and x["seconds"] > 0 for x in ranks)
assert sum(x["triangles"] for x in ranks) == sum(p["triangles"] for p in r["parts"])
PY
  done
  if [ "$scene" = showcase ]; then  # thin features: the warning says where and what to do
    grep -q "most in tiles .* (half the current one)" "$WORK/$scene-1.warnings" ||
      fail "showcase: thin-feature warning without tiles: $(cat "$WORK/$scene-1.warnings")"
  fi
  rm -rf "$WORK/$scene-"*.glb.parts
  [ -z "$(ls -d "$WORK"/*.parts 2>/dev/null)" ] || fail "$scene: parts folder of a merged output left behind"
done

# A folder output: parts of every rank, the index written by rank 0.
$MPIRUN -np 2 $SDFKIT mesh "$SRC/data/scenes/csg.json" --resolution 64 --tiles 2,2,1 -o "$WORK/parts/" >/dev/null 2>&1 ||
  fail "folder output"
[ -f "$WORK/parts/index.gltf" ] && [ -f "$WORK/parts/manifest.json" ] || fail "no index after a complete run"
python3 - "$WORK/parts/manifest.json" <<'PY' || fail "manifest workers"
import json, sys
m = json.load(open(sys.argv[1]))
assert sorted({t["worker"] for t in m["tiles"]}) == [0, 1], m["tiles"]
PY

# A killed rank: the job fails, mpirun names the rank, and no index points at missing parts
# (the old index of the folder is removed before any rank starts).
cp -r "$WORK/parts" "$WORK/killed"
rm -f "$WORK/killed"/tile_*
SDFKIT_TEST_KILL_TILE=1 $MPIRUN -np 2 $SDFKIT mesh "$SRC/data/scenes/csg.json" --resolution 64 --tiles 2,2,1 \
  -o "$WORK/killed/" >"$WORK/killed.out" 2>"$WORK/killed.err"
rc=$?
[ $rc -ne 0 ] || fail "a killed rank: exit code 0"
grep -q "exited on signal 9" "$WORK/killed.err" || fail "a killed rank: no message naming it: $(cat "$WORK/killed.err")"
[ ! -e "$WORK/killed/index.gltf" ] && [ ! -e "$WORK/killed/manifest.json" ] || fail "a killed rank left an index"
# Merging what is there names the missing tile.
$SDFKIT merge "$WORK/killed" >/dev/null 2>"$WORK/merge.err" && fail "merge of an incomplete folder succeeded"
grep -q "tiles have no part yet" "$WORK/merge.err" || fail "merge message: $(cat "$WORK/merge.err")"
# A bad input under mpirun: every rank reports it through rank 0, exit code 2, nothing written.
echo '{"sdf": {"type": "sphere", "radius": -1}}' >"$WORK/bad.json"
$MPIRUN -np 2 $SDFKIT mesh "$WORK/bad.json" --resolution 32 --tiles 2,1,1 -o "$WORK/bad/" >/dev/null 2>"$WORK/bad.err"
rc=$?
[ $rc -eq 2 ] || fail "a bad input under mpirun: exit code $rc, expected 2"
grep -q "sdfkit: error: rank 0: $WORK/bad.json: /sdf/radius: expected a positive number, got -1" "$WORK/bad.err" ||
  fail "a bad input under mpirun: message: $(cat "$WORK/bad.err")"
[ ! -e "$WORK/bad" ] || fail "a bad input under mpirun wrote $WORK/bad"
echo "mpi_tiles: ok"
