"""The collision queries from Python: closed forms (sphere, box), the same numbers as the command
line, and bad arguments raising ValueError."""
import math
import os
import subprocess
import tempfile
import unittest

import numpy as np

import sdfkit

CLI = os.environ["SDFKIT_BINARY"]


class Queries(unittest.TestCase):
    def setUp(self):
        self.rng = np.random.default_rng(5)

    def test_closest_points_of_a_sphere(self):
        s = sdfkit.sphere(0.8).translate(offset=(0.3, -0.2, 0.1))
        c = np.array([0.3, -0.2, 0.1])
        p = self.rng.normal(size=(500, 3)) * 2 + c
        r = s.closest(p)
        d = np.linalg.norm(p - c, axis=1)
        np.testing.assert_allclose(r["distance"], d - 0.8, atol=1e-6)
        q = c + 0.8 * (p - c) / d[:, None]
        np.testing.assert_allclose(r["point"], q, atol=1e-6)
        self.assertTrue(r["certified"].all())
        self.assertTrue((r["lower_bound"] <= np.abs(r["distance"]) + 1e-12).all())

    def test_ray_hits_of_a_box(self):
        b = sdfkit.box(half_extents=(0.5, 0.3, 0.7))
        o = np.tile([0.0, 0.0, -5.0], (200, 1))
        o[:, 0] = np.linspace(-0.8, 0.8, 200)
        r = b.raycast(o, [0, 0, 1])
        inside = np.abs(o[:, 0]) < 0.5
        self.assertTrue((r["status"][inside] == "hit").all())
        self.assertTrue((r["status"][np.abs(o[:, 0]) > 0.5 + 1e-9] == "miss").all())
        np.testing.assert_allclose(r["distance"][inside], 5.0 - 0.7, atol=1e-6)
        np.testing.assert_allclose(r["normal"][inside], np.tile([0, 0, -1.0], (inside.sum(), 1)), atol=1e-9)

    def test_sweep_and_shape_cast_times_of_impact(self):
        s = sdfkit.sphere(1)
        r = s.sweep([0.5, 0.25], [[-5, 0, 0], [0, -5, 0]], [[5, 0, 0], [0, 5, 0]])
        np.testing.assert_allclose(r["time"], [0.35, 0.375], atol=1e-9)
        c = s.shape_cast(sdfkit.sphere(0.5), [[-5, 0, 0], [-5, 3, 0]], [[5, 0, 0], [5, 3, 0]])
        self.assertEqual(list(c["status"]), ["hit", "miss"])
        self.assertLessEqual(c["time"][0], 0.35 + 1e-12)
        self.assertAlmostEqual(c["time"][0], 0.35, delta=1e-5)

    def test_rotating_shape_cast(self):
        # a ball on an arm of length 1 swinging about y meets a ball at (0, 0, -1)
        arm = sdfkit.sphere(0.2).translate(offset=(1, 0, 0))
        target = sdfkit.sphere(0.3).translate(offset=(0, 0, -1))
        c = target.shape_cast(arm, [[0, 0, 0]], [[0, 0, 0]], axis=(0, 1, 0), degrees=180.0, time_tolerance=3e-6)
        t = math.asin(1 - 0.25 / 2) / math.pi
        self.assertEqual(c["status"][0], "hit")
        self.assertLessEqual(c["time"][0], t + 1e-12)
        self.assertAlmostEqual(c["time"][0], t, delta=1e-5)

    def test_same_numbers_as_the_command_line(self):
        s = sdfkit.load(os.path.join(os.environ["SDFKIT_SOURCE_DIR"], "data/scenes/csg.json"))
        o = self.rng.normal(size=(50, 3)) * 0.1 + [0, 0, -3]
        d = [0, 0, 1] + self.rng.normal(size=(50, 3)) * 0.1
        r = s.raycast(o, d)
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "rays.csv")
            with open(path, "w") as f:
                for a, b in zip(o, d):
                    f.write(",".join(repr(float(v)) for v in list(a) + list(b)) + "\n")
            out = subprocess.run([CLI, "query", os.path.join(os.environ["SDFKIT_SOURCE_DIR"], "data/scenes/csg.json"),
                                  "raycast", "--rays", path], check=True, capture_output=True, text=True).stdout
        rows = [line.split(",") for line in out.splitlines()[1:]]
        self.assertEqual([row[0] for row in rows], list(r["status"]))
        for row, t in zip(rows, r["distance"]):
            if row[0] == "hit":
                self.assertEqual(float(row[1]), t)

    def test_every_field_and_option_of_the_command_line(self):
        # materials, steps and cells as `sdfkit query` prints them; max_cells, max_steps and
        # local_bounds as its --max-cells, --max-steps and --local-bounds.
        root = os.environ["SDFKIT_SOURCE_DIR"]
        scene_path = os.path.join(root, "data/scenes/materials.json")
        s = sdfkit.load(scene_path)
        names = s.material_names()

        def cli(*args):
            out = subprocess.run([CLI, "query", scene_path, *args], check=True, capture_output=True, text=True).stdout
            head, row = out.splitlines()[0].split(","), out.splitlines()[1].split(",")
            return dict(zip(head, row))

        sw = s.sweep([0.1], [[-4, 0, 0]], [[4, 0, 0]])
        row = cli("sweep", "--sphere", "0.1", "--from", "-4,0,0", "--to", "4,0,0")
        self.assertEqual(sw["status"][0], "hit")
        self.assertEqual(names[sw["material"][0]], row["material"])
        self.assertEqual(sw["steps"][0], int(row["steps"]))
        self.assertEqual(float(row["time"]), sw["time"][0])
        self.assertFalse(sw["initially_overlapping"][0])
        self.assertTrue(s.sweep([0.1], [[-1.1, 0, 0]], [[4, 0, 0]])["initially_overlapping"][0])  # inside the red sphere
        blob = sdfkit.load(os.path.join(root, "data/scenes/blob.json"))
        sc = s.shape_cast(blob, [[-4, 0, 0]], [[4, 0, 0]])
        row = cli("shape-cast", os.path.join(root, "data/scenes/blob.json"), "--from", "-4,0,0", "--to", "4,0,0")
        self.assertEqual(sc["status"][0], "hit")
        self.assertEqual(names[sc["material"][0]], row["material"])
        self.assertEqual(sc["cells"][0], int(row["cells"]))
        self.assertGreater(sc["cells"][0], 0)
        few = s.shape_cast(blob, [[-4, 0, 0]], [[4, 0, 0]], max_cells=10)
        row = cli("shape-cast", os.path.join(root, "data/scenes/blob.json"), "--from", "-4,0,0", "--to", "4,0,0",
                  "--max-cells", "10")
        self.assertEqual((few["status"][0], few["cells"][0]), (row["status"], int(row["cells"])))
        self.assertLess(few["cells"][0], sc["cells"][0] / 100)  # stopped early (the cap is checked per batch)
        self.assertNotEqual(few["status"][0], "miss")  # never a miss it has not proven
        # too few steps: unknown, never a miss; local bounds: the same hit
        self.assertEqual(s.sweep([0.1], [[-4, 0, 0]], [[4, 0, 0]], max_steps=1)["status"][0], "unknown")
        lb = s.raycast([[-4, 0, 0.05]], [[1, 0, 0]], local_bounds=True)
        plain = s.raycast([[-4, 0, 0.05]], [[1, 0, 0]])
        self.assertEqual(lb["status"][0], "hit")
        self.assertAlmostEqual(lb["distance"][0], plain["distance"][0], delta=1e-9)
        c = s.closest([[-4, 0, 0], [-1.1, 0, 0]])
        self.assertTrue(c["found"].all())
        self.assertEqual(c["searched"].dtype, np.bool_)
        with self.assertRaises(ValueError):
            s.shape_cast(blob, [[-4, 0, 0]], [[4, 0, 0]], max_cells=0)

    def test_bad_arguments_raise(self):
        s = sdfkit.sphere(1)
        with self.assertRaises(ValueError):
            s.closest(np.zeros((3, 2)))
        with self.assertRaises(ValueError):
            s.raycast([[0, 0, 0]], [[0, 0, 0]])
        with self.assertRaises(ValueError):
            s.sweep([1, 2, 3], [[0, 0, 0]], [[1, 1, 1]])
        with self.assertRaises(ValueError):
            s.shape_cast(sdfkit.plane(normal=(0, 1, 0)), [[0, 0, 0]], [[1, 0, 0]])


if __name__ == "__main__":
    unittest.main()
