#!/bin/sh
# make fuzz: builds the libFuzzer targets (tests/fuzz/, clang-14, ASan+UBSan) in build-fuzz and
# runs each for FUZZ_SECONDS (default 60) on a corpus seeded from data/ (meshes and level sets
# written by the normal build's sdfkit from data/scenes at small resolutions) and the saved
# regressions. Findings go to build-fuzz/artifacts/<target>/; copy each, named for the bug, to
# tests/fuzz/regressions/<target>/ (the normal suite replays them). Exit 1 on any finding.
#   FUZZ_SECONDS=600 FUZZ_TARGETS="ply stl" scripts/fuzz.sh build/apps/sdfkit
set -eu
SDFKIT=${1:-build/apps/sdfkit}
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
B=${BUILD_FUZZ:-$ROOT/build-fuzz}
SECONDS_PER_TARGET=${FUZZ_SECONDS:-60}
TARGETS=${FUZZ_TARGETS:-"scene glb gltf obj ply stl off vdb"}
JOBS=${JOBS:-$(nproc)}
if [ ! -f "$B/build.ninja" ]; then
  CC=clang-14 CXX=clang++-14 cmake -S "$ROOT" -B "$B" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSDFKIT_FUZZ=ON \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" \
    -DSDFKIT_BUILD_TESTS=OFF -DSDFKIT_BUILD_BENCH=OFF -DSDFKIT_WITH_PYTHON=OFF >/dev/null
fi
targets=""
for t in $TARGETS; do targets="$targets fuzz_$t"; done
# shellcheck disable=SC2086
cmake --build "$B" -j "$JOBS" --target $targets

# Seeds from data/: the scenes, and each scene written in every mesh format and as a level set.
S="$B/seeds"
if [ ! -f "$S/.done" ]; then
  rm -rf "$S"
  mkdir -p "$S/scene" "$S/glb" "$S/gltf" "$S/obj" "$S/ply" "$S/stl" "$S/off" "$S/vdb"
  for f in "$ROOT"/data/scenes/*.json; do
    n=$(basename "$f" .json)
    [ "$n" = city ] && continue  # 1 MB: above the fuzzers' input size; its node kinds are in the others
    cp "$f" "$S/scene/"
  done
  for n in blob csg materials twisted; do
    f="$ROOT/data/scenes/$n.json"
    "$SDFKIT" mesh "$f" -o "$S/glb/$n.glb" --resolution 6 >/dev/null
    # compact glTF (KHR_mesh_quantization, EXT_meshopt_compression, COLOR_0): the reader's
    # decoding paths
    "$SDFKIT" mesh "$f" -o "$S/glb/$n-quantized.glb" --resolution 6 --quantize >/dev/null
    "$SDFKIT" mesh "$f" -o "$S/glb/$n-compact.glb" --resolution 6 --quantize --compress --vertex-colors >/dev/null
    "$SDFKIT" mesh "$f" -o "$S/gltf/$n.gltf" --resolution 6 >/dev/null
    for ext in obj ply stl off; do "$SDFKIT" mesh "$f" -o "$S/$ext/$n.$ext" --resolution 6 >/dev/null; done
    "$SDFKIT" mesh "$f" -o "$S/ply/$n-ascii.ply" --resolution 6 --ascii >/dev/null
    "$SDFKIT" mesh "$f" -o "$S/stl/$n-ascii.stl" --resolution 6 --ascii >/dev/null
    "$SDFKIT" sample "$f" -o "$S/vdb/$n.vdb" --resolution 8 >/dev/null
  done
  # The harness reads one file: a .gltf with its buffer embedded as a data: URI.
  for g in "$S"/gltf/*.gltf; do
    /usr/bin/python3 - "$g" <<'PY'
import base64, json, os, sys
p = sys.argv[1]
doc = json.load(open(p))
for b in doc.get("buffers", []):
    if "uri" in b and not b["uri"].startswith("data:"):
        binp = os.path.join(os.path.dirname(p), b["uri"])
        b["uri"] = "data:application/octet-stream;base64," + base64.b64encode(open(binp, "rb").read()).decode()
        os.remove(binp)
json.dump(doc, open(p, "w"), separators=(",", ":"))
PY
  done
  touch "$S/.done"
fi

mkdir -p "$B/tmp" "$B/logs"
status=0
for t in $TARGETS; do
  mkdir -p "$B/corpus/$t" "$B/artifacts/$t"
  reg="$ROOT/tests/fuzz/regressions/$t"
  dirs="$B/corpus/$t $S/$t"
  [ -d "$reg" ] && dirs="$dirs $reg"
  log="$B/logs/$t.log"
  echo "fuzz $t: ${SECONDS_PER_TARGET} s"
  # -rss_limit_mb: a reader that allocates what a lying header declares is a finding. OpenVDB
  # allocates a string of the length a .vdb declares (up to 4 GB) before reading it, which
  # sdfkit cannot stop (docs/testing.md): the vdb target gets 5 GB, whole seeds (-max_len) and
  # not the saved regression of that kind (it would stop the run at once).
  rss=2560
  maxlen=65536
  if [ "$t" = vdb ]; then rss=5000; maxlen=131072; dirs="$B/corpus/$t $S/$t"; fi
  if TMPDIR="$B/tmp" ASAN_OPTIONS=detect_leaks=1 LSAN_OPTIONS="suppressions=$ROOT/tests/sanitizers/lsan.supp" UBSAN_OPTIONS=print_stacktrace=1 \
      "$B/tests/fuzz/fuzz_$t" -max_total_time="$SECONDS_PER_TARGET" -max_len=$maxlen -timeout=20 -rss_limit_mb=$rss -malloc_limit_mb=$rss \
      -print_final_stats=1 -artifact_prefix="$B/artifacts/$t/" $dirs >"$log" 2>&1; then
    result=ok
  else
    result="FINDING (see $log and $B/artifacts/$t/)"
    status=1
  fi
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1 || true)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || true)
  took=$(grep -o 'Done [0-9]* runs in [0-9]* second' "$log" | grep -o 'in [0-9]*' | grep -o '[0-9]*' | tail -1 || true)
  line="fuzz $t: ${took:-?} s (limit ${SECONDS_PER_TARGET} s), ${execs:-?} executions, coverage ${cov:-?} edges, corpus $(ls "$B/corpus/$t" | wc -l) inputs: $result"
  echo "$line"
  echo "$(date -u +%FT%TZ) $line" >> "$B/logs/summary.txt"
done
exit $status
