"""SDFs written in Python (sdfkit.custom): they mesh, sample, render and evaluate like catalogue
nodes, compose with every operator and transform, and bad functions raise clear errors with
nothing written."""
import math
import os
import subprocess
import tempfile
import unittest

import numpy as np

import sdfkit

CLI = os.environ["SDFKIT_BINARY"]


def numpy_sphere(radius):
    def ball(p):
        return np.linalg.norm(p, axis=1) - radius
    return ball


class Custom(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()

    def tearDown(self):
        self.tmp.cleanup()

    def path(self, name):
        return os.path.join(self.tmp.name, name)

    def test_a_numpy_sphere_meshes_to_the_volume_of_sdfkit_sphere(self):
        f = sdfkit.custom(numpy_sphere(0.8), bounds=((-0.8, -0.8, -0.8), (0.8, 0.8, 0.8)))
        exact = 4 / 3 * math.pi * 0.8 ** 3
        for method in ("dc", "mc", "vdb"):
            m = f.mesh(resolution=96, method=method, topology=True)
            ref = sdfkit.sphere(0.8).mesh(resolution=96, method=method, topology=True)
            topo = m.report["topology"]
            self.assertTrue(topo["closed"], method)
            self.assertTrue(topo["manifold"], method)
            self.assertAlmostEqual(topo["volume"], exact, delta=0.01 * exact)
            self.assertAlmostEqual(topo["volume"], ref.report["topology"]["volume"], delta=0.002 * exact)

    def test_custom_nodes_compose_with_operators_and_transforms(self):
        ball = sdfkit.custom(numpy_sphere(0.5), bounds=((-0.5,) * 3, (0.5,) * 3))
        f = (ball.translate((0.3, 0, 0)) | sdfkit.box(half_extents=(0.3, 0.3, 0.3))).rotate(axis=(0, 1, 0), degrees=30)
        g = (sdfkit.sphere(0.5).translate((0.3, 0, 0)) | sdfkit.box(half_extents=(0.3, 0.3, 0.3))).rotate(
            axis=(0, 1, 0), degrees=30)
        pts = np.random.default_rng(3).uniform(-1.2, 1.2, (5000, 3))
        np.testing.assert_allclose(f.eval(pts), g.eval(pts), atol=1e-12)
        np.testing.assert_allclose(f.gradient(pts), g.gradient(pts), atol=1e-6)
        smooth = sdfkit.smooth_union(ball, sdfkit.sphere(0.4).translate((0.6, 0, 0)), k=0.2).scale(1.5)
        ref = sdfkit.smooth_union(sdfkit.sphere(0.5), sdfkit.sphere(0.4).translate((0.6, 0, 0)), k=0.2).scale(1.5)
        np.testing.assert_allclose(smooth.eval(pts), ref.eval(pts), atol=1e-12)
        self.assertEqual(f.info()["exact"], False)

    def test_the_sampler_calls_the_function_with_large_batches(self):
        sizes = []

        def f(p):
            sizes.append(len(p))
            return np.linalg.norm(p, axis=1) - 0.8
        node = sdfkit.custom(f, bounds=((-0.8,) * 3, (0.8,) * 3))
        ls = node.sample(resolution=128)
        self.assertGreater(ls.active_voxels, 100000)
        calls, points = len(sizes), sum(sizes)
        self.assertGreater(max(sizes), 4000)
        self.assertGreater(points / calls, 2000, f"{calls} calls for {points} points")
        # meshing adds the meshers' refinement (edge crossings, normals: one call per leaf)
        sizes.clear()
        m = node.mesh(resolution=128)
        self.assertGreater(len(m), 10000)

    def test_float32_and_fortran_ordered_points(self):
        node = sdfkit.custom(numpy_sphere(1.0))
        pts = np.asfortranarray(np.random.default_rng(1).uniform(-1, 1, (1000, 3)).astype(np.float32))
        np.testing.assert_allclose(node.eval(pts), np.linalg.norm(pts.astype(np.float64), axis=1) - 1.0, atol=1e-12)

    def test_render_and_sample(self):
        node = sdfkit.custom(numpy_sphere(0.8), bounds=((-0.8,) * 3, (0.8,) * 3))
        px = node.render(64, 48)
        ref = sdfkit.sphere(0.8).render(64, 48)
        self.assertEqual(px.shape, (48, 64, 4))
        self.assertLess(np.mean(np.abs(px.astype(int) - ref.astype(int)) > 8), 0.01)
        ls = node.sample(resolution=64)
        self.assertGreater(ls.active_voxels, 1000)
        self.assertAlmostEqual(float(ls.eval(np.array([[0.82, 0, 0]]))[0]), 0.02, delta=0.003)

    def test_a_function_that_raises_gives_a_value_error_and_writes_nothing(self):
        def broken(p):
            return 1 / 0
        node = sdfkit.custom(broken)
        out = self.path("broken.glb")
        with self.assertRaises(ValueError) as cm:
            node.save(out, resolution=32)
        self.assertIn("custom function 'broken'", str(cm.exception))
        self.assertIn("raised ZeroDivisionError: division by zero", str(cm.exception))
        self.assertFalse(os.path.exists(out))

    def test_wrong_shapes_nan_and_non_arrays_are_named(self):
        cases = [
            (lambda p: np.zeros((len(p), 3)), "returned an array of shape ("),
            (lambda p: np.full(len(p), np.nan), "returned NaN at ("),
            (lambda p: np.zeros(len(p) + 1), "returned an array of shape (6,) for 5 points, expected (5,)"),
            (lambda p: "far", "returned str, expected an array of 5 distances"),
        ]
        for fn, expected in cases:
            node = sdfkit.custom(fn)
            with self.assertRaises(ValueError) as cm:
                node.eval(np.zeros((5, 3)))
            self.assertIn(expected, str(cm.exception))
        with self.assertRaises(ValueError) as cm:
            sdfkit.custom(numpy_sphere(1), bounds=((1, 1, 1), (-1, -1, -1)))
        self.assertIn("/sdf/max: expected a box", str(cm.exception))
        with self.assertRaises(ValueError) as cm:
            sdfkit.custom(numpy_sphere(1), lipschitz=0)
        self.assertIn("/sdf/lipschitz: expected a positive number, got 0", str(cm.exception))
        with self.assertRaises(TypeError):
            sdfkit.custom("not a function")

    def test_a_failure_midway_through_a_job_is_reported_and_nothing_is_written(self):
        calls = [0]

        def late(p):
            calls[0] += 1
            if calls[0] == 30:
                raise RuntimeError("the network ran out of memory")
            return np.linalg.norm(p, axis=1) - 0.8
        node = sdfkit.custom(late, bounds=((-0.8,) * 3, (0.8,) * 3))
        out = self.path("late.stl")
        with self.assertRaises(sdfkit.InputError) as cm:
            node.save(out, resolution=128, threads=2)
        self.assertIn("raised RuntimeError: the network ran out of memory", str(cm.exception))
        self.assertFalse(os.path.exists(out))
        self.assertEqual(os.listdir(self.tmp.name), [])

    def test_materials_and_two_functions_in_one_scene(self):
        a = sdfkit.custom(numpy_sphere(0.5), bounds=((-0.5,) * 3, (0.5,) * 3), material="red")
        b = sdfkit.custom(numpy_sphere(0.3), bounds=((-0.3,) * 3, (0.3,) * 3))
        f = (a.translate((0.5, 0, 0)) | b.translate((-0.4, 0, 0)) | a.translate((-1.2, 0, 0))).scene(
            materials={"red": {"base_color": [1, 0, 0]}})
        g = (sdfkit.sphere(0.5, material="red").translate((0.5, 0, 0)) | sdfkit.sphere(0.3).translate((-0.4, 0, 0))
             | sdfkit.sphere(0.5, material="red").translate((-1.2, 0, 0))).scene(
            materials={"red": {"base_color": [1, 0, 0]}})
        pts = np.random.default_rng(8).uniform(-1.8, 1.8, (4000, 3))
        np.testing.assert_allclose(f.eval(pts), g.eval(pts), atol=1e-12)
        np.testing.assert_array_equal(f.material(pts), g.material(pts))
        m = f.mesh(resolution=96)
        ref = g.mesh(resolution=96)
        red = np.count_nonzero(m.triangle_materials == 1) / len(m)
        self.assertAlmostEqual(red, np.count_nonzero(ref.triangle_materials == 1) / len(ref), delta=0.01)
        self.assertGreater(red, 0.5)

    def test_check_measures_a_custom_node_against_its_mesh(self):
        node = sdfkit.custom(numpy_sphere(0.8), bounds=((-0.8,) * 3, (0.8,) * 3))
        m = node.mesh(resolution=64)
        r = sdfkit.check(m, node, voxel_size=m.report["voxel_size"], samples=20000)
        self.assertEqual(r["b"]["kind"], "scene")
        self.assertEqual(r["comparison"], "mesh_vs_scene")
        self.assertLess(r["hausdorff_voxels"], 0.5)

    def test_json_round_trip_in_process_and_a_clear_cli_error(self):
        node = sdfkit.custom(numpy_sphere(0.7)).translate((0.1, 0, 0))
        text = node.to_json()
        again = sdfkit.from_json(text)
        pts = np.random.default_rng(5).uniform(-1, 1, (100, 3))
        np.testing.assert_array_equal(again.eval(pts), node.eval(pts))
        scene = self.path("custom.json")
        with open(scene, "w") as f:
            f.write(text)
        r = subprocess.run([CLI, "mesh", scene, "-o", self.path("x.glb")], capture_output=True, text=True)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("is not available: custom nodes hold code (Python's sdfkit.custom)", r.stderr)
        self.assertFalse(os.path.exists(self.path("x.glb")))


if __name__ == "__main__":
    unittest.main()
