"""The Python module: nodes mirror the JSON format, evaluation on NumPy arrays, meshing,
sampling, saving, and the same program and mesh bytes as the command line."""
import hashlib
import json
import math
import os
import subprocess
import tempfile
import unittest

import numpy as np

import sdfkit

SRC = os.environ["SDFKIT_SOURCE_DIR"]
CLI = os.environ["SDFKIT_BINARY"]


def sha(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


class Nodes(unittest.TestCase):
    def test_functions_mirror_the_json_names_and_defaults(self):
        s = sdfkit.sphere()
        self.assertEqual(s.tree(), {"type": "sphere"})
        self.assertEqual(sdfkit.node_types()["sphere"][3], {"radius": 1.0})
        b = sdfkit.box(half_extents=(0.75, 0.75, 0.75))
        self.assertEqual(b.tree()["half_extents"], [0.75, 0.75, 0.75])
        c = sdfkit.cylinder(0.5, 2)  # positional: table order (radius, half_height)
        self.assertEqual(c.tree(), {"type": "cylinder", "radius": 0.5, "half_height": 2})
        for name in ("union", "smooth_union", "chamfer_difference", "translate", "twist", "polygon", "mandelbulb"):
            self.assertTrue(callable(getattr(sdfkit, name)), name)
        self.assertEqual(len(sdfkit.node_types()), 54)

    def test_operators_and_methods_return_new_immutable_nodes(self):
        a, b = sdfkit.sphere(1), sdfkit.box()
        u = a | b
        self.assertEqual(u.type, "union")
        self.assertEqual((a & b).type, "intersection")
        self.assertEqual((a - b).type, "difference")
        t = a.translate(offset=(1, 0, 0))
        self.assertEqual(t.tree()["child"], {"type": "sphere", "radius": 1})
        self.assertEqual(a.tree(), {"type": "sphere", "radius": 1})
        with self.assertRaises(AttributeError):
            a.foo = 1

    def test_bad_parameters_raise_with_the_json_path(self):
        with self.assertRaisesRegex(ValueError, r"python: /sdf/children/1/radius: expected a positive number"):
            (sdfkit.sphere(1) | sdfkit.sphere(radius=-1)).eval(np.zeros((1, 3)))
        with self.assertRaises(TypeError):
            sdfkit.sphere(1, 2)

    def test_errors_are_input_errors_naming_the_option(self):
        with self.assertRaises(sdfkit.InputError) as cm:
            sdfkit.sphere(1).mesh(voxel_size=-1)
        self.assertTrue(issubclass(sdfkit.InputError, ValueError))
        self.assertEqual(cm.exception.option, "voxel_size")
        self.assertIn("voxel_size", str(cm.exception))
        self.assertNotIn("--", str(cm.exception))  # library messages name options, not flags
        with self.assertRaises(sdfkit.InputError) as cm:
            sdfkit.sphere(radius=0).eval(np.zeros((1, 3)))
        self.assertEqual(cm.exception.option, "")
        self.assertEqual(str(cm.exception), "python: /sdf/radius: expected a positive number, got 0")


class Evaluation(unittest.TestCase):
    def test_gradients_match_finite_differences(self):
        f = sdfkit.smooth_union(sdfkit.torus(1, 0.3).twist(k=0.5), sdfkit.box().translate((0.5, 0, 0)), k=0.2)
        p = np.random.default_rng(11).uniform(-1.5, 1.5, (2000, 3))
        h = 1e-6
        fd = np.stack([(f.eval(p + h * e) - f.eval(p - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
        err = np.linalg.norm(f.gradient(p) - fd, axis=1)
        self.assertGreater(np.mean(err < 1e-5), 0.98)  # all but points next to a kink of the box

    def test_eval_gradient_material_on_numpy_arrays(self):
        f = sdfkit.sphere(1)
        rng = np.random.default_rng(3)
        p = rng.uniform(-2, 2, size=(1000, 3))
        for arr in (p, p.astype(np.float32), np.asfortranarray(p)):
            d = f.eval(arr)
            self.assertEqual(d.shape, (1000,))
            np.testing.assert_allclose(d, np.linalg.norm(arr.astype(np.float64), axis=1) - 1, atol=1e-6)
        g = f.gradient(p)
        self.assertEqual(g.shape, (1000, 3))
        np.testing.assert_allclose(g, p / np.linalg.norm(p, axis=1)[:, None], atol=1e-9)
        m = (sdfkit.sphere(material="red").translate(offset=(3, 0, 0)) | sdfkit.box()).scene(
            materials={"red": {"base_color": [1, 0, 0]}})
        ids = m.material(np.array([[3.0, 0, 0], [0, 0, 0]]))
        names = m.material_names()
        self.assertEqual([names[i] for i in ids], ["red", "default"])
        with self.assertRaises(ValueError):
            f.eval(np.zeros((4, 2)))


class Pipeline(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()

    def tearDown(self):
        self.tmp.cleanup()

    def path(self, name):
        return os.path.join(self.tmp.name, name)

    def test_mesh_is_closed_with_the_right_volume(self):
        m = sdfkit.sphere(0.8).mesh(resolution=64, topology=True)
        self.assertEqual(m.vertices.dtype, np.float32)
        self.assertEqual(m.triangles.dtype, np.uint32)
        self.assertEqual(m.triangles.shape[1], 3)
        self.assertEqual(len(m), m.triangles.shape[0])
        self.assertEqual(m.report["triangles"], len(m))
        self.assertNotIn("output", m.report)  # nothing was written: no output, format or write time
        self.assertEqual(set(m.report["seconds"]), {"sample", "mesh"})
        self.assertEqual(m.normals.shape, m.vertices.shape)
        t = m.report["topology"]
        self.assertTrue(t["closed"] and t["manifold"])
        self.assertAlmostEqual(t["volume"], 4 / 3 * math.pi * 0.8 ** 3, delta=0.01 * 4 / 3 * math.pi * 0.8 ** 3)
        # volume from the arrays themselves (divergence theorem)
        v = m.vertices.astype(np.float64)[m.triangles]
        vol = np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6
        self.assertAlmostEqual(vol, t["volume"], places=4)

    def test_a_python_scene_read_by_the_cli_gives_the_same_program_and_mesh_bytes(self):
        f = (sdfkit.sphere(1) & sdfkit.box(half_extents=(0.75, 0.75, 0.75))) - sdfkit.cylinder(0.5, 2).rotate(
            axis=(1, 0, 0), degrees=90)
        scene = self.path("part.json")
        with open(scene, "w") as fh:
            fh.write(f.to_json())
        f.save(self.path("py.glb"), resolution=48)
        subprocess.run([CLI, "mesh", scene, "-o", self.path("cli.glb"), "--resolution", "48"], check=True,
                       capture_output=True)
        self.assertEqual(sha(self.path("py.glb")), sha(self.path("cli.glb")))
        again = sdfkit.load(scene)
        self.assertEqual(again.to_json(), f.to_json())
        info = json.loads(subprocess.run([CLI, "info", scene, "--json"], check=True, capture_output=True).stdout)
        self.assertEqual(info["instructions"], f.info()["instructions"])
        self.assertFalse(f.info()["empty"])

    def test_info_tells_a_shape_with_no_interior(self):
        apart = sdfkit.sphere(0.5) & sdfkit.sphere(0.5).translate((3, 0, 0))
        info = apart.info()
        self.assertTrue(info["empty"])
        self.assertIsNone(info["bounds"])
        with self.assertRaisesRegex(sdfkit.InputError, "the scene is empty: its SDF has no interior anywhere"):
            apart.mesh(resolution=16)

    def test_an_example_scene_loaded_in_python_meshes_to_the_cli_bytes(self):
        csg = sdfkit.load(os.path.join(SRC, "data", "scenes", "csg.json"))
        csg.save(self.path("py.glb"), resolution=40)
        subprocess.run([CLI, "mesh", os.path.join(SRC, "data", "scenes", "csg.json"), "-o", self.path("cli.glb"),
                        "--resolution", "40"], check=True, capture_output=True)
        self.assertEqual(sha(self.path("py.glb")), sha(self.path("cli.glb")))

    def test_repair_false_gives_the_cli_no_repair_bytes(self):
        scene = os.path.join(SRC, "data", "scenes", "gyroid.json")
        raw = sdfkit.load(scene).mesh(resolution=48, repair=False)
        fixed = sdfkit.load(scene).mesh(resolution=48)
        self.assertEqual(raw.report["mesh_detail"]["intersecting_pairs_repaired"], 0)
        self.assertGreater(fixed.report["mesh_detail"]["intersecting_pairs_repaired"], 0)
        raw.save(self.path("raw.glb"))
        subprocess.run([CLI, "mesh", scene, "-o", self.path("cli_raw.glb"), "--resolution", "48", "--no-repair"],
                       check=True, capture_output=True)
        self.assertEqual(sha(self.path("raw.glb")), sha(self.path("cli_raw.glb")))
        with self.assertRaises(ValueError):
            sdfkit.load(scene).mesh(resolution=16, method="vdb", repair=False)

    def test_compact_gltf_keywords_give_the_cli_bytes(self):
        scene = os.path.join(SRC, "data", "scenes", "materials.json")
        m = sdfkit.load(scene).mesh(resolution=40, vertex_colors=True)
        self.assertEqual(m.colors.shape, m.vertices.shape)
        self.assertTrue(((m.colors >= 0) & (m.colors <= 1)).all())
        m.save(self.path("py.glb"), quantize=True, compress=True)
        sdfkit.load(scene).save(self.path("py2.glb"), resolution=40, vertex_colors=True, quantize=True, compress=True)
        subprocess.run([CLI, "mesh", scene, "-o", self.path("cli.glb"), "--resolution", "40", "--vertex-colors",
                        "--quantize", "--compress"], check=True, capture_output=True)
        self.assertEqual(sha(self.path("py.glb")), sha(self.path("cli.glb")))
        self.assertEqual(sha(self.path("py2.glb")), sha(self.path("cli.glb")))
        with self.assertRaises(ValueError):
            m.save(self.path("x.stl"), quantize=True)

    def test_sample_save_and_mesh_a_level_set(self):
        ls = sdfkit.torus(1, 0.3).sample(voxel_size=0.05)
        self.assertAlmostEqual(ls.voxel_size, 0.05)
        self.assertGreater(ls.active_voxels, 1000)
        # inside the band the interpolated distance; beyond it the band's half width (3 voxels)
        d = ls.eval(np.array([[1.25, 0, 0], [1.3, 0, 0], [1.0, 0, 0]]))
        np.testing.assert_allclose(d, [-0.05, 0.0, -0.15], atol=0.005)
        ls.save(self.path("t.vdb"))
        m = sdfkit.load_level_set(self.path("t.vdb")).mesh(method="mc", topology=True)
        t = m.report["topology"]
        self.assertTrue(t["closed"])
        self.assertEqual(t["euler"], 0)  # genus 1
        # rendered by OpenVDB's ray intersector, as `sdfkit render t.vdb`
        px = ls.render(80, 60, path=self.path("t.png"))
        self.assertEqual(px.shape, (60, 80, 4))
        self.assertEqual(sdfkit.last_render_report["tracer"], "vdb")
        self.assertGreater(len(np.unique(px.reshape(-1, 4), axis=0)), 10)  # shaded, not blank
        self.assertTrue(os.path.getsize(self.path("t.png")) > 100)

    def test_every_mesh_format_round_trips(self):
        m = sdfkit.sphere(0.8).mesh(resolution=32)
        for ext in ("glb", "gltf", "obj", "ply", "stl", "off"):
            path = self.path("s." + ext)
            m.save(path)
            r = sdfkit.check(path)
            self.assertTrue(r["topology"]["a"]["closed"], ext)
            self.assertEqual(r["topology"]["a"]["triangles"], len(m), ext)

    def test_render_returns_pixels_and_writes_a_png(self):
        img = sdfkit.sphere().render(width=64, height=48, path=self.path("s.png"))
        self.assertEqual(img.shape, (48, 64, 4))
        self.assertEqual(img.dtype, np.uint8)
        r = sdfkit.last_render_report
        self.assertEqual(r["rays"], 64 * 48)
        self.assertGreater(r["hits"], 0)
        # the sphere is in the middle of the frame, the corner is background: they differ
        self.assertFalse(np.array_equal(img[24, 32], img[0, 0]))
        with open(self.path("s.png"), "rb") as fh:
            self.assertEqual(fh.read(8), b"\x89PNG\r\n\x1a\n")

    def test_render_cones_follow_the_tracer_unless_asked(self):
        shape = sdfkit.smooth_union(sdfkit.sphere(0.6), sdfkit.box((0.4, 0.4, 0.4)).translate((0.5, 0, 0)), k=0.2)
        reports = {}
        for tracer, cones in (("sphere", None), ("enhanced", None), ("enhanced", False), ("sphere", True)):
            img = shape.render(96, 64, tracer=tracer, cones=cones)
            r = sdfkit.last_render_report
            reports[(tracer, cones)] = (img, r)
            self.assertEqual(r["cones"], cones if cones is not None else tracer == "enhanced")
            self.assertEqual(r["cone_evaluations"] > 0, r["cones"])
        # the pre-pass takes evaluations off the march
        on, off = reports[("enhanced", None)], reports[("enhanced", False)]
        self.assertLess(on[1]["trace_evaluations"], off[1]["trace_evaluations"])
        # the same rays hit but for grazing ones, which the starting point can tip (1 of 1,020 here)
        self.assertLessEqual(abs(on[1]["hits"] - off[1]["hits"]), 0.01 * off[1]["hits"])
        sphere_on, sphere_off = reports[("sphere", True)][1]["hits"], reports[("sphere", None)][1]["hits"]
        self.assertLessEqual(abs(sphere_on - sphere_off), 0.01 * sphere_off)
        self.assertLess(reports[("sphere", True)][1]["trace_evaluations"], reports[("sphere", None)][1]["trace_evaluations"])

    def test_render_sequence_orbits_with_reuse(self):
        shape = sdfkit.smooth_union(sdfkit.sphere(0.6), sdfkit.box((0.4, 0.4, 0.4)).translate((0.5, 0, 0)), k=0.2)
        frames = shape.render_sequence(4, orbit=10.0, width=48, height=48, compare=True)
        self.assertEqual(len(frames), 4)
        self.assertEqual(frames[0].shape, (48, 48, 4))
        r = sdfkit.last_render_report
        self.assertEqual(r["frames"], 4)
        self.assertTrue(r["reuse"])
        self.assertEqual(r["hit_mismatches"], 0)
        self.assertLessEqual(r["trace_evaluations"], r["no_reuse_trace_evaluations"])
        # the orbit turns the camera: the frames differ
        self.assertFalse(np.array_equal(frames[0], frames[3]))
        keys = [{"eye": [0, 0, 3], "target": [0, 0, 0]}, {"eye": [3, 0, 0], "target": [0, 0, 0]}]
        path = shape.render_sequence(3, path=keys, width=32, height=32, reuse=False)
        self.assertEqual(len(path), 3)
        self.assertFalse(sdfkit.last_render_report["reuse"])
        # the cone pre-pass in a sequence: off for the sphere tracer unless asked
        for cones in (None, True):
            shape.render_sequence(2, orbit=10.0, width=32, height=32, cones=cones)
            per_frame = sdfkit.last_render_report["per_frame"]
            self.assertEqual(all(f["cone_evaluations"] > 0 for f in per_frame), cones is True)

    def test_check_a_mesh_against_its_node(self):
        f = sdfkit.sphere(0.8)
        m = f.mesh(resolution=64)
        h = m.report["voxel_size"]
        r = sdfkit.check(m, f, samples=20000, voxel_size=h, max_error_voxels=0.5)
        self.assertEqual(r["comparison"], "mesh_vs_scene")
        self.assertTrue(r["passed"])
        self.assertLess(r["hausdorff"], 0.5 * h)
        self.assertTrue(r["topology"]["a"]["closed"])
        with self.assertRaises(ValueError):
            sdfkit.check(f)  # a single input must be a mesh


if __name__ == "__main__":
    unittest.main()
