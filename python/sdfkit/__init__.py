"""sdfkit from Python: build, evaluate, mesh, sample, render SDFs.

Nodes mirror the JSON scene format (docs/scene-format.md): every catalogue node is a function
with the JSON parameter names as keyword arguments and the same defaults, combinators take
nodes, transforms are methods. Nodes are immutable values. See docs/python.md.

    import sdfkit
    f = sdfkit.sphere(1) & sdfkit.box(half_extents=(0.75, 0.75, 0.75))
    f -= sdfkit.cylinder(radius=0.5, half_height=2)
    f.save("out.glb", resolution=128)
"""
import copy as _copy
import itertools as _itertools
import json as _json
import os as _os
import sys as _sys

from . import _sdfkit


def _asarray(points):
    # NumPy is imported on first use, not with the module: a script that only builds, meshes and
    # saves starts as fast as the command line (numpy's import is ~0.1 s).
    import numpy
    return numpy.asarray(points)

__version__ = _sdfkit.__version__
InputError = _sdfkit.InputError  # a ValueError: bad parameters, options or file content; .option names the option

__all__ = ["Node", "Mesh", "LevelSet", "InputError", "load", "from_json", "load_level_set", "sample_mesh", "node_types",
           "check", "custom"]

# name -> (kind, doc, parameter names, defaults)
_TYPES = {}
for _name, _kind, _doc, _params, _default_json in _sdfkit.node_types():
    if _name == "custom":
        continue  # sdfkit.custom() below: it takes a function, not JSON parameters
    _defaults = _json.loads(_default_json)
    for _k in ("type", "child", "children"):
        _defaults.pop(_k, None)
    _TYPES[_name] = (_kind, _doc, list(_params), _defaults)


def node_types():
    """{name: (kind, doc, parameter names, defaults)} for every node type of the catalogue."""
    return _copy.deepcopy(_TYPES)


def _plain(v):
    """JSON-ready copies of parameter values (tuples and NumPy arrays become lists)."""
    np = _sys.modules.get("numpy")  # values can be NumPy's only when NumPy is loaded
    if np is not None and isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if np is not None and isinstance(v, (np.floating, np.integer)):
        return v.item()
    return v


def _params(name, args, kwargs):
    kind, _, names, _ = _TYPES[name]
    if len(args) > len(names):
        raise TypeError(f"{name}() takes at most {len(names)} positional parameters ({', '.join(names)})")
    out = {}
    for n, v in zip(names, args):
        out[n] = _plain(v)
    for n, v in kwargs.items():
        if n in out:
            raise TypeError(f"{name}() got {n!r} twice")
        out[n] = _plain(v)
    return out


