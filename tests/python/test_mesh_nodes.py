"""Mesh and grid nodes from Python (docs/mesh-nodes.md): a mesh node is the exact signed distance
to its triangles (checked against the closed form of a box), composes with the catalogue, loads
from scene files with paths relative to them, samples through OpenVDB, and gives training sets."""
import json
import os
import tempfile
import unittest
import warnings

import numpy as np

import sdfkit

SRC = os.environ["SDFKIT_SOURCE_DIR"]

CUBE_OFF = """OFF
8 12 0
-0.5 -0.5 -0.5
0.5 -0.5 -0.5
0.5 0.5 -0.5
-0.5 0.5 -0.5
-0.5 -0.5 0.5
0.5 -0.5 0.5
0.5 0.5 0.5
-0.5 0.5 0.5
3 0 3 2
3 0 2 1
3 4 5 6
3 4 6 7
3 0 1 5
3 0 5 4
3 3 7 6
3 3 6 2
3 0 4 7
3 0 7 3
3 1 2 6
3 1 6 5
"""


def box_sdf(p, h=0.5):
    q = np.abs(p) - h
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(np.max(q, axis=1), 0.0)


class MeshNodes(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.cube = os.path.join(self.tmp.name, "cube.off")
        with open(self.cube, "w") as f:
            f.write(CUBE_OFF)

    def tearDown(self):
        self.tmp.cleanup()

    def test_a_mesh_node_is_the_exact_distance_of_its_triangles(self):
        cube = sdfkit.mesh(self.cube)
        p = np.random.default_rng(1).uniform(-1.5, 1.5, (5000, 3))
        np.testing.assert_allclose(cube.eval(p), box_sdf(p), atol=1e-7)
        g = cube.gradient(p)
        np.testing.assert_allclose(np.linalg.norm(g, axis=1), 1.0, atol=1e-9)

    def test_it_composes_and_meshes_closed(self):
        f = sdfkit.mesh(self.cube) | sdfkit.sphere(0.4).translate((0.5, 0.5, 0.5))
        m = f.mesh(resolution=64, topology=True)
        report = m.report
        self.assertTrue(report["topology"]["closed"])
        self.assertTrue(report["topology"]["manifold"])
        sphere_outside = 7.0 / 8.0 * 4.0 / 3.0 * np.pi * 0.4 ** 3
        self.assertAlmostEqual(report["topology"]["volume"], 1.0 + sphere_outside, delta=0.01)

    def test_scene_files_resolve_paths_from_their_folder(self):
        scene = os.path.join(self.tmp.name, "sub", "scene.json")
        os.makedirs(os.path.dirname(scene))
        with open(scene, "w") as f:
            json.dump({"sdf": {"type": "onion", "thickness": 0.05, "child": {"type": "mesh", "path": "../cube.off"}}}, f)
        node = sdfkit.load(scene)
        self.assertAlmostEqual(float(node.eval([[0.0, 0.0, 0.0]])[0]), 0.5 - 0.05, places=9)
        self.assertEqual(sdfkit.load(self.cube).eval([[2.0, 0.0, 0.0]])[0], 1.5)

    def test_sample_mesh_and_training_sets(self):
        ls = sdfkit.sample_mesh(self.cube, resolution=32)
        self.assertAlmostEqual(float(ls.eval([[0.0, 0.0, 0.5625]])[0]), 0.0625, places=5)  # a voxel centre in the band
        self.assertAlmostEqual(float(ls.eval([[0.0, 0.0, 0.75]])[0]), 3 / 32, places=5)  # beyond it: the band half width
        t = sdfkit.mesh(self.cube).training_set(1000, near_surface=0.01, seed=2)
        self.assertEqual(t.shape, (1000, 7))
        np.testing.assert_allclose(t[:, 3], box_sdf(t[:, :3]), atol=1e-7)
        self.assertTrue(np.all(np.abs(t[500:, 3]) < 0.1))
        # an open cube (one face missing): a warning, and the inside is still inside
        with open(self.cube) as f:
            lines = f.read().splitlines()
        lines[1] = "8 10 0"
        open_cube = os.path.join(self.tmp.name, "open.off")
        with open(open_cube, "w") as f:
            f.write("\n".join(lines[:-2]) + "\n")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            ls = sdfkit.sample_mesh(open_cube, resolution=32)
        self.assertTrue(any("not watertight" in str(w.message) for w in caught), [str(w.message) for w in caught])
        self.assertLess(float(ls.eval([[0.0, 0.0, 0.0]])[0]), 0.0)

    def test_missing_file_is_an_input_error(self):
        with self.assertRaises(sdfkit.InputError) as e:
            sdfkit.mesh(os.path.join(self.tmp.name, "nope.off")).eval([[0, 0, 0]])
        self.assertIn("nope.off: no such file", str(e.exception))


if __name__ == "__main__":
    unittest.main()
