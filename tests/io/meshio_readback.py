"""Every plain writer read back by a second, independent reader: Debian's python3-meshio (STL
binary and ASCII, ASCII PLY, OBJ, OFF) and, for binary PLY (meshio 5 reads a face element's
properties column by column, not row by row, so it cannot read faces that carry a `material`
after their index list), numpy structured records built from the file's own header.

One `sdfkit mesh` run per format of materials.json (three materials, a smooth blend) with
--vertex-colors; the report's triangle and vertex counts, the exact positions (the text formats
are shortest round-trip floats), the faces, the normals, the per-face materials and the sRGB
vertex colours are compared across the readers and with closed forms."""
import json
import os
import subprocess
import tempfile
import unittest

import meshio
import numpy as np

CLI = os.environ["SDFKIT_BINARY"]
SCENE = os.path.join(os.environ["SDFKIT_SOURCE_DIR"], "data", "scenes", "materials.json")


def srgb_byte(linear):
    c = np.clip(np.asarray(linear, dtype=float), 0.0, 1.0)
    return np.rint(255 * np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)).astype(int)


def binary_ply(path):
    """x y z nx ny nz red green blue per vertex, count + 3 ints + material per face, by the header."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode().splitlines()
    assert header[1] == "format binary_little_endian 1.0", header[1]
    types = {"float": "<f4", "uchar": "u1", "int": "<i4"}
    elements, current = [], None
    for line in header:
        w = line.split()
        if w[0] == "element":
            current = (w[1], int(w[2]), [])
            elements.append(current)
        elif w[0] == "property" and w[1] == "list":
            assert (w[2], w[3]) == ("uchar", "int"), line
            current[2].append(("count", "u1"))
            current[2].append((w[4], "<i4", (3,)))
        elif w[0] == "property":
            current[2].append((w[2], types[w[1]]))
    out, at = {}, end
    for name, count, fields in elements:
        dt = np.dtype(fields)
        out[name] = np.frombuffer(data, dtype=dt, count=count, offset=at)
        at += dt.itemsize * count
    assert at == len(data), (at, len(data))
    return out


class MeshioReadsWhatTheWritersWrite(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="meshio_readback_")
        cls.reports = {}
        for name, extra in [("bin.ply", []), ("ascii.ply", ["--ascii"]), ("m.obj", []), ("m.off", []),
                            ("bin.stl", []), ("ascii.stl", ["--ascii"])]:
            out = subprocess.run([CLI, "mesh", SCENE, "-o", os.path.join(cls.dir, name), "--resolution", "40",
                                  "--vertex-colors", "--json", *extra], check=True, capture_output=True, text=True)
            cls.reports[name] = json.loads(out.stdout)
        cls.ply = meshio.read(os.path.join(cls.dir, "ascii.ply"))
        cls.triangles = cls.reports["ascii.ply"]["triangles"]
        cls.vertices = cls.reports["ascii.ply"]["vertices"]

    def path(self, name):
        return os.path.join(self.dir, name)

    def faces(self, m):
        self.assertEqual([c.type for c in m.cells], ["triangle"])
        return m.cells[0].data

    def test_ascii_ply_counts_normals_materials_and_colours(self):
        m = self.ply
        self.assertEqual(m.points.shape, (self.vertices, 3))
        self.assertEqual(self.faces(m).shape, (self.triangles, 3))
        n = np.column_stack([m.point_data["nx"], m.point_data["ny"], m.point_data["nz"]])
        np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-5)
        material = m.cell_data["material"][0]
        self.assertEqual(sorted(set(material.tolist())), [1, 2, 3])  # red, green, blue: every face has one
        # Away from the smooth blend a face's corners have its material's colour: the most common
        # colour of each material's corners is the sRGB byte of its linear base colour.
        with open(SCENE) as f:
            materials = json.load(f)["materials"]
        rgb = np.column_stack([m.point_data["red"], m.point_data["green"], m.point_data["blue"]]).astype(int)
        for index, name in [(1, "red"), (2, "green"), (3, "blue")]:
            corners = self.faces(m)[material == index].ravel()
            colours, counts = np.unique(rgb[corners], axis=0, return_counts=True)
            self.assertEqual(colours[np.argmax(counts)].tolist(), srgb_byte(materials[name]["base_color"]).tolist(), name)
        self.assertGreater(len(np.unique(rgb, axis=0)), 20)  # the blend's gradient

    def test_binary_ply_equals_the_ascii_one(self):
        b = binary_ply(self.path("bin.ply"))
        v, f = b["vertex"], b["face"]
        np.testing.assert_array_equal(np.column_stack([v["x"], v["y"], v["z"]]), self.ply.points)
        for k in ["nx", "ny", "nz", "red", "green", "blue"]:
            np.testing.assert_array_equal(v[k], self.ply.point_data[k], k)
        self.assertTrue((f["count"] == 3).all())
        np.testing.assert_array_equal(f["vertex_indices"], self.faces(self.ply))
        np.testing.assert_array_equal(f["material"], self.ply.cell_data["material"][0])

    def test_off_has_the_same_points_and_faces(self):
        m = meshio.read(self.path("m.off"))
        # Shortest round-trip text: parsed as float32 (what was written), every bit is back.
        np.testing.assert_array_equal(m.points.astype(np.float32), self.ply.points)
        np.testing.assert_array_equal(self.faces(m), self.faces(self.ply))

    def test_obj_has_the_same_points_faces_and_normals_and_its_materials(self):
        m = meshio.read(self.path("m.obj"))
        np.testing.assert_array_equal(m.points.astype(np.float32), self.ply.points)
        np.testing.assert_array_equal(self.faces(m), self.faces(self.ply))
        n = np.column_stack([self.ply.point_data[k] for k in ["nx", "ny", "nz"]])
        np.testing.assert_array_equal(m.point_data["obj:vn"].astype(np.float32), n)
        with open(self.path("m.mtl")) as f:
            names = [line.split()[1] for line in f if line.startswith("newmtl ")]
        self.assertEqual(names, ["default", "red", "green", "blue"])

    def test_stl_binary_and_ascii_have_the_same_triangles_and_face_normals(self):
        want = self.ply.points[self.faces(self.ply)].reshape(-1, 9)
        want = want[np.lexsort(want.T[::-1])]
        for name in ["bin.stl", "ascii.stl"]:
            m = meshio.read(self.path(name))
            self.assertEqual(m.points.shape, (self.vertices, 3), name)  # meshio welds equal corners
            got = m.points[self.faces(m)].reshape(-1, 9).astype(np.float32)
            np.testing.assert_array_equal(got[np.lexsort(got.T[::-1])], want, name)
        corners = meshio.read(self.path("ascii.stl"))
        p = corners.points[self.faces(corners)]
        cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        np.testing.assert_allclose(corners.cell_data["facet_normals"][0],
                                   cross / np.linalg.norm(cross, axis=1)[:, None], atol=1e-5)


if __name__ == "__main__":
    unittest.main()
