// The compiled part of the Python module `sdfkit` (pybind11). Python builds node trees as plain
// data (python/sdfkit/__init__.py, names and defaults from the node table below); this file
// compiles them with the scene reader (same validation, same messages) and runs the library:
// batch evaluation over NumPy arrays with the GIL released, meshing, sampling, saving, rendering.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <malloc.h>
#include <sys/mman.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/error.h"
#include "pipeline/check_job.h"
#include "pipeline/pipeline.h"
#include "pipeline/render_job.h"
#include "pipeline/tiles.h"
#include "query/query.h"
#include "sdf/custom.h"
#include "sdf/node.h"
#include "sdf/scene_write.h"

namespace py = pybind11;
using namespace sdfkit;

namespace {

/// A parsed and compiled scene. Immutable; safe to evaluate from several Python threads.
struct Compiled {
  Scene scene;
  std::shared_ptr<const eval::Program> program;
};

/// Memory as the CLI has it. Large meshes and grids touch hundreds of MB of fresh memory; with
/// transparent huge pages in "madvise" mode each 4 KiB page costs a fault, so the CLI's launcher
/// starts it with glibc's huge-page and threshold tunables (apps/sdfkit/launcher.cpp). Python is
/// running before the module loads, so before each job the module does the same by hand: the
/// malloc settings once (mallopt: every block from the heap, freed memory kept), the heap
/// grown once by a 1 GiB pad and the malloc arenas of TBB's worker threads created, then the
/// heap and those arenas advised for huge pages. Off when SDFKIT_NO_HUGEPAGES or GLIBC_TUNABLES is set, or THP is not
/// in "madvise" mode (as the launcher).
void prepareMemory() {
  static const bool wanted = [] {
    if (std::getenv("SDFKIT_NO_HUGEPAGES") || std::getenv("GLIBC_TUNABLES")) return false;
    std::ifstream f("/sys/kernel/mm/transparent_hugepage/enabled");
    std::string mode((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    return mode.find("[madvise]") != std::string::npos;
  }();
  if (!wanted) return;
  static std::once_flag once;
  std::call_once(once, [] {
    // Every block from the heap (no mmap of large blocks: those would get no advice), the heap
    // grown 1 GiB of address space at a time (advised below), freed memory kept up to 1 GiB.
    mallopt(M_MMAP_MAX, 0);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    mallopt(M_TOP_PAD, 1 << 30);
    // grow the heap now (by the pad), so that the job's blocks come from advised space
    char* top = static_cast<char*>(sbrk(0));
    std::vector<void*> blocks;
    while (static_cast<char*>(sbrk(0)) == top && blocks.size() < 64) blocks.push_back(std::malloc(1 << 20));
    for (void* b : blocks) std::free(b);
    // the worker threads and their malloc arenas
    tbb::parallel_for(0, 4096, [](int) { std::free(std::malloc(64)); });
  });
  // Only malloc's own space: the heap, and the arenas of other threads (glibc reserves each as a
  // 64 MiB region aligned to 64 MiB, HEAP_MAX_SIZE on 64-bit). Users' arrays, thread stacks and
  // other mappings are left as they are.
  constexpr uintptr_t kArena = uintptr_t(64) << 20;
  static std::mutex m;
  std::lock_guard<std::mutex> lock(m);
  std::ifstream maps("/proc/self/maps");
  std::string line;
  while (std::getline(maps, line)) {
    std::istringstream in(line);
    std::string range, perms, offset, dev, inode, path;
    in >> range >> perms >> offset >> dev >> inode >> path;
    if (!(path.empty() || path == "[heap]") || perms.size() < 4 || perms[3] != 'p') continue;
    const size_t dash = range.find('-');
    const uintptr_t a = std::stoull(range.substr(0, dash), nullptr, 16), b = std::stoull(range.substr(dash + 1), nullptr, 16);
    if (path == "[heap]") madvise(reinterpret_cast<void*>(a), b - a, MADV_HUGEPAGE);
    else if (a % kArena == 0 && b - a <= kArena) madvise(reinterpret_cast<void*>(a), kArena, MADV_HUGEPAGE);
  }
}

/// A NumPy function as a custom node's function (sdfkit.custom): called with an (n, 3) float64
/// array, it must return n finite distances. Called from sdfkit's worker threads, each call
/// under the GIL; what goes wrong becomes an sdfkit::Error (a ValueError in Python) that names
/// the function, and stops the job before anything is written.
class PyCustomFunction final : public sdf::CustomFunction {
 public:
  PyCustomFunction(py::object fn, std::string name) : fn_(std::move(fn)), name_(std::move(name)) {}
  ~PyCustomFunction() override {
    if (!Py_IsInitialized()) {
      fn_.release();  // the interpreter is gone: nothing to give back
      return;
    }
    py::gil_scoped_acquire gil;
    fn_ = py::object();
  }

  void evaluate(const double* x, const double* y, const double* z, size_t n, double* out) const override {
    py::gil_scoped_acquire gil;
    py::object r;
    try {
      py::array_t<double> pts({py::ssize_t(n), py::ssize_t(3)});
      double* p = pts.mutable_data();
      for (size_t i = 0; i < n; ++i) p[3 * i] = x[i], p[3 * i + 1] = y[i], p[3 * i + 2] = z[i];
      // In an isolated region: a function that evaluates other nodes runs their parallel loops
      // without this thread picking up the job's own tasks (whose workspace it is using).
      tbb::this_task_arena::isolate([&] { r = fn_(pts); });
    } catch (py::error_already_set& e) {
      if (!e.matches(PyExc_Exception)) throw;  // KeyboardInterrupt, SystemExit: not the function's error
      fail("raised " + std::string(e.what()));
    }
    py::array_t<double> result;
    bool converted = false;
    try {
      result = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(r);
      converted = bool(result);
    } catch (py::error_already_set&) {
    }
    if (!converted)
      fail("returned " + std::string(py::str(py::type::of(r).attr("__name__"))) + ", expected an array of " +
           std::to_string(n) + " distances");
    const bool column = result.ndim() == 2 && result.shape(1) == 1;
    if (!((result.ndim() == 1 || column) && size_t(result.shape(0)) == n)) {
      std::string shape = "(";
      for (py::ssize_t d = 0; d < result.ndim(); ++d) shape += (d ? ", " : "") + std::to_string(result.shape(d));
      if (result.ndim() == 1) shape += ",";
      fail("returned an array of shape " + shape + ") for " + std::to_string(n) + " points, expected (" +
           std::to_string(n) + ",)");
    }
    const double* values = result.data();  // C-contiguous: (n,) or (n, 1)
    for (size_t i = 0; i < n; ++i) {
      const double v = values[i];
      if (!std::isfinite(v))
        fail("returned " + std::string(std::isnan(v) ? "NaN" : "an infinite value") + " at (" + std::to_string(x[i]) +
             ", " + std::to_string(y[i]) + ", " + std::to_string(z[i]) + ")");
      out[i] = v;
    }
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(ErrorKind::InvalidInput, "custom function " + name_ + ": " + what);
  }
  py::object fn_;
  std::string name_;
};

/// Resolves custom nodes' function names through `functions` ({name: callable}, the package's
/// registry), one PyCustomFunction per name. Callable with or without the GIL.
sdf::CustomResolver pythonResolver(const py::object& functions) {
  if (functions.is_none()) return {};
  auto table = std::make_shared<py::object>(functions);
  auto made = std::make_shared<std::map<std::string, std::shared_ptr<const sdf::CustomFunction>>>();
  return [table, made](const std::string& name) -> std::shared_ptr<const sdf::CustomFunction> {
    py::gil_scoped_acquire gil;
    auto it = made->find(name);
    if (it != made->end()) return it->second;
    py::dict d = table->cast<py::dict>();
    if (!d.contains(name)) return nullptr;
    py::object fn = d[py::str(name)];
    std::string label = name;
    if (py::hasattr(fn, "__name__")) label = "'" + std::string(py::str(fn.attr("__name__"))) + "' (" + name + ")";
    auto impl = std::make_shared<PyCustomFunction>(fn, label);
    made->emplace(name, impl);
    return impl;
  };
}

/// Compiles scene text; custom nodes name their functions in `functions` ({name: callable}).
std::shared_ptr<Compiled> compileJson(const std::string& json, const std::string& source, const py::object& functions) {
  auto c = std::make_shared<Compiled>();
  c->scene = sdfkit::parseScene(json, source, pythonResolver(functions));  // mesh and grid nodes read their files
  c->program = std::make_shared<const eval::Program>(eval::compile(c->scene));
  return c;
}

/// (N, 3) points of any float dtype and order, as double structure-of-arrays.
struct Points {
  std::vector<double> x, y, z;
  size_t n = 0;
};

Points readPoints(const py::array& arr) {
  auto a = py::array_t<double, py::array::forcecast>::ensure(arr);
  if (!a || a.ndim() != 2 || a.shape(1) != 3)
    throw py::value_error("points: expected an (N, 3) array of numbers");
  Points p;
  p.n = size_t(a.shape(0));
  p.x.resize(p.n), p.y.resize(p.n), p.z.resize(p.n);
  auto r = a.unchecked<2>();
  for (size_t i = 0; i < p.n; ++i) p.x[i] = r(i, 0), p.y[i] = r(i, 1), p.z[i] = r(i, 2);
  return p;
}

/// (N, 3) array -> points; a (3,) array broadcasts to n rows when n > 0.
std::vector<Vec3> readVecs(const py::array& arr, const char* name, size_t n = 0) {
  auto a = py::array_t<double, py::array::forcecast>::ensure(arr);
  if (a && a.ndim() == 1 && a.shape(0) == 3 && n > 0) {
    auto r = a.unchecked<1>();
    return std::vector<Vec3>(n, Vec3(r(0), r(1), r(2)));
  }
  if (!a || a.ndim() != 2 || a.shape(1) != 3) throw py::value_error(std::string(name) + ": expected an (N, 3) array of numbers");
  std::vector<Vec3> v(size_t(a.shape(0)));
  auto r = a.unchecked<2>();
  for (size_t i = 0; i < v.size(); ++i) v[i] = Vec3(r(i, 0), r(i, 1), r(i, 2));
  return v;
}
/// (N,) array (or a scalar broadcast to n).
std::vector<double> readScalars(const py::object& obj, const char* name, size_t n) {
  auto a = py::array_t<double, py::array::forcecast>::ensure(obj);
  if (a && a.ndim() == 0) return std::vector<double>(n, *a.data());
  if (!a || a.ndim() != 1 || size_t(a.shape(0)) != n)
    throw py::value_error(std::string(name) + ": expected a number or an (N,) array matching the other arguments");
  return std::vector<double>(a.data(), a.data() + n);
}
py::array_t<double> vecArray(const std::vector<Vec3>& v) {
  py::array_t<double> out({py::ssize_t(v.size()), py::ssize_t(3)});
  if (!v.empty()) std::memcpy(out.mutable_data(), v.data(), v.size() * sizeof(Vec3));
  return out;
}
template <class T> py::array_t<T> scalarArray(const std::vector<T>& v) {
  py::array_t<T> out(py::ssize_t(v.size()));
  if (!v.empty()) std::memcpy(out.mutable_data(), v.data(), v.size() * sizeof(T));
  return out;
}
py::array statusArray(const std::vector<query::Status>& st) {
  py::list names;
  for (query::Status s : st) names.append(query::statusName(s));
  return py::module_::import("numpy").attr("array")(names);
}

MeshOptions meshOptionsFrom(const py::dict& d) {
  MeshOptions o;
  for (auto item : d) {
    const std::string k = py::str(item.first);
    py::handle v = item.second;
    if (v.is_none()) continue;
    if (k == "method") o.method = parseMeshMethod(v.cast<std::string>());
    else if (k == "voxel_size") o.voxelSize = v.cast<double>();
    else if (k == "resolution") o.resolution = v.cast<int>();
    else if (k == "half_width") o.halfWidth = v.cast<double>();
    else if (k == "adaptivity") o.adaptivity = v.cast<double>();
    else if (k == "clean") o.clean = v.cast<bool>();
    else if (k == "weld") o.weld = v.cast<bool>();
    else if (k == "decimate") o.decimate = Length::world(v.cast<double>());
    else if (k == "decimate_voxels") o.decimate = Length::inVoxels(v.cast<double>());
    else if (k == "max_triangles") o.maxTriangles = v.cast<size_t>();
    else if (k == "topology") o.topology = v.cast<bool>();
    else if (k == "threads") o.threads = v.cast<int>();
    else if (k == "max_memory") o.maxMemory = v.cast<uint64_t>();
    else if (k == "vertex_colors") o.vertexColors = v.cast<bool>();
    else if (k == "repair") o.repair = v.cast<bool>();
    else throw py::type_error("mesh: unknown option '" + k + "'");
  }
  return o;
}

/// A mesh with its report; arrays are copied out on access.
struct PyMesh {
  mesh::Mesh mesh;
  std::string reportJson;
};

py::array_t<float> vec3Array(const std::vector<Vec3f>& v) {
  py::array_t<float> out({py::ssize_t(v.size()), py::ssize_t(3)});
  if (!v.empty()) std::memcpy(out.mutable_data(), v.data(), v.size() * sizeof(Vec3f));
  return out;
}

struct PyLevelSet {
  grid::LevelSet levelSet;
  std::shared_ptr<const eval::Program> program;  // the scene it came from (materials, normals), may be null
};

/// The settings of a render call from Python (the tracer is the caller's).
RenderSettings renderSettings(int width, int height, bool shadows, bool ao, const std::optional<std::string>& camera) {
  RenderSettings s;
  s.options.width = width;
  s.options.height = height;
  s.options.shadows = shadows;
  s.options.ao = ao;
  s.camera = camera;
  return s;
}

/// Runs `draw` without the GIL (writing the PNG when a path is given) and returns
/// (pixels (H, W, 4) uint8, report JSON).
template <class Draw>
py::tuple renderToPython(const RenderSettings& s, const std::optional<std::string>& path, Draw draw) {
  RenderReport r;
  render::RenderResult img;
  prepareMemory();
  {
    py::gil_scoped_release release;
    img = draw(s, &r);
    if (path) {
      render::writePng(img.image, *path, false);
      r.output = *path;
    }
  }
  py::array_t<uint8_t> pixels({py::ssize_t(img.image.height), py::ssize_t(img.image.width), py::ssize_t(4)});
  std::memcpy(pixels.mutable_data(), img.image.rgba.data(), img.image.rgba.size());
  return py::make_tuple(pixels, toJson(r));
}

/// The default parameters of the node type with variant index i.
template <size_t... I>
sdf::NodeParams defaultParams(size_t i, std::index_sequence<I...>) {
  sdf::NodeParams out;
  ((i == I ? (void)(out = std::variant_alternative_t<I, sdf::NodeParams>{}) : (void)0), ...);
  return out;
}

}  // namespace

PYBIND11_MODULE(_sdfkit, m) {
  m.doc() = "sdfkit's compiled core; use the sdfkit package";
  m.attr("__version__") = SDFKIT_VERSION;

  // Bad input (a parameter, an option, a file's content): sdfkit.InputError, a ValueError whose
  // `option` names the option it is about ("" for scene content, whose message has the JSON path).
  // (Allocated once and never destroyed: it must outlive the interpreter's finalisation.)
  static py::exception<Error>& inputError = *new py::exception<Error>(m, "InputError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      if (e.kind() == ErrorKind::Io) {
        PyErr_SetString(PyExc_OSError, e.what());
      } else if (e.kind() == ErrorKind::InvalidInput) {
        py::object value = py::handle(inputError.ptr())(py::str(e.what()));
        value.attr("option") = py::str(e.option());
        PyErr_SetObject(inputError.ptr(), value.ptr());
      } else if (e.kind() == ErrorKind::Resources) {
        PyErr_SetString(PyExc_MemoryError, e.what());
      } else {
        PyErr_SetString(PyExc_RuntimeError, e.what());
      }
    }
  });

  // The node table: name, kind, doc, parameter names in table order, defaults as JSON.
  m.def("node_types", [] {
    py::list out;
    int count = 0;
    sdf::allTypeNames(&count);
    for (int i = 0; i < count; ++i) {
      const auto type = static_cast<sdf::NodeType>(i);
      sdf::Node node;
      // Combinators and transforms are written with a placeholder child (dropped by the caller).
      if (sdf::isCombinator(type) || sdf::isTransform(type)) node.children.push_back(sdf::Node{sdf::Sphere{}});
      node.params = defaultParams(size_t(i), std::make_index_sequence<std::variant_size_v<sdf::NodeParams>>());
      std::vector<std::string> names;
      std::visit([&](auto& params) {
        using T = std::decay_t<decltype(params)>;
        auto collect = [&](const char* name, auto&&...) { names.push_back(name); };
        T::fields(params, collect);
      }, node.params);
      const char* kind = "";
      switch (sdf::kindOf(type)) {
        case sdf::NodeKind::Primitive: kind = "primitive"; break;
        case sdf::NodeKind::Primitive2D: kind = "primitive_2d"; break;
        case sdf::NodeKind::Combinator: kind = "combinator"; break;
        case sdf::NodeKind::Transform: kind = "transform"; break;
      }
      out.append(py::make_tuple(sdf::typeName(type), kind, sdf::typeDoc(type), names, sdf::toJson(node)));
    }
    return out;
  });

  py::class_<Compiled, std::shared_ptr<Compiled>>(m, "Compiled")
      .def(py::init(&compileJson), py::arg("json"), py::arg("source") = "python", py::arg("functions") = py::none())
      .def("to_json", [](const Compiled& c) { return sdf::writeScene(c.scene); })
      .def("info", [](const Compiled& c) { return toJson(describe(c.scene)); })
      .def("eval",
           [](const Compiled& c, const py::array& pts) {
             Points p = readPoints(pts);
             py::array_t<double> out(py::ssize_t(p.n));
             double* d = out.mutable_data();
             {
               py::gil_scoped_release release;
               eval::Workspace ws = c.program->workspace();
               c.program->eval(p.x.data(), p.y.data(), p.z.data(), p.n, d, ws);
             }
             return out;
           })
      .def("gradient",
           [](const Compiled& c, const py::array& pts) {
             Points p = readPoints(pts);
             std::vector<Vec3> q(p.n), g(p.n);
             std::vector<double> d(p.n);
             py::array_t<double> out({py::ssize_t(p.n), py::ssize_t(3)});
             {
               py::gil_scoped_release release;
               for (size_t i = 0; i < p.n; ++i) q[i] = Vec3(p.x[i], p.y[i], p.z[i]);
               eval::Workspace ws = c.program->workspace();
               c.program->analyticGradients(q.data(), p.n, d.data(), g.data(), ws);
             }
             std::memcpy(out.mutable_data(), g.data(), p.n * sizeof(Vec3));
             return out;
           })
      .def("material",
           [](const Compiled& c, const py::array& pts) {
             Points p = readPoints(pts);
             py::array_t<int32_t> out(py::ssize_t(p.n));
             std::vector<double> d(p.n);
             {
               py::gil_scoped_release release;
               eval::Workspace ws = c.program->workspace();
               c.program->eval(p.x.data(), p.y.data(), p.z.data(), p.n, d.data(), ws, out.mutable_data());
             }
             return out;
           })
      .def("closest",
           [](const Compiled& c, const py::array& pts, double tolerance) {
             std::vector<Vec3> p = readVecs(pts, "points");
             query::ClosestOptions o;
             o.tolerance = tolerance;
             std::vector<query::ClosestResult> r;
             {
               py::gil_scoped_release release;
               r = query::closestPoints(*c.program, p, o);
             }
             std::vector<Vec3> q(r.size()), n(r.size());
             std::vector<double> d(r.size()), lb(r.size());
             std::vector<uint8_t> cert(r.size()), found(r.size()), searched(r.size());
             std::vector<int32_t> m(r.size());
             for (size_t i = 0; i < r.size(); ++i) {
               q[i] = r[i].point, n[i] = r[i].normal, d[i] = r[i].distance, lb[i] = r[i].lowerBound;
               cert[i] = r[i].certified, m[i] = r[i].material, found[i] = r[i].found, searched[i] = r[i].searched;
             }
             py::dict out;
             out["point"] = vecArray(q);
             out["distance"] = scalarArray(d);
             out["normal"] = vecArray(n);
             out["lower_bound"] = scalarArray(lb);
             out["certified"] = scalarArray(cert).attr("astype")("bool");
             out["material"] = scalarArray(m);
             out["found"] = scalarArray(found).attr("astype")("bool");
             out["searched"] = scalarArray(searched).attr("astype")("bool");
             return out;
           },
           py::arg("points"), py::arg("tolerance") = query::ClosestOptions{}.tolerance)
      .def("raycast",
           [](const Compiled& c, const py::array& origins, const py::array& directions, const py::object& maxDistance,
              double tolerance, int maxSteps, bool localBounds) {
             if (maxSteps < 1) throw py::value_error("max_steps: expected a number >= 1");
             std::vector<Vec3> o = readVecs(origins, "origins");
             std::vector<Vec3> d = readVecs(directions, "directions", o.size());
             if (o.size() == 1 && d.size() > 1) o.assign(d.size(), o[0]);
             if (d.size() != o.size()) throw py::value_error("directions: expected as many rows as origins");
             std::vector<double> md = maxDistance.is_none() ? std::vector<double>(o.size(), INFINITY)
                                                            : readScalars(maxDistance, "max_distance", o.size());
             std::vector<query::QueryRay> rays(o.size());
             for (size_t i = 0; i < o.size(); ++i) rays[i] = query::QueryRay{o[i], d[i], md[i]};
             query::MarchOptions mo;
             mo.tolerance = tolerance;
             mo.maxSteps = maxSteps;
             mo.localBounds = localBounds;
             std::vector<query::RayHit> r;
             {
               py::gil_scoped_release release;
               r = query::raycast(*c.program, rays, mo);
             }
             std::vector<query::Status> st(r.size());
             std::vector<Vec3> p(r.size()), n(r.size());
             std::vector<double> t(r.size());
             std::vector<int32_t> m(r.size()), steps(r.size());
             for (size_t i = 0; i < r.size(); ++i) {
               st[i] = r[i].status, p[i] = r[i].point, n[i] = r[i].normal, m[i] = r[i].material, steps[i] = r[i].steps;
               t[i] = r[i].status == query::Status::Miss ? INFINITY : r[i].distance;
             }
             py::dict out;
             out["status"] = statusArray(st);
             out["distance"] = scalarArray(t);
             out["point"] = vecArray(p);
             out["normal"] = vecArray(n);
             out["material"] = scalarArray(m);
             out["steps"] = scalarArray(steps);
             return out;
           },
           py::arg("origins"), py::arg("directions"), py::arg("max_distance") = py::none(),
           py::arg("tolerance") = query::MarchOptions{}.tolerance, py::arg("max_steps") = query::MarchOptions{}.maxSteps,
           py::arg("local_bounds") = query::MarchOptions{}.localBounds)
      .def("sweep",
           [](const Compiled& c, const py::object& radius, const py::array& from, const py::array& to, double tolerance,
              int maxSteps, bool localBounds) {
             if (maxSteps < 1) throw py::value_error("max_steps: expected a number >= 1");
             std::vector<Vec3> a = readVecs(from, "start"), b = readVecs(to, "end", a.size());
             if (b.size() != a.size()) throw py::value_error("end: expected as many rows as start");
             std::vector<double> rad = readScalars(radius, "radius", a.size());
             std::vector<query::SphereSweep> sw(a.size());
             for (size_t i = 0; i < a.size(); ++i) sw[i] = query::SphereSweep{rad[i], a[i], b[i]};
             query::MarchOptions mo;
             mo.tolerance = tolerance;
             mo.maxSteps = maxSteps;
             mo.localBounds = localBounds;
             std::vector<query::SweepHit> r;
             {
               py::gil_scoped_release release;
               r = query::sweepSpheres(*c.program, sw, mo);
             }
             std::vector<query::Status> st(r.size());
             std::vector<Vec3> centre(r.size()), contact(r.size()), n(r.size());
             std::vector<double> t(r.size());
             std::vector<int32_t> m(r.size()), steps(r.size());
             std::vector<uint8_t> overlapping(r.size());
             for (size_t i = 0; i < r.size(); ++i) {
               st[i] = r[i].status, centre[i] = r[i].centre, contact[i] = r[i].contact, n[i] = r[i].normal;
               t[i] = r[i].status == query::Status::Miss ? INFINITY : r[i].time;
               m[i] = r[i].material, steps[i] = r[i].steps, overlapping[i] = r[i].initiallyOverlapping;
             }
             py::dict out;
             out["status"] = statusArray(st);
             out["time"] = scalarArray(t);
             out["centre"] = vecArray(centre);
             out["contact"] = vecArray(contact);
             out["normal"] = vecArray(n);
             out["material"] = scalarArray(m);
             out["steps"] = scalarArray(steps);
             out["initially_overlapping"] = scalarArray(overlapping).attr("astype")("bool");
             return out;
           },
           py::arg("radius"), py::arg("start"), py::arg("end"), py::arg("tolerance") = query::MarchOptions{}.tolerance,
           py::arg("max_steps") = query::MarchOptions{}.maxSteps, py::arg("local_bounds") = query::MarchOptions{}.localBounds)
      .def("shape_cast",
           [](const Compiled& c, const Compiled& other, const py::array& from, const py::array& to, double timeTolerance,
              const py::array& axis, const py::object& degrees, int64_t maxCells) {
             if (maxCells < 1) throw py::value_error("max_cells: expected a number >= 1");
             std::vector<Vec3> a = readVecs(from, "start"), b = readVecs(to, "end", a.size());
             if (b.size() != a.size()) throw py::value_error("end: expected as many rows as start");
             std::vector<Vec3> ax = readVecs(axis, "axis", a.size());
             if (ax.size() != a.size()) throw py::value_error("axis: expected as many rows as start");
             std::vector<double> deg = readScalars(degrees, "degrees", a.size());
             std::vector<query::ShapeCastPath> paths(a.size());
             for (size_t i = 0; i < a.size(); ++i) paths[i] = query::ShapeCastPath{a[i], b[i], ax[i], deg[i]};
             query::ShapeCastOptions o;
             o.timeTolerance = timeTolerance;
             o.maxCells = size_t(maxCells);
             std::vector<query::ShapeCastHit> r;
             {
               py::gil_scoped_release release;
               r = query::shapeCast(*c.program, *other.program, paths, o);
             }
             std::vector<query::Status> st(r.size());
             std::vector<Vec3> contact(r.size()), n(r.size());
             std::vector<double> t(r.size()), tu(r.size());
             std::vector<int32_t> m(r.size());
             std::vector<int64_t> cells(r.size());
             for (size_t i = 0; i < r.size(); ++i) {
               st[i] = r[i].status, contact[i] = r[i].contact, n[i] = r[i].normal;
               t[i] = r[i].status == query::Status::Miss ? INFINITY : r[i].time;
               tu[i] = r[i].status == query::Status::Hit ? r[i].timeUpper : INFINITY;
               m[i] = r[i].material, cells[i] = int64_t(r[i].cells);
             }
             py::dict out;
             out["status"] = statusArray(st);
             out["time"] = scalarArray(t);
             out["time_upper"] = scalarArray(tu);
             out["contact"] = vecArray(contact);
             out["normal"] = vecArray(n);
             out["material"] = scalarArray(m);
             out["cells"] = scalarArray(cells);
             return out;
           },
           py::arg("other"), py::arg("start"), py::arg("end"), py::arg("time_tolerance") = query::ShapeCastOptions{}.timeTolerance,
           py::arg("axis"), py::arg("degrees"), py::arg("max_cells") = int64_t(query::ShapeCastOptions{}.maxCells))
      .def("material_names",
           [](const Compiled& c) {
             std::vector<std::string> names;
             for (const Material& mat : c.scene.materials) names.push_back(mat.name);
             return names;
           })
      .def("mesh",
           [](const Compiled& c, const py::dict& options) {
             MeshOptions o = meshOptionsFrom(options);
             auto out = std::make_unique<PyMesh>();
             prepareMemory();
             {
               py::gil_scoped_release release;
               MeshResult r = meshScene(c.scene, *c.program, o);
               out->mesh = std::move(r.mesh);
               out->reportJson = toJson(r.report);
             }
             return out;
           })
      .def("mesh_tiles",
           [](const Compiled& c, const std::string& output, const py::dict& options, std::optional<std::array<int, 3>> tiles,
              std::optional<int> tileSize, int margin, std::optional<size_t> tile) {
             MeshOptions o = meshOptionsFrom(options);
             TileOptions t;
             t.tiles = tiles;
             t.tileSize = tileSize;
             t.marginVoxels = margin;
             TiledRunOptions run;
             if (tile) run.only = {*tile};
             prepareMemory();
             std::string report;
             {
               py::gil_scoped_release release;
               report = toJson(meshTiled(c.scene, *c.program, output, o, t, run));
             }
             return report;
           },
           py::arg("output"), py::arg("options"), py::arg("tiles") = py::none(), py::arg("tile_size") = py::none(),
           py::arg("margin") = 16, py::arg("tile") = py::none())
      .def("sample",
           [](const Compiled& c, std::optional<double> voxelSize, std::optional<int> resolution, double halfWidth) {
             SampleOptions o;
             o.voxelSize = voxelSize;
             o.resolution = resolution;
             o.halfWidth = halfWidth;
             auto out = std::make_unique<PyLevelSet>();
             prepareMemory();
             {
               py::gil_scoped_release release;
               out->levelSet = sdfkit::sample(c.scene, *c.program, o).levelSet;
               out->program = c.program;
             }
             return out;
           },
           py::arg("voxel_size") = py::none(), py::arg("resolution") = py::none(), py::arg("half_width") = 3.0)
      .def("render",
           [](const Compiled& c, int width, int height, const std::string& tracer, bool shadows, bool ao,
              std::optional<std::string> camera, std::optional<std::string> path, std::optional<bool> cones) {
             RenderSettings s = renderSettings(width, height, shadows, ao, camera);
             s.tracer = render::parseTracer(tracer);
             s.options.march.cones = cones;
             return renderToPython(s, path, [&](const RenderSettings& rs, RenderReport* r) { return renderScene(c.scene, rs, r); });
           },
           py::arg("width") = 640, py::arg("height") = 360, py::arg("tracer") = "sphere", py::arg("shadows") = false,
           py::arg("ao") = false, py::arg("camera") = py::none(), py::arg("path") = py::none(), py::arg("cones") = py::none())
      .def("render_sequence",
           [](const Compiled& c, int width, int height, const std::string& tracer, int frames, std::optional<double> orbit,
              std::optional<std::string> cameras, bool reuse, bool compare, std::optional<std::string> camera,
              std::optional<bool> cones) {
             SequenceSettings q;
             q.render = renderSettings(width, height, false, false, camera);
             q.render.tracer = render::parseTracer(tracer);
             q.render.options.march.cones = cones;
             q.frames = frames;
             q.orbitDegrees = orbit;
             if (cameras) q.path = parseCameraPath(*cameras, "cameras");
             q.reuse = reuse;
             q.compare = compare;
             std::vector<render::Image> images;
             SequenceReport r;
             prepareMemory();
             {
               py::gil_scoped_release release;
               r = renderSequence(c.scene, q, [&](int, const render::RenderResult& f) { images.push_back(f.image); });
             }
             py::list out;
             for (const render::Image& img : images) {
               py::array_t<uint8_t> pixels({py::ssize_t(img.height), py::ssize_t(img.width), py::ssize_t(4)});
               std::memcpy(pixels.mutable_data(), img.rgba.data(), img.rgba.size());
               out.append(pixels);
             }
             return py::make_tuple(out, toJson(r));
           },
           py::arg("width") = 640, py::arg("height") = 360, py::arg("tracer") = "sphere", py::arg("frames") = 1,
           py::arg("orbit") = py::none(), py::arg("cameras") = py::none(), py::arg("reuse") = true,
           py::arg("compare") = false, py::arg("camera") = py::none(), py::arg("cones") = py::none());

  py::class_<PyMesh>(m, "Mesh")
      .def_property_readonly("vertices", [](const PyMesh& p) { return vec3Array(p.mesh.positions); })
      .def_property_readonly("normals", [](const PyMesh& p) { return vec3Array(p.mesh.normals); })
      .def_property_readonly("triangles",
                             [](const PyMesh& p) {
                               py::array_t<uint32_t> out({py::ssize_t(p.mesh.triangleCount()), py::ssize_t(3)});
                               if (!p.mesh.indices.empty())
                                 std::memcpy(out.mutable_data(), p.mesh.indices.data(), p.mesh.indices.size() * 4);
                               return out;
                             })
      .def_property_readonly("triangle_materials",
                             [](const PyMesh& p) {
                               py::array_t<int32_t> out(py::ssize_t(p.mesh.triangleMaterial.size()));
                               if (!p.mesh.triangleMaterial.empty())
                                 std::memcpy(out.mutable_data(), p.mesh.triangleMaterial.data(),
                                             p.mesh.triangleMaterial.size() * 4);
                               return out;
                             })
      .def_property_readonly("colors", [](const PyMesh& p) { return vec3Array(p.mesh.colors); })
      .def_property_readonly("report_json", [](const PyMesh& p) { return p.reportJson; })
      .def("save",
           [](const PyMesh& p, const std::string& path, bool binary, bool quantize, bool compress) {
             SaveOptions s;
             s.binary = binary;
             s.quantize = quantize;
             s.compress = compress;
             py::gil_scoped_release release;
             saveMesh(p.mesh, path, s);
           },
           py::arg("path"), py::arg("binary") = true, py::arg("quantize") = false, py::arg("compress") = false)
      .def("__len__", [](const PyMesh& p) { return p.mesh.triangleCount(); });

  py::class_<PyLevelSet>(m, "LevelSet")
      .def_property_readonly("voxel_size", [](const PyLevelSet& l) { return l.levelSet.voxelSize(); })
      .def_property_readonly("active_voxels", [](const PyLevelSet& l) { return l.levelSet.activeVoxelCount(); })
      .def_property_readonly("background", [](const PyLevelSet& l) { return l.levelSet.background(); })
      .def("save", [](const PyLevelSet& l, const std::string& path) { saveLevelSet(l.levelSet, path); })
      .def("eval",
           [](const PyLevelSet& l, const py::array& pts) {
             Points p = readPoints(pts);
             std::vector<Vec3> q(p.n);
             for (size_t i = 0; i < p.n; ++i) q[i] = Vec3(p.x[i], p.y[i], p.z[i]);
             py::array_t<double> out(py::ssize_t(p.n));
             double* d = out.mutable_data();
             py::gil_scoped_release release;
             l.levelSet.sampleWS(q.data(), p.n, d);
             return out;
           })
      .def("render",
           [](const PyLevelSet& l, int width, int height, bool shadows, bool ao, std::optional<std::string> camera,
              std::optional<std::string> path) {
             RenderSettings s = renderSettings(width, height, shadows, ao, camera);
             s.tracer = render::TracerKind::Vdb;
             return renderToPython(s, path, [&](const RenderSettings& rs, RenderReport* r) { return renderLevelSet(l.levelSet, rs, r); });
           },
           py::arg("width") = 640, py::arg("height") = 360, py::arg("shadows") = false, py::arg("ao") = false,
           py::arg("camera") = py::none(), py::arg("path") = py::none())
      .def("mesh", [](const PyLevelSet& l, const py::dict& options) {
        MeshOptions o = meshOptionsFrom(options);
        auto out = std::make_unique<PyMesh>();
        prepareMemory();
        py::gil_scoped_release release;
        MeshResult r = meshLevelSet(l.levelSet, o);
        out->mesh = std::move(r.mesh);
        out->reportJson = toJson(r.report);
        return out;
      });

  m.def("merge",
        [](const std::string& folder, const std::string& output) {
          py::gil_scoped_release release;
          return toJson(mergeParts(folder, output));
        },
        py::arg("folder"), py::arg("output") = "");
  m.def("check",
        [](const std::string& a, const std::string& b, size_t samples, uint64_t seed, std::optional<double> voxelSize,
           std::optional<double> maxErrorVoxels, bool selfIntersections, const py::object& functions) {
          CheckOptions o;
          o.functions = pythonResolver(functions);
          o.samples = samples;
          o.seed = seed;
          o.voxelSize = voxelSize;
          if (maxErrorVoxels) o.maxError = Length::inVoxels(*maxErrorVoxels);
          o.selfIntersections = selfIntersections;
          CheckReport r;
          {
            py::gil_scoped_release release;
            r = sdfkit::check(a, b, o);
          }
          return toJson(r, maxErrorVoxels ? std::to_string(*maxErrorVoxels) + "vox" : std::string());
        },
        py::arg("a"), py::arg("b") = "", py::arg("samples") = 100000, py::arg("seed") = 1,
        py::arg("voxel_size") = py::none(), py::arg("max_error_voxels") = py::none(),
        py::arg("self_intersections") = true, py::arg("functions") = py::none());

  // A mesh file into a level set (OpenVDB; signs by pseudonormals or the winding number).
  m.def(
      "sample_mesh",
      [](const std::string& path, std::optional<double> voxelSize, std::optional<int> resolution, double halfWidth,
         const std::string& sign) {
        SampleOptions o;
        o.voxelSize = voxelSize;
        o.resolution = resolution;
        o.halfWidth = halfWidth;
        o.meshSign = parseMeshSign(sign);
        auto out = std::make_unique<PyLevelSet>();
        std::vector<std::string> warnings;
        {
          py::gil_scoped_release release;
          Sampled s = sampleMeshFile(path, o);
          out->levelSet = std::move(s.levelSet);
          warnings = std::move(s.report.warnings);
        }
        return py::make_tuple(std::move(out), warnings);
      },
      py::arg("path"), py::arg("voxel_size") = py::none(), py::arg("resolution") = py::none(), py::arg("half_width") = 3.0,
      py::arg("sign") = "auto");

  // A training set: (N, 7) float64 rows x, y, z, distance, gx, gy, gz (TrainingSetOptions).
  m.def(
      "training_set",
      [](const Compiled& c, size_t points, double nearSurface, double nearFraction, uint64_t seed) {
        TrainingSetOptions o;
        o.points = points;
        o.nearSurface = nearSurface;
        o.nearFraction = nearFraction;
        o.seed = seed;
        TrainingSet t;
        {
          py::gil_scoped_release release;
          t = trainingSet(c.scene, o);
        }
        py::array_t<double> out({py::ssize_t(t.pointsWS.size()), py::ssize_t(7)});
        auto a = out.mutable_unchecked<2>();
        for (size_t i = 0; i < t.pointsWS.size(); ++i) {
          const double row[7] = {t.pointsWS[i].x, t.pointsWS[i].y, t.pointsWS[i].z, t.distances[i],
                                 t.gradients[i].x, t.gradients[i].y, t.gradients[i].z};
          for (int k = 0; k < 7; ++k) a(py::ssize_t(i), k) = row[k];
        }
        return out;
      },
      py::arg("compiled"), py::arg("points"), py::arg("near_surface") = 0.0, py::arg("near_fraction") = 0.5,
      py::arg("seed") = 1);

  m.def("load_level_set", [](const std::string& path) {
    auto out = std::make_unique<PyLevelSet>();
    out->levelSet = loadLevelSet(path);
    return out;
  });
}