class Node:
    """An SDF node: an immutable value holding a JSON scene tree (and, at the root, the
    scene's materials, bounds and camera)."""

    __slots__ = ("_tree", "_scene", "_compiled")

    def __init__(self, tree, scene=None):
        object.__setattr__(self, "_tree", tree)
        object.__setattr__(self, "_scene", scene or {})
        object.__setattr__(self, "_compiled", None)

    def __setattr__(self, name, value):
        raise AttributeError("sdfkit nodes are immutable; operations return new nodes")

    # --- the scene document -------------------------------------------------------------
    def _document(self):
        doc = dict(self._scene)
        doc["sdf"] = self._tree
        return doc

    def _core(self):
        if self._compiled is None:
            object.__setattr__(self, "_compiled",
                               _sdfkit.Compiled(_json.dumps(self._document()), "python", _FUNCTIONS))
        return self._compiled

    def to_json(self):
        """The scene as a JSON document, as sdfkit's writer prints it (the CLI reads it back
        to the same program)."""
        return self._core().to_json()

    @property
    def type(self):
        return self._tree["type"]

    def tree(self):
        """A copy of the JSON node tree (dicts and lists)."""
        return _copy.deepcopy(self._tree)

    def scene(self, materials=None, bounds=None, camera=None):
        """This node as a scene root with materials {name: {base_color, metallic, roughness}},
        bounds {"min": [...], "max": [...]} (or a pair of points) and a camera."""
        s = dict(self._scene)
        if materials is not None:
            s["materials"] = _plain(materials) if not isinstance(materials, dict) else {
                k: {kk: _plain(vv) for kk, vv in v.items()} for k, v in materials.items()}
        if bounds is not None:
            if not isinstance(bounds, dict):
                lo, hi = bounds
                bounds = {"min": _plain(lo), "max": _plain(hi)}
            s["bounds"] = {k: _plain(v) for k, v in bounds.items()}
        if camera is not None:
            s["camera"] = {k: _plain(v) for k, v in camera.items()}
        return Node(_copy.deepcopy(self._tree), s)

    def with_material(self, name):
        """The same node with a material (a name from the scene's materials)."""
        t = _copy.deepcopy(self._tree)
        t["material"] = name
        return Node(t, self._scene)

    def info(self):
        """Nodes, bounds, Lipschitz bound, exactness, materials (as `sdfkit info --json`)."""
        return _json.loads(self._core().info())

    # --- evaluation ---------------------------------------------------------------------
    def eval(self, points):
        """Signed distances at (N, 3) points (float32 or float64, any order): an (N,) array."""
        return self._core().eval(_asarray(points))

    def __call__(self, points):
        return self.eval(points)

    def gradient(self, points):
        """Analytic gradients at (N, 3) points: an (N, 3) array."""
        return self._core().gradient(_asarray(points))

    def material(self, points):
        """Index of the dominant material at (N, 3) points (into material_names())."""
        return self._core().material(_asarray(points))

    def material_names(self):
        return self._core().material_names()

    # --- collision queries (docs/queries.md) ------------------------------------------------
    def closest(self, points, tolerance=1e-10):
        """Closest surface points of (N, 3) points: a dict of arrays point (N, 3), distance
        (negative inside), normal, lower_bound (|f| / L, proven), certified (distance within the
        tolerance of the lower bound: a closest point), material (index), searched (the local
        search ran: projection alone did not certify), found (False: no surface point nearby)."""
        return self._core().closest(_asarray(points), tolerance)

    def raycast(self, origins, directions, max_distance=None, tolerance=1e-10, max_steps=100000,
                local_bounds=False):
        """First hits of rays: a dict of arrays status ("hit", "miss", "unknown"), distance
        (along the unit direction; inf for a miss), point, normal, material, steps. Never a hit
        later than the true one; "miss" only where the ray is proven clear. local_bounds: segment
        tracing with eval::LocalBounds (the same guarantees; `sdfkit query --local-bounds`)."""
        return self._core().raycast(_asarray(origins), _asarray(directions), max_distance, tolerance, max_steps,
                                    local_bounds)

    def sweep(self, radius, start, end, tolerance=1e-10, max_steps=100000, local_bounds=False):
        """Time of impact (in [0, 1]) of spheres moving from start to end: a dict of arrays
        status, time (inf for a miss), centre, contact, normal, material, steps,
        initially_overlapping."""
        return self._core().sweep(radius, _asarray(start), _asarray(end), tolerance, max_steps, local_bounds)

    def shape_cast(self, other, start, end, axis=(0.0, 1.0, 0.0), degrees=0.0, time_tolerance=1e-5,
                   max_cells=2000000):
        """First contact of the node `other` moving against this one: translated from start to
        end (N, 3) while it turns about its own origin by `degrees` (0 at the start) about
        `axis` (right-handed, as rotate). A dict of arrays status, time (a proven lower bound:
        never later than the contact), time_upper, contact, normal, material (this scene's,
        there), cells (of the moving shape examined; at most max_cells, then "unknown")."""
        return self._core().shape_cast(other._core(), _asarray(start), _asarray(end), time_tolerance,
                                       _asarray(axis), degrees, max_cells)

    # --- the pipeline -------------------------------------------------------------------
    def mesh(self, voxel_size=None, resolution=None, method="dc", **options):
        """Sample and mesh: a Mesh (vertices, triangles, normals, triangle_materials, report).
        Options as MeshOptions / `sdfkit mesh`: half_width, adaptivity, clean, weld,
        decimate (world units) or decimate_voxels, max_triangles, topology, threads,
        max_memory (bytes; a job estimated above it raises MemoryError before allocating),
        vertex_colors (Mesh.colors: the blended base colour per vertex; COLOR_0 in glTF),
        repair (dc/mc, default True: remove self-intersections; False skips the repair)."""
        opts = dict(options, voxel_size=voxel_size, resolution=resolution, method=method)
        return Mesh(self._core().mesh(opts))

    def mesh_tiles(self, output, tiles=None, tile_size=None, margin=16, tile=None, **options):
        """Mesh in tiles (docs/scale-out.md): `tiles` = (nx, ny, nz) or `tile_size` cells per
        side. `output` is a mesh file (the welded mesh, equal to the untiled one) or a folder
        (ends in '/'; a part per tile, index.gltf and manifest.json); `tile` runs one tile only
        (into a folder; then sdfkit.merge). Mesh options as mesh(). Returns the report (a dict)."""
        report = self._core().mesh_tiles(str(output), dict(options), None if tiles is None else tuple(tiles),
                                         tile_size, margin, tile)
        return _json.loads(report)

    def save(self, path, **mesh_options):
        """Mesh and write to path (.glb .gltf .obj .ply .stl .off); returns the Mesh.
        binary, quantize and compress as Mesh.save."""
        binary = mesh_options.pop("binary", True)
        quantize = mesh_options.pop("quantize", False)
        compress = mesh_options.pop("compress", False)
        m = self.mesh(**mesh_options)
        m.save(path, binary=binary, quantize=quantize, compress=compress)
        return m

    def training_set(self, points, near_surface=0.0, near_fraction=0.5, seed=1):
        """Neural-SDF training data: an (N, 7) float64 array of x, y, z, distance, gx, gy, gz:
        uniform points in the bounds and, with near_surface = sigma > 0, a share near_fraction
        of points on the surface offset by N(0, sigma^2) per axis (as `sdfkit eval --random`)."""
        return _sdfkit.training_set(self._core(), points, near_surface, near_fraction, seed)

    def sample(self, voxel_size=None, resolution=None, half_width=3.0):
        """The sparse narrow-band level set (OpenVDB) of the node."""
        return LevelSet(self._core().sample(voxel_size=voxel_size, resolution=resolution, half_width=half_width))

    def render(self, width=640, height=360, camera=None, tracer="sphere", shadows=False, ao=False, path=None,
               cones=None):
        """Ray-march: an (H, W, 4) uint8 RGBA array; with path, also written as PNG. The report
        (as `sdfkit render --json`) is in the attribute `last_render_report` of the module.
        cones: the cone pre-pass (None: on for the enhanced tracer only, as `--cones`/`--no-cones`)."""
        global last_render_report
        pixels, report = self._core().render(width, height, tracer, shadows, ao, camera, path, cones)
        last_render_report = _json.loads(report)
        return pixels

    def render_sequence(self, frames, orbit=None, path=None, width=640, height=360, tracer="sphere", reuse=True,
                        compare=False, camera=None, cones=None):
        """Frames along a camera path (as `sdfkit render --frames`): `orbit` degrees per frame about
        the bounds' centre, or `path`, a list of cameras {"eye": [x, y, z], "target": [...], "up": [...],
        "fov": deg} interpolated linearly. Temporal reuse is on unless reuse=False; compare=True
        also renders every frame without it. cones: the cone pre-pass, as in render(). A list of
        (H, W, 4) uint8 arrays; the sequence report (as `sdfkit render --frames N --json`) is in
        `last_render_report`."""
        global last_render_report
        cameras = _json.dumps(path) if path is not None else None
        frames_out, report = self._core().render_sequence(width, height, tracer, frames, orbit, cameras, reuse, compare,
                                                          camera, cones)
        last_render_report = _json.loads(report)
        return frames_out

    # --- operators: the hard CSG versions -----------------------------------------------
    def __or__(self, other):
        return union(self, other)

    def __and__(self, other):
        return intersection(self, other)

    def __sub__(self, other):
        return difference(self, other)

    def __xor__(self, other):
        return xor(self, other)

    def __eq__(self, other):
        return isinstance(other, Node) and self._document() == other._document()

    def __hash__(self):
        return hash(_json.dumps(self._document(), sort_keys=True))

    def __repr__(self):
        return f"sdfkit.Node({_json.dumps(self._tree)[:200]})"


