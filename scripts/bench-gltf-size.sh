#!/bin/sh
# Compact glTF (issue 18): file size and write time of `sdfkit mesh` on csg.json and showcase.json
# at the default resolution (256, dc) with and without --quantize / --compress.
# Usage: scripts/bench-gltf-size.sh [build/apps/sdfkit] [RESOLUTION]
set -eu
SDFKIT="${1:-build/apps/sdfkit}"
RES="${2:-256}"
T="$(mktemp -d)"
trap 'rm -rf "$T"' EXIT
printf '%-10s %-22s %12s %7s %9s\n' scene flags bytes ratio write_s
for s in csg showcase; do
  base=""
  for flags in "" "--quantize" "--compress" "--quantize --compress"; do
    out="$T/$s.glb"
    # shellcheck disable=SC2086
    w=$("$SDFKIT" mesh "data/scenes/$s.json" -o "$out" --resolution "$RES" $flags --json |
        python3 -c 'import json,sys; print(json.load(sys.stdin)["seconds"]["write"])')
    bytes=$(stat -c %s "$out")
    [ -z "$base" ] && base=$bytes
    printf '%-10s %-22s %12s %7s %9s\n' "$s" "${flags:-(plain)}" "$bytes" \
      "$(python3 -c "print(f'{$bytes/$base:.3f}')")" "$w"
  done
done
