#!/bin/sh
# `pip install --no-build-isolation .` works offline and gives an importable, working sdfkit:
# installed into a folder of this test's own (--target), from the already built tree.
#   pip_install_test.sh BUILD_DIR SOURCE_DIR
set -eu
BUILD=$1
SRC=$2
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
SDFKIT_BUILD_DIR=$BUILD /usr/bin/python3 -m pip install --no-build-isolation --no-deps --no-index --no-cache-dir \
  --disable-pip-version-check --target "$TMP/site" "$SRC" > "$TMP/log" 2>&1 || { cat "$TMP/log"; exit 1; }
cd "$TMP"
PYTHONPATH="$TMP/site" /usr/bin/python3 - <<'PY'
import math, os, sys
import sdfkit
assert "/site/sdfkit/" in sdfkit.__file__, sdfkit.__file__
m = sdfkit.sphere(0.8).mesh(resolution=48, topology=True)
t = m.report["topology"]
exact = 4 / 3 * math.pi * 0.8 ** 3
assert t["closed"] and t["manifold"], t
assert abs(t["volume"] - exact) < 0.02 * exact, (t["volume"], exact)
print("pip-installed sdfkit", sdfkit.__version__, "from", sdfkit.__file__, "ok")
PY
