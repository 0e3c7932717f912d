#!/bin/sh
# The installed CMake package works: install into a temporary prefix, build examples/consumer
# against it with find_package(sdfkit), run it, and check with the installed `sdfkit check`
# that the mesh it wrote is closed, 2-manifold, oriented and of genus 1 (the cylinder bores one hole).
# Usage: package_test.sh BUILD_DIR SOURCE_DIR
set -eu
BUILD=$1
SRC=$2
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
cmake --install "$BUILD" --prefix "$T/prefix" >/dev/null
test -f "$T/prefix/lib/cmake/sdfkit/sdfkitConfig.cmake"
test -f "$T/prefix/lib/cmake/sdfkit/sdfkitConfigVersion.cmake"
test -f "$T/prefix/include/sdfkit/sdfkit.h"
test -x "$T/prefix/bin/sdfkit"
# the man page and completion scripts, as the installed sdfkit generates them
"$T/prefix/bin/sdfkit" man | cmp - "$T/prefix/share/man/man1/sdfkit.1"
"$T/prefix/bin/sdfkit" completion bash | cmp - "$T/prefix/share/bash-completion/completions/sdfkit"
"$T/prefix/bin/sdfkit" completion zsh | cmp - "$T/prefix/share/zsh/vendor-completions/_sdfkit"
cmake -S "$SRC/examples/consumer" -B "$T/build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$T/prefix" >/dev/null
cmake --build "$T/build" >/dev/null
"$T/build/consumer" "$T/out.glb"
# a consumer of one module only (sdfkit::eval)
test "$("$T/build/consumer_eval")" = "-1 1"
"$T/prefix/bin/sdfkit" check "$T/out.glb" --json > "$T/report.json"
python3 - "$T/report.json" <<'PY'
import json, sys
t = json.load(open(sys.argv[1]))["topology"]["a"]
assert t["closed"] and t["manifold"] and t["oriented"] and t["genus"] == 1 and t["volume"] > 0, t
print("installed package: consumer mesh closed, 2-manifold, %d triangles, volume %.4f" % (t["triangles"], t["volume"]))
PY
