#!/bin/sh
# Refactors keep output bytes: a few example scenes through every mesher, the sampler and every
# tracer must give the .glb, .vdb and .png bytes recorded in tests/data/scene-hashes.txt
# (recorded with scripts/scene-hashes.sh before the library refactor of issue 11).
# Usage: scene_hashes_test.sh SDFKIT SOURCE_DIR
set -eu
SDFKIT=$1
SRC=$2
out=$(SCENES="csg showcase materials twisted" "$SRC/scripts/scene-hashes.sh" "$SDFKIT")
fail=0
echo "$out" | while read -r line; do
  if ! grep -qxF "$line" "$SRC/tests/data/scene-hashes.txt"; then
    echo "changed: $line"
    exit 1
  fi
done || fail=1
n=$(echo "$out" | wc -l)
if [ "$fail" != 0 ] || [ "$n" != 32 ]; then echo "FAIL ($n outputs)"; exit 1; fi
echo "all $n outputs match the recorded hashes"
