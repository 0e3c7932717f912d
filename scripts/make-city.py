#!/usr/bin/env python3
"""Writes data/scenes/city.json: a procedural city of 10,000 primitives (boxes, spheres and
capsules) joined by unions and smooth unions. Deterministic (fixed seed).
Usage: scripts/make-city.py [OUT]"""
import json, random, sys

random.seed(20261214)
N = 100                      # 100 x 100 lots
LOT = 0.02                   # lot size in world units (the city spans [-1, 1] in x and z)
prims = 0
districts = []
for bi in range(10):
    for bj in range(10):     # 100 districts of 10 x 10 lots, each a smooth union of 100 primitives
        members = []
        for i in range(10):
            for j in range(10):
                x = -1 + (bi * 10 + i + 0.5) * 2 / N
                z = -1 + (bj * 10 + j + 0.5) * 2 / N
                r = random.random()
                w = LOT * random.uniform(0.25, 0.42)
                hgt = random.choice([0.02, 0.03, 0.05, 0.08]) * random.uniform(0.6, 1.6)
                if r < 0.6:
                    node = {"type": "translate", "offset": [round(x, 5), round(hgt / 2, 5), round(z, 5)],
                            "child": {"type": "box", "half_extents": [round(w, 5), round(hgt / 2, 5), round(w, 5)]}}
                elif r < 0.8:
                    rad = round(w * 1.1, 5)
                    node = {"type": "translate", "offset": [round(x, 5), rad, round(z, 5)],
                            "child": {"type": "sphere", "radius": rad}}
                else:
                    rad = round(w * 0.6, 5)
                    node = {"type": "capsule", "a": [round(x - w, 5), rad, round(z, 5)],
                            "b": [round(x + w, 5), round(hgt, 5), round(z, 5)], "radius": rad}
                members.append(node)
                prims += 1
        kind = "smooth_union" if (bi + bj) % 2 == 0 else "union"
        d = {"type": kind, "children": members}
        if kind == "smooth_union":
            d["k"] = 0.004
        districts.append(d)
scene = {
    "description": "Procedural city: 10,000 primitives (boxes, spheres, capsules) in 100 districts joined by unions and smooth unions (scripts/make-city.py).",
    "bounds": {"min": [-1.02, -0.04, -1.02], "max": [1.02, 0.16, 1.02]},
    "camera": {"eye": [1.6, 1.1, 1.9], "target": [0, 0, 0], "fov": 40},
    "sdf": {"type": "union", "children": [
        {"type": "translate", "offset": [0, -0.02, 0], "child": {"type": "box", "half_extents": [1.01, 0.02, 1.01]}}
    ] + districts},
}
assert prims == 10000
out = sys.argv[1] if len(sys.argv) > 1 else "data/scenes/city.json"
with open(out, "w") as f:
    json.dump(scene, f, separators=(",", ":"))
    f.write("\n")
print(f"wrote {out}: {prims} primitives")