class Mesh:
    """A triangle mesh: vertices (V, 3) float32, triangles (T, 3) uint32, normals (V, 3),
    triangle_materials (T,), and report (the fields of `sdfkit mesh --json`)."""

    def __init__(self, core):
        self._core = core
        self.report = _json.loads(core.report_json)

    @property
    def vertices(self):
        return self._core.vertices

    @property
    def triangles(self):
        return self._core.triangles

    @property
    def normals(self):
        return self._core.normals

    @property
    def triangle_materials(self):
        return self._core.triangle_materials

    @property
    def colors(self):
        """Linear RGB per vertex (mesh(vertex_colors=True)); empty otherwise."""
        return self._core.colors

    def save(self, path, binary=True, quantize=False, compress=False):
        """Write atomically; the format comes from the extension. quantize (KHR_mesh_quantization)
        and compress (EXT_meshopt_compression) apply to .glb and .gltf (docs/output.md)."""
        self._core.save(path, binary, quantize, compress)

    def __len__(self):
        return len(self._core)


class LevelSet:
    """A sparse narrow-band OpenVDB level set."""

    def __init__(self, core):
        self._core = core

    @property
    def voxel_size(self):
        return self._core.voxel_size

    @property
    def active_voxels(self):
        return self._core.active_voxels

    def eval(self, points):
        """Trilinearly interpolated values at (N, 3) points (clamped to the band outside it)."""
        return self._core.eval(_asarray(points))

    def save(self, path):
        """Write as .vdb (atomically)."""
        self._core.save(path)

    def mesh(self, method="dc", **options):
        """Mesh the level set (as Node.mesh, without sampling: the grid's voxel size)."""
        return Mesh(self._core.mesh(dict(options, method=method)))

    def render(self, width=640, height=360, camera=None, shadows=False, ao=False, path=None):
        """Ray-trace the level set (OpenVDB's intersector, as `sdfkit render X.vdb`): an (H, W, 4)
        uint8 array; the report is in sdfkit.last_render_report."""
        global last_render_report
        pixels, report = self._core.render(width, height, shadows, ao, camera, path)
        last_render_report = _json.loads(report)
        return pixels


