#!/bin/bash
# What the intersection-free guarantee costs (issue 13): the dc mesh stage (`seconds.mesh`) and
# its check and repair (`mesh_detail.seconds.intersections`) at resolution 512, for a build of
# the commit before the guarantee (96f63d7), this build, and this build with --no-repair, run
# alternately; outputs in a tmpfs.
# Usage: scripts/bench-repair-cost.sh BEFORE_SDFKIT [SDFKIT]   (RUNS=3 SCENES="csg gyroid")
#   BEFORE_SDFKIT: e.g. git archive 96f63d7 | tar -x -C /tmp/b96 && cmake -S /tmp/b96 -B /tmp/b96/build
#   -G Ninja -DCMAKE_BUILD_TYPE=Release && cmake --build /tmp/b96/build --target sdfkit sdfkit-core
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
[ $# -ge 1 ] || { echo "usage: $0 BEFORE_SDFKIT [SDFKIT]" >&2; exit 2; }
A=$(realpath "$1"); N=$(realpath "${2:-$ROOT/build/apps/sdfkit}")
cd "$ROOT"; T=$(mktemp -d -p /dev/shm)
trap 'rm -rf "$T"' EXIT
for s in ${SCENES:-csg gyroid}; do for i in $(seq "${RUNS:-3}"); do
  for c in before main norepair; do
    extra=(); case $c in before) cmd=("$A");; main) cmd=("$N");; norepair) cmd=("$N"); extra=(--no-repair);; esac
    if ! "${cmd[@]}" mesh "${extra[@]}" "data/scenes/$s.json" -o "$T/x.glb" --resolution 512 --json 2>"$T/err" >"$T/r.json"; then
      echo "bench-repair-cost: $c failed on $s:" >&2; cat "$T/err" >&2; exit 1
    fi
    python3 -c "import json;d=json.load(open('$T/r.json'));md=d.get('mesh_detail',{});print('$s $c',round(d['seconds']['mesh'],3), round(md.get('seconds',{}).get('intersections',0),3), d['triangles'])"
  done; echo "load $(cut -d' ' -f1 /proc/loadavg)"
done; done
