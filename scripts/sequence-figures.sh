#!/bin/sh
# Temporal reuse figures for docs/rendering.md ("Sequences"): the issue's 36-frame orbits of
# 10 degrees per frame around csg.json and showcase.json, rendered with reuse and, for the
# comparison, without it (--compare), plus a contact sheet of every third frame per scene.
#   scripts/sequence-figures.sh build/apps/sdfkit [SIZE]   (default 128; writes docs/images/orbit-*.png)
set -eu
SDFKIT=${1:-build/apps/sdfkit}
SIZE=${2:-128}
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
mkdir -p "$ROOT/docs/images"
for s in csg showcase; do
  for tracer in sphere enhanced; do
    mkdir -p "$T/$s-$tracer"
    "$SDFKIT" render "$ROOT/data/scenes/$s.json" -o "$T/$s-$tracer/%02d.png" --frames 36 --orbit 10 \
      --width "$SIZE" --height "$SIZE" --tracer "$tracer" --compare --json > "$T/$s-$tracer.json"
    /usr/bin/python3 - "$T/$s-$tracer.json" "$s" "$tracer" <<'PY'
import json, sys
r = json.load(open(sys.argv[1])); f = r["per_frame"]; rest = f[1:]
base = sum(x["no_reuse"]["trace_evaluations"] for x in rest) / len(rest)
reuse = sum(x["trace_evaluations"] for x in rest) / len(rest)
worst = min(x["no_reuse"]["trace_evaluations"] / x["trace_evaluations"] for x in rest)
reused = sum(x["reused_fraction"] for x in rest) / len(rest)
miss = sum(x["certified_miss_fraction"] for x in rest) / len(rest)
q = sum(x["reuse_queries"] for x in rest) / len(rest)
t_re = sum(x["seconds"] for x in rest) / len(rest) * 1e3
t_no = sum(x["no_reuse"]["seconds"] for x in rest) / len(rest) * 1e3
print(f"| {sys.argv[2]} | {sys.argv[3]} | {f[0]['trace_evaluations']} | {base:.0f} | {reuse:.0f} | {base/reuse:.2f}x ({worst:.2f}x) | "
      f"{100*reused:.1f} % + {100*miss:.1f} % | {q:.0f} | {r['max_difference']} | {r['min_fraction_within_1']:.4f} | "
      f"{r['hit_mismatches']} | {t_no:.1f} / {t_re:.1f} |")
PY
  done
  /usr/bin/python3 - "$T/$s-sphere" "$ROOT/docs/images/orbit-$s.png" <<'PY'
import sys
from PIL import Image
frames = [Image.open(f"{sys.argv[1]}/{i:02d}.png").convert("RGB") for i in range(0, 36, 3)]
w, h = frames[0].size
sheet = Image.new("RGB", (6 * w, 2 * h))
for k, im in enumerate(frames):
    sheet.paste(im, ((k % 6) * w, (k // 6) * h))
sheet.save(sys.argv[2], optimize=True)
PY
done