last_render_report = None


def _as_path(x, tmpdir, name):
    """A file for check(): paths pass through, nodes become scene files, meshes .glb files,
    level sets .vdb files (in tmpdir)."""
    import os
    if isinstance(x, (str, bytes)) or hasattr(x, "__fspath__"):
        return os.fspath(x)
    if isinstance(x, Node):
        p = os.path.join(tmpdir, name + ".json")
        with open(p, "w", encoding="utf-8") as f:
            f.write(x.to_json())
        return p
    if isinstance(x, Mesh):
        p = os.path.join(tmpdir, name + ".glb")
        x.save(p)
        return p
    if isinstance(x, LevelSet):
        p = os.path.join(tmpdir, name + ".vdb")
        x.save(p)
        return p
    raise TypeError(f"check(): expected a path, Node, Mesh or LevelSet, got {type(x).__name__}")


def merge(folder, output=None):
    """Checks a folder of tile parts (one plan, complete, checksums), writes its index.gltf and
    manifest.json and, with `output`, the welded mesh. Returns the report (a dict)."""
    return _json.loads(_sdfkit.merge(str(folder), "" if output is None else str(output)))


def check(a, b=None, samples=100000, seed=1, voxel_size=None, max_error_voxels=None, self_intersections=True):
    """Distances and topology between scenes, level sets and meshes (CGAL), as `sdfkit check
    --json` reports them: a dict. Without b, the topology of mesh a."""
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        pa = _as_path(a, tmp, "a")
        pb = _as_path(b, tmp, "b") if b is not None else ""
        return _json.loads(_sdfkit.check(pa, pb, samples, seed, voxel_size, max_error_voxels, self_intersections,
                                         _FUNCTIONS))


# Functions of custom nodes, by the name their nodes carry ("python:<nonce>:<n>:<function name>"). They
# live as long as the module: a scene written by to_json() and read back by from_json() in the
# same process finds them; any other reader (the CLI) reports that the function is not available.
_FUNCTIONS = {}
_FUNCTION_IDS = _itertools.count(1)
# Names carry this process's nonce: a scene file written by another process cannot bind to a
# function of this one by number.
_NONCE = _os.urandom(4).hex()


def custom(fn, bounds=((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0)), lipschitz=1.0, material=None):
    """An SDF written in Python: fn maps an (N, 3) float64 array of points to (N,) distances
    (vectorised NumPy, or a neural network's forward pass). It meshes, samples, renders, checks
    and evaluates like any node and composes with every operator and transform.

    bounds: (min corner, max corner), a box holding the surface and the interior.
    lipschitz: L with |fn(a) - fn(b)| <= L |a - b|; the sparse sampler skips space on it, so it
    must hold (an overestimate only costs time). sdfkit calls fn from its worker threads with
    batches of up to 16,384 points (one at a time: the GIL); a function that raises, returns
    the wrong shape or a NaN stops the job with a ValueError, and nothing is written."""
    if not callable(fn):
        raise TypeError(f"custom(): expected a function of (N, 3) points, got {type(fn).__name__}")
    try:
        lo, hi = bounds
    except (TypeError, ValueError):
        raise ValueError("custom(): bounds: expected (min corner, max corner)") from None
    name = f"python:{_NONCE}:{next(_FUNCTION_IDS)}:{getattr(fn, '__name__', 'function')}"
    _FUNCTIONS[name] = fn
    tree = {"type": "custom", "function": name, "min": _plain(lo), "max": _plain(hi), "lipschitz": _plain(lipschitz)}
    Node(tree)._core()  # validate now (bounds, lipschitz): the reader's messages (the material: in its scene)
    if material is not None:
        tree["material"] = material
    return Node(tree)


