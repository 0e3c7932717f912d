"""Tiled meshing from Python (docs/scale-out.md): a scene built in Python meshed in tiles welds
into the untiled mesh (same triangles, same vertex positions), parts folders get an index, and a
job array of single tiles merges into the bytes of one run."""
import json
import os
import tempfile
import unittest

import struct

import numpy as np

import sdfkit


class _Glb:
    """The vertices and triangles of a .glb sdfkit wrote (every primitive, one shared vertex array)."""

    def __init__(self, path):
        data = open(path, "rb").read()
        json_len = struct.unpack("<I", data[12:16])[0]
        doc = json.loads(data[20:20 + json_len])
        binary = data[20 + json_len + 8:]

        def accessor(i, dtype, width):
            a = doc["accessors"][i]
            v = doc["bufferViews"][a["bufferView"]]
            start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
            components = 3 if a["type"] == "VEC3" else 1
            return np.frombuffer(binary, dtype, a["count"] * components, start).reshape(-1, width)

        tris = []
        for mesh in doc["meshes"]:
            for prim in mesh["primitives"]:
                self.vertices = accessor(prim["attributes"]["POSITION"], np.float32, 3)
                tris.append(accessor(prim["indices"], np.uint32, 3))
        self.triangles = np.concatenate(tris)


def canonical(mesh):
    """Triangles as position bit patterns, rotated to start at their smallest corner, sorted."""
    v = np.ascontiguousarray(mesh.vertices, dtype=np.float32).view(np.uint32)
    t = v[np.asarray(mesh.triangles)]  # (n, 3, 3)
    rows = [np.roll(t, -r, axis=1).reshape(len(t), 9) for r in range(3)]
    keys = np.stack(rows)  # (3, n, 9)
    best = keys[0].copy()
    for r in keys[1:]:
        take = np.zeros(len(best), bool)
        undecided = np.ones(len(best), bool)
        for c in range(9):
            lt = undecided & (r[:, c] < best[:, c])
            gt = undecided & (r[:, c] > best[:, c])
            take |= lt
            undecided &= ~(lt | gt)
        best[take] = r[take]
    return best[np.lexsort(best.T[::-1])]


class Tiles(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="sdfkit-tiles-")
        self.shape = sdfkit.smooth_union(sdfkit.sphere(0.6).translate([0.3, 0, 0]),
                                         sdfkit.box([0.4, 0.4, 0.4]).translate([-0.3, 0.1, 0]), k=0.1)

    def test_tiles_weld_into_the_untiled_mesh(self):
        out = os.path.join(self.tmp, "tiled.glb")
        report = self.shape.mesh_tiles(out, tiles=(2, 1, 2), resolution=64)
        self.assertEqual(report["tile_count"], 4)
        whole = self.shape.mesh(resolution=64)
        self.assertEqual(report["triangles"], len(whole))
        merged = _Glb(out)
        folder = os.path.join(self.tmp, "parts") + "/"
        r2 = self.shape.mesh_tiles(folder, tiles=(2, 1, 2), resolution=64)
        self.assertTrue(r2["index_written"])
        self.assertTrue(os.path.exists(os.path.join(folder, "index.gltf")))
        manifest = json.load(open(os.path.join(folder, "manifest.json")))
        self.assertEqual(sum(t["triangles"] for t in manifest["tiles"]), len(whole))
        np.testing.assert_array_equal(canonical(merged), canonical(whole))

    def test_single_tiles_then_merge_equal_one_run(self):
        folder = os.path.join(self.tmp, "array") + "/"
        one = os.path.join(self.tmp, "one.glb")
        merged = os.path.join(self.tmp, "merged.glb")
        self.shape.mesh_tiles(one, tiles=(1, 2, 2), resolution=48)
        for i in range(4):
            r = self.shape.mesh_tiles(folder, tiles=(1, 2, 2), resolution=48, tile=i)
            self.assertFalse(r["index_written"])
        report = sdfkit.merge(folder, merged)
        self.assertEqual(len(report["parts"]), 4)
        self.assertEqual(open(merged, "rb").read(), open(one, "rb").read())

    def test_bad_tiles_raise_value_error_naming_the_option(self):
        with self.assertRaises(ValueError) as e:
            self.shape.mesh_tiles(os.path.join(self.tmp, "x.glb"), tiles=(0, 1, 1), resolution=32)
        self.assertIn("tiles: expected three tile counts in [1, 1024], got 0", str(e.exception))
        self.assertFalse(os.path.exists(os.path.join(self.tmp, "x.glb")))


if __name__ == "__main__":
    unittest.main()
