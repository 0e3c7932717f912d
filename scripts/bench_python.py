"""One case of scripts/bench-python.sh, in its own process (for /usr/bin/time): prints a JSON
line with what the case made. Cases:
  csg-python N      sdfkit.load("data/scenes/csg.json").save(OUT, voxel_size=1.6 / N)
  numpy-sdfkit N    the CSG solid written in NumPy, meshed by sdfkit.custom (dc)
  numpy-skimage N   the same function on every point of the grid, then skimage's marching cubes
                    (fogleman/sdf's approach), same voxel size, written as binary STL
"""
import json
import os
import sys
import time

SRC = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def csg(p):
    """sphere(1) & box(0.75) - three cylinders of radius 0.5 (x, y, z): the CSG example."""
    import numpy as np
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    sphere = np.sqrt(x * x + y * y + z * z) - 1.0
    q = np.abs(p) - 0.75
    box = np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)
    cx, cy, cz = np.sqrt(y * y + z * z) - 0.5, np.sqrt(x * x + z * z) - 0.5, np.sqrt(x * x + y * y) - 0.5
    return np.maximum(np.maximum(sphere, box), -np.minimum(np.minimum(cx, cy), cz))


def zero_area(vertices, triangles):
    import numpy as np
    v = vertices.astype(np.float64)[triangles]
    return int(np.count_nonzero(np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1) == 0))


def write_stl(path, vertices, triangles):
    import numpy as np
    v = vertices.astype(np.float32)[triangles]
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    rec = np.zeros(len(triangles), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["n"], rec["v"] = n, v
    with open(path, "wb") as f:
        f.write(b"\0" * 80)
        f.write(np.uint32(len(triangles)).tobytes())
        f.write(rec.tobytes())


def main():
    # NumPy is imported by the cases that use it only: the csg-python case runs what a user's
    # script would (sdfkit imports NumPy lazily), so its time is comparable with the CLI's.
    case, n, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    h = 1.6 / n
    t0 = time.time()
    if case == "csg-python":
        import sdfkit
        t1 = time.time()
        m = sdfkit.load(os.path.join(SRC, "data/scenes/csg.json")).save(out, voxel_size=h)
        t2 = time.time()
        print(json.dumps({"triangles": len(m), "seconds": t2 - t0, "job_seconds": t2 - t1}))
    elif case == "numpy-sdfkit":
        import sdfkit
        node = sdfkit.custom(csg, bounds=((-0.8,) * 3, (0.8,) * 3), lipschitz=1.0)
        m = node.scene(bounds=((-0.8,) * 3, (0.8,) * 3)).save(out, voxel_size=h)
        print(json.dumps({"triangles": len(m), "zero_area": zero_area(m.vertices, m.triangles),
                          "seconds": time.time() - t0}))
    elif case == "numpy-skimage":
        import numpy as np
        from skimage import measure
        ax = np.arange(-0.8 - 2 * h, 0.8 + 2.5 * h, h)  # the bounds plus a margin, as sdfkit samples
        X, Y, Z = np.meshgrid(ax, ax, ax, indexing="ij")
        pts = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
        del X, Y, Z
        d = np.empty(len(pts))
        batch = 1 << 22
        for i in range(0, len(pts), batch):
            d[i:i + batch] = csg(pts[i:i + batch])
        del pts
        vol = d.reshape(len(ax), len(ax), len(ax))
        verts, faces, _, _ = measure.marching_cubes(vol, 0.0, spacing=(h, h, h))
        verts += ax[0]
        write_stl(out, verts, faces)
        print(json.dumps({"triangles": len(faces), "zero_area": zero_area(verts, faces), "seconds": time.time() - t0}))
    else:
        raise SystemExit(f"unknown case {case}")


if __name__ == "__main__":
    main()