def load_level_set(path):
    return LevelSet(_sdfkit.load_level_set(path))


def sample_mesh(path, voxel_size=None, resolution=None, half_width=3.0, sign="auto"):
    """A mesh file (.off .obj .ply .stl .glb .gltf) as a narrow-band level set (OpenVDB's exact
    unsigned distances, signs by pseudonormals for watertight meshes, else the generalised winding
    number; docs/mesh-nodes.md). Warnings (e.g. "the mesh is not watertight ...") go to
    warnings.warn."""
    core, warnings = _sdfkit.sample_mesh(str(path), voxel_size, resolution, half_width, sign)
    import warnings as _warnings
    for w in warnings:
        _warnings.warn(w, stacklevel=2)
    return LevelSet(core)


def _absolute_file_paths(tree, folder):
    """Mesh and grid nodes' relative paths made absolute from `folder` (a scene file's)."""
    if isinstance(tree, dict):
        if tree.get("type") in ("mesh", "grid") and isinstance(tree.get("path"), str) and not _os.path.isabs(tree["path"]):
            tree["path"] = _os.path.normpath(_os.path.join(folder, tree["path"]))
        for k in ("child", "children"):
            if k in tree:
                _absolute_file_paths(tree[k], folder)
    elif isinstance(tree, list):
        for t in tree:
            _absolute_file_paths(t, folder)


def from_json(text, source="json"):
    """A node (with its scene's materials, bounds and camera) from a JSON scene document."""
    doc = _json.loads(text)
    if not isinstance(doc, dict) or "sdf" not in doc:
        raise ValueError(f"{source}: expected a scene object with an \"sdf\" node")
    _sdfkit.Compiled(text, source, _FUNCTIONS)  # validate with the scene reader (its messages, JSON paths)
    tree = doc.pop("sdf")
    scene = {k: v for k, v in doc.items() if k in ("materials", "bounds", "camera")}
    return Node(tree, scene)


def load(path):
    """A scene file (.json) as a node; a mesh file as a mesh node. Mesh and grid nodes' relative
    paths start from the scene file's folder."""
    path = str(path)
    if _os.path.splitext(path)[1].lower() in (".off", ".obj", ".ply", ".stl", ".glb", ".gltf"):
        return Node({"type": "mesh", "path": _os.path.abspath(path)})
    with open(path, encoding="utf-8") as f:
        doc = _json.load(f)
    if isinstance(doc, dict) and "sdf" in doc:
        _absolute_file_paths(doc["sdf"], _os.path.dirname(_os.path.abspath(path)))
    elif isinstance(doc, dict):
        _absolute_file_paths(doc, _os.path.dirname(_os.path.abspath(path)))
        doc = {"sdf": doc}
    return from_json(_json.dumps(doc), path)


# --- one function per catalogue node, generated from the node table ------------------------

def _make_leaf(name):
    def f(*args, material=None, **kwargs):
        tree = {"type": name, **_params(name, args, kwargs)}
        if material is not None:
            tree["material"] = material
        return Node(tree)
    return f


def _make_combinator(name):
    def f(*children, material=None, **kwargs):
        if not children:
            raise TypeError(f"{name}() needs at least one node")
        for c in children:
            if not isinstance(c, Node):
                raise TypeError(f"{name}(): children must be sdfkit nodes, got {type(c).__name__}")
        tree = {"type": name, **_params(name, (), kwargs),
                "children": [_copy.deepcopy(c._tree) for c in children]}
        if material is not None:
            tree["material"] = material
        scene = {}
        for c in children:
            scene.update(c._scene)
        return Node(tree, scene)
    return f


def _make_transform(name):
    def f(child, *args, material=None, **kwargs):
        if not isinstance(child, Node):
            raise TypeError(f"{name}(): expected an sdfkit node, got {type(child).__name__}")
        tree = {"type": name, **_params(name, args, kwargs), "child": _copy.deepcopy(child._tree)}
        if material is not None:
            tree["material"] = material
        return Node(tree, child._scene)
    return f


for _name, (_kind, _doc, _names, _defaults) in _TYPES.items():
    if _kind in ("primitive", "primitive_2d"):
        _f = _make_leaf(_name)
    elif _kind == "combinator":
        _f = _make_combinator(_name)
    else:
        _f = _make_transform(_name)
        setattr(Node, _name, _f)  # transforms are methods too: node.translate(...)
    _f.__name__ = _name
    _f.__doc__ = f"{_doc}\n\nParameters (JSON names, defaults): " + ", ".join(
        f"{n}={_defaults.get(n)!r}" for n in _names)
    globals()[_name] = _f
    __all__.append(_name)
