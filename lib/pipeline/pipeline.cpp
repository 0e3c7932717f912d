// Scene -> level set -> mesh -> file, as library calls (pipeline.h).
#include "core/parallel.h"
#include "pipeline/pipeline.h"

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <utility>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/process.h"
#include "fields/fields.h"
#include "pipeline/mesh_steps.h"
#include "pipeline/preview.h"
#include "pipeline/resources.h"
#include "pipeline/thin_features.h"
#include "sdf/scene_write.h"
#include "validate/validate.h"

namespace sdfkit {

struct ThreadLimit::Impl {
  tbb::global_control control;
  explicit Impl(size_t n) : control(tbb::global_control::max_allowed_parallelism, n) {}
};

ThreadLimit::ThreadLimit(int threads) {
  if (threads < 0) throwOptionError("threads", "expected a number >= 0 (0 = all cores)");
  if (threads > 0) impl_ = std::make_unique<Impl>(size_t(threads));
}
ThreadLimit::~ThreadLimit() = default;

sdf::FileResolver fileResolver() { return fields::fileResolver(); }

sdf::MeshSign parseMeshSign(const std::string& name) {
  for (int i = 0; i < 3; ++i)
    if (name == sdf::kMeshSignNames[i]) return static_cast<sdf::MeshSign>(i);
  throwOptionError("sign", "expected auto, pseudonormal or winding, got \"" + name + "\"");
}

bool isMeshPath(const std::string& path) {
  for (const char* e : {".glb", ".gltf", ".obj", ".ply", ".stl", ".off"})
    if (hasExtension(path, e)) return true;
  return false;
}

Scene sceneOfMesh(const std::string& meshPath, sdf::MeshSign sign) {
  sdf::MeshFile m;
  m.path = meshPath;
  m.sign = sign;
  m.resolved = fileResolver()(sdf::NodeParams(m), meshPath);  // errors name the file ("PATH: line N: ...")
  Scene scene;
  scene.sourceName = meshPath;
  scene.root = sdf::Node(m);
  scene.root.jsonPath = "";
  for (const std::string& w : m.resolved->warnings) scene.warnings.push_back(meshPath + ": " + w);
  return scene;
}

Scene loadScene(const std::string& path) { return loadScene(path, sdf::CustomResolver{}); }
Scene loadScene(const std::string& path, const sdf::CustomResolver& resolver) {
  if (isMeshPath(path)) return sceneOfMesh(path);
  sdf::Resolvers r;
  r.custom = resolver;
  r.files = fileResolver();
  return sdf::loadSceneFile(path, r);
}
Scene parseScene(const std::string& jsonText, const std::string& sourceName) {
  return sdfkit::parseScene(jsonText, sourceName, sdf::CustomResolver{});
}
Scene parseScene(const std::string& jsonText, const std::string& sourceName, const sdf::CustomResolver& resolver) {
  sdf::Resolvers r;
  r.custom = resolver;
  r.files = fileResolver();
  return sdf::parseScene(jsonText, sourceName, r);
}

bool hasExtension(const std::string& path, const std::string& extension) {
  if (path.size() < extension.size()) return false;
  std::string tail = path.substr(path.size() - extension.size());
  for (char& c : tail) c = char(std::tolower(static_cast<unsigned char>(c)));
  return tail == extension;
}

bool isLevelSetPath(const std::string& path) { return hasExtension(path, ".vdb"); }

// ---------------------------------------------------------------------------------------------
// Sampling

Sampled sample(const Scene& scene, const eval::Program& program, const SampleOptions& options) {
  validateSampleOptions(options);
  ThreadLimit limit(options.threads);
  Stopwatch clock;
  Sampled s;
  grid::SampleOptions opt;
  try {
    opt = grid::sampleOptionsFor(program, scene.bounds, options.voxelSize, options.resolution, options.halfWidth);
    if (options.maxMemory != kNoMemoryCheck)
      detail::checkSceneJob(scene, program, options.voxelSize, options.resolution, options.halfWidth, false, false,
                            options.maxMemory);
  } catch (const Error& e) {
    throw e.inFile(scene.sourceName);  // "the scene is unbounded" names the file
  }
  opt.dense = options.dense;
  s.report.voxelSize = opt.voxelSize;
  s.report.boundsWS = opt.boundsWS;
  s.levelSet = grid::sample(program, opt, &s.report.stats);
  s.report.instructions = program.code().size();
  s.report.seconds = clock.seconds();
  s.report.warnings = scene.warnings;
  return s;
}

Sampled sampleMesh(const mesh::Mesh& mesh, const SampleOptions& options, const std::string& name) {
  validateSampleOptions(options);
  if (options.dense) throwOptionError("dense", "not supported for meshes (OpenVDB's meshToLevelSet is sparse)");
  ThreadLimit limit(options.threads);
  Stopwatch clock;
  if (mesh.triangleCount() == 0) throw Error(ErrorKind::InvalidInput, name + ": " + mesh::noTrianglesMessage(mesh) + "; expected a triangle mesh");
  const Aabb box = mesh::boundsOf(mesh);
  const double extent = maxComponent(box.max - box.min);
  if (!(extent > 0.0) || !std::isfinite(extent))
    throw Error(ErrorKind::InvalidInput, name + ": the mesh has no extent (every vertex at one point) or a non-finite vertex");
  const double h = options.voxelSize ? *options.voxelSize : extent / double(options.resolution.value_or(256));
  // Memory: OpenVDB's meshToVolume keeps a float and a primitive index per band voxel (with leaf
  // overhead ~16 bytes), the distance trees ~150 bytes per triangle.
  double area = 0.0;
  for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    const Vec3 a(mesh.positions[mesh.indices[t]]), b(mesh.positions[mesh.indices[t + 1]]), c(mesh.positions[mesh.indices[t + 2]]);
    area += 0.5 * glm::length(glm::cross(b - a, c - a));
  }
  const uint64_t maxMemory = options.maxMemory.value_or(defaultMaxMemory());
  if (maxMemory != kNoMemoryCheck) {
    const double perVoxelArea = 2.0 * options.halfWidth * area * 16.0;
    const double base = double(mesh.triangleCount()) * 150.0 + 64e6;
    ResourceEstimate e;
    e.voxelSize = h;
    e.triangles = 0;
    e.peakBytes = base + perVoxelArea / (h * h);
    if (double(maxMemory) > base) {
      e.fittingVoxelSize = std::sqrt(perVoxelArea / (double(maxMemory) - base));
      e.fittingResolution = int(std::floor(extent / e.fittingVoxelSize));
    }
    refuseAbove(e, maxMemory, name);
  }
  fields::MeshToLevelSetOptions o;
  o.voxelSize = h;
  o.halfWidth = options.halfWidth;
  o.sign = options.meshSign;
  o.name = std::filesystem::path(name).stem().string();
  fields::MeshToLevelSetReport rep;
  Sampled s;
  try {
    s.levelSet = fields::meshToLevelSet(mesh, o, &rep);
  } catch (const Error& e) {
    if (!e.option().empty()) throw;
    throw e.inFile(name);
  }
  s.report.voxelSize = h;
  s.report.boundsWS = box;
  s.report.stats.activeVoxels = rep.activeVoxels;
  s.report.stats.leafNodes = s.levelSet.leafCount();
  s.report.meshSign = rep.sign == sdf::MeshSign::Pseudonormal ? "pseudonormal" : "winding";
  for (const std::string& w : rep.warnings) s.report.warnings.push_back(name + ": " + w);
  s.report.seconds = clock.seconds();
  return s;
}

Sampled sampleMeshFile(const std::string& path, const SampleOptions& options) {
  validateSampleOptions(options);
  return sampleMesh(io::readMesh(path), options, path);
}

Sampled sample(const Scene& scene, const SampleOptions& options) {
  eval::Program program = eval::compile(scene);
  return sample(scene, program, options);
}

void saveLevelSet(const grid::LevelSet& levelSet, const std::string& path, const std::string& source) {
  if (!isLevelSetPath(path)) throw Error(ErrorKind::InvalidInput, path + ": expected an output path ending in .vdb");
  grid::writeVdb(levelSet, path, source);
}

grid::LevelSet loadLevelSet(const std::string& path) { return grid::readVdb(path); }

std::vector<LibraryVersion> libraryVersions() {
  std::vector<LibraryVersion> all;
  for (auto module : {grid::libraryVersions, validate::libraryVersions, mesh::libraryVersions, io::libraryVersions,
                      coreLibraryVersions})
    for (LibraryVersion& v : module()) all.push_back(std::move(v));
  // OpenVDB, CGAL, OpenMesh, tinygltf, TBB, GLM: TBB comes with OpenVDB (grid), after the others.
  std::stable_partition(all.begin(), all.end(), [](const LibraryVersion& v) { return v.name != "TBB" && v.name != "GLM"; });
  return all;
}

void validateSamplingOptions(std::optional<double> voxelSize, std::optional<int> resolution,
                             std::optional<double> halfWidth) {
  if (voxelSize && resolution) throwOptionError("voxel_size", "exclusive with resolution: give one of them");
  if (voxelSize && (!(*voxelSize > 0.0) || !std::isfinite(*voxelSize)))
    throwOptionError("voxel_size", "expected a positive number");
  if (resolution && (*resolution < 2 || *resolution > 16384))
    throwOptionError("resolution", "expected an integer in [2, 16384]");
  if (halfWidth && (!(*halfWidth >= 1.0) || !(*halfWidth <= 64.0)))
    throwOptionError("half_width", "expected a number of voxels in [1, 64]");
}

void validateSampleOptions(const SampleOptions& o) {
  validateSamplingOptions(o.voxelSize, o.resolution, o.halfWidth);
  if (o.threads < 0) throwOptionError("threads", "expected a number >= 0 (0 = all cores)");
  if (o.maxMemory && *o.maxMemory == 0) throwOptionError("max_memory", "expected a positive size such as 4G or 512M");
}

void validateMeshOptions(const MeshOptions& o, MeshInput input) {
  validateSamplingOptions(o.voxelSize, o.resolution, o.halfWidth);
  if (o.threads < 0) throwOptionError("threads", "expected a number >= 0 (0 = all cores)");
  if (!(o.adaptivity >= 0.0 && o.adaptivity <= 1.0)) throwOptionError("adaptivity", "expected a number in [0, 1]");
  if (o.adaptivity != 0.0 && o.method != MeshMethod::Vdb)
    throwOptionError("adaptivity", std::string("applies to method vdb only; method ") + methodName(o.method) +
                                       " does not simplify (use decimate)");
  if (o.decimate && (!(o.decimate->value >= 0.0) || !std::isfinite(o.decimate->value)))
    throwOptionError("decimate", "expected a non-negative finite length");
  if (o.weld && !o.clean) throwOptionError("weld", "merges vertices as part of cleaning; it does nothing without clean");
  if (!o.repair && o.method == MeshMethod::Vdb)
    throwOptionError("repair", "applies to methods dc and mc; method vdb's output is not repaired");
  if (o.maxMemory && *o.maxMemory == 0) throwOptionError("max_memory", "expected a positive size such as 4G or 512M");
  if (input == MeshInput::LevelSet) {
    const char* own = "does not apply to a level set input (the level set has its own voxel size and band)";
    if (o.voxelSize) throwOptionError("voxel_size", own);
    if (o.resolution) throwOptionError("resolution", own);
    if (o.halfWidth) throwOptionError("half_width", own);
    if (o.vertexColors) throwOptionError("vertex_colors", "needs a scene input (a level set carries no materials)");
  }
}

// ---------------------------------------------------------------------------------------------
// Meshing

const char* methodName(MeshMethod method) {
  switch (method) {
    case MeshMethod::DualContouring: return "dc";
    case MeshMethod::MarchingCubes: return "mc";
    case MeshMethod::Vdb: return "vdb";
  }
  return "?";
}

MeshMethod parseMeshMethod(const std::string& name) {
  if (name == "dc") return MeshMethod::DualContouring;
  if (name == "mc") return MeshMethod::MarchingCubes;
  if (name == "vdb") return MeshMethod::Vdb;
  throwOptionError("method", "expected vdb, mc or dc, got '" + name + "'");
}

namespace {

void checkMeshOptions(const MeshOptions& o) { validateMeshOptions(o, MeshInput::Any); }

}  // namespace

namespace detail {

mesh::Mesh runMesher(grid::LevelSet levelSet, const MesherInputs& in, const MeshOptions& o, MeshReport& r) {
  const eval::Program* program = in.program;
  if (o.method == MeshMethod::Vdb) {
    mesh::VdbMeshOptions mo;
    mo.adaptivity = o.adaptivity;
    mo.materials = in.materials;
    mesh::MeshStats ms;
    mesh::Mesh m = mesh::meshVdb(levelSet, program, mo, &ms);
    r.vdb = ms;
    return m;
  }
  mesh::ContourOptions co;
  co.materials = in.materials;
  co.repairIntersections = o.repair;
  co.collapseEdges = in.collapseEdges;
  if (program) co.clipBoundsWS = r.boundsWS;  // the sampled field is max(f, box)
  mesh::ContourStats cs;
  mesh::Mesh m = mesh::contourLevelSet(std::move(levelSet), program,
                                       o.method == MeshMethod::MarchingCubes ? mesh::ContourMethod::MarchingCubes
                                                                             : mesh::ContourMethod::DualContouring,
                                       co, &cs);
  if (cs.thinDetected > 0) r.warnings.push_back(detail::thinFeatureWarning(cs, r.voxelSize, in.scene));
  r.contour = std::move(cs);
  return m;
}

/// Clean, decimate, topology: the steps after any mesher.
void postProcess(mesh::Mesh& m, const eval::Program* program, const MeshOptions& o, MeshReport& r) {
  Stopwatch clock;
  if (o.clean) {
    mesh::PostStats ps;
    mesh::weldAndClean(m, o.weld, &ps);
    r.clean = ps;
  }
  if (o.decimate || o.maxTriangles > 0) {
    mesh::DecimateOptions d;
    d.maxError = o.decimate ? o.decimate->toWorld(r.voxelSize) : 0.0;
    d.maxTriangles = o.maxTriangles;
    mesh::PostStats ps;
    mesh::decimate(m, d, program, &ps);
    r.decimation = ps;
    r.decimateMaxError = d.maxError;
  }
  if (o.vertexColors && program) {
    // The blended base colour at each vertex, in batches of 256 (one workspace per batch).
    const size_t n = m.positions.size();
    m.colors.assign(n, Vec3f(0.0f));
    constexpr size_t kBatch = 256;
    sdfkit::core::parallelForIndex(size_t(0), (n + kBatch - 1) / kBatch, [&](size_t b) {
      const size_t begin = b * kBatch, count = std::min(kBatch, n - begin);
      double x[kBatch], y[kBatch], z[kBatch], d[kBatch];
      eval::MaterialSample samples[kBatch];
      for (size_t i = 0; i < count; ++i) {
        x[i] = m.positions[begin + i].x;
        y[i] = m.positions[begin + i].y;
        z[i] = m.positions[begin + i].z;
      }
      eval::Workspace ws = program->workspace();
      program->evalMaterials(x, y, z, count, d, samples, ws);
      for (size_t i = 0; i < count; ++i) m.colors[begin + i] = Vec3f(samples[i].baseColor);
    });
  }
  r.meshSeconds += clock.seconds();
  if (m.triangleCount() == 0) r.warnings.push_back(detail::kEmptySurfaceWarning);
  if (program) r.sdfEvaluations = program->evaluationCount();
  r.triangles = m.triangleCount();
  r.vertices = m.vertexCount();
  r.materials = mesh::materialRuns(m).size();
  if (o.topology) r.topology = mesh::analyzeTopology(m);
  if (o.selfIntersections || o.topology) r.selfIntersections = validate::analyzeTopology(m).selfIntersections;
}

}  // namespace detail

using detail::postProcess;
using detail::runMesher;

MeshResult meshScene(const Scene& scene, const eval::Program& program, const MeshOptions& o) {
  checkMeshOptions(o);
  ThreadLimit limit(o.threads);
  MeshResult out;
  MeshReport& r = out.report;
  r.method = o.method;
  r.warnings = scene.warnings;
  SampleOptions so;
  so.voxelSize = o.voxelSize;
  so.resolution = o.resolution;
  so.halfWidth = o.halfWidth.value_or(o.method == MeshMethod::Vdb ? 3.0 : 1.0);
  try {
    // The whole job's estimate before the grid is allocated (it covers the sampling).
    detail::checkSceneJob(scene, program, so.voxelSize, so.resolution, so.halfWidth, true, o.method == MeshMethod::Vdb,
                          o.maxMemory);
  } catch (const Error& e) {
    throw e.inFile(scene.sourceName);
  }
  so.maxMemory = kNoMemoryCheck;
  Sampled s = sample(scene, program, so);
  r.sampleSeconds = s.report.seconds;
  r.voxelSize = s.report.voxelSize;
  r.activeVoxels = s.report.stats.activeVoxels;
  r.leafNodes = s.report.stats.leafNodes;
  r.boundsWS = s.report.boundsWS;
  Stopwatch clock;
  detail::MesherInputs in;
  in.program = &program;
  in.materials = scene.materials;
  in.scene = &scene;
  out.mesh = runMesher(std::move(s.levelSet), in, o, r);
  r.meshSeconds = clock.seconds();
  postProcess(out.mesh, &program, o, r);
  return out;
}

MeshResult meshScene(const Scene& scene, const MeshOptions& o) {
  checkMeshOptions(o);
  eval::Program program = eval::compile(scene);
  return meshScene(scene, program, o);
}

MeshResult meshLevelSet(grid::LevelSet levelSet, const MeshOptions& o) {
  checkMeshOptions(o);
  ThreadLimit limit(o.threads);
  MeshResult out;
  MeshReport& r = out.report;
  r.method = o.method;
  r.voxelSize = levelSet.voxelSize();
  r.activeVoxels = levelSet.activeVoxelCount();
  r.leafNodes = levelSet.leafCount();
  refuseAbove(estimateMesh(levelSet, o), o.maxMemory.value_or(defaultMaxMemory()), "the level set");
  Stopwatch clock;
  out.mesh = runMesher(std::move(levelSet), detail::MesherInputs{}, o, r);
  r.meshSeconds = clock.seconds();
  postProcess(out.mesh, nullptr, o, r);
  return out;
}

MeshResult meshFile(const std::string& inputPath, const MeshOptions& o) {
  checkMeshOptions(o);
  if (isLevelSetPath(inputPath)) {
    validateMeshOptions(o, MeshInput::LevelSet);
    Stopwatch clock;
    grid::LevelSet ls = grid::readVdb(inputPath);
    refuseAbove(estimateMesh(ls, o), o.maxMemory.value_or(defaultMaxMemory()), inputPath);
    const double tRead = clock.seconds();
    MeshResult m = meshLevelSet(std::move(ls), o);
    m.report.sampleSeconds = tRead;
    return m;
  }
  return meshScene(loadScene(inputPath), o);
}

void validateSaveOptions(const SaveOptions& options, const std::string& path) {
  const io::MeshFormat f = io::meshFormatFromPath(path);
  const bool gltf = f == io::MeshFormat::Glb || f == io::MeshFormat::Gltf;
  if (options.quantize && !gltf)
    throwOptionError("quantize", std::string("applies to .glb and .gltf outputs only, not to ") + io::formatName(f));
  if (options.compress && !gltf)
    throwOptionError("compress", std::string("applies to .glb and .gltf outputs only, not to ") + io::formatName(f));
}

void saveMesh(const mesh::Mesh& m, const std::string& path, const SaveOptions& options) {
  validateSaveOptions(options, path);
  io::WriteOptions wo;
  wo.binary = options.binary;
  wo.quantize = options.quantize;
  wo.compress = options.compress;
  wo.vertexColors = !m.colors.empty() && m.colors.size() == m.positions.size();
  io::writeMesh(m, path, wo);
}

ConvertReport convert(const std::string& inputPath, const std::string& outputPath, const MeshOptions& options,
                      const SaveOptions& save) {
  Stopwatch total;
  ConvertReport r;
  r.output = outputPath;
  validateMeshOptions(options, isLevelSetPath(inputPath) ? MeshInput::LevelSet : MeshInput::Scene);  // before any work
  r.format = io::meshFormatFromPath(outputPath);
  validateSaveOptions(save, outputPath);
  checkWritableTarget(outputPath);
  if (!save.preview.empty()) {
    const std::string ext = std::filesystem::path(save.preview).extension().string();
    if (ext != ".html" && ext != ".htm") throwOptionError("preview", "expected a path ending in .html, got " + save.preview);
    if (std::filesystem::absolute(save.preview).lexically_normal() == std::filesystem::absolute(outputPath).lexically_normal())
      throwOptionError("preview", "is the mesh output itself");
    if (!previewAvailable()) writePreview({}, "{}", "", save.preview);  // throws: not built in
    checkWritableTarget(save.preview);
  }
  MeshResult m = meshFile(inputPath, options);
  Stopwatch clock;
  saveMesh(m.mesh, outputPath, save);
  r.writeSeconds = clock.seconds();
  r.mesh = std::move(m.report);
  r.totalSeconds = total.seconds();
  r.peakRssMb = peakRssMb();
  if (!save.preview.empty())
    writePreview(m.mesh, toJson(r), std::filesystem::path(inputPath).filename().string(), save.preview);
  return r;
}

// ---------------------------------------------------------------------------------------------

SceneInfo describe(const Scene& scene) {
  eval::Program program = eval::compile(scene);
  SceneInfo info;
  info.nodes = sdf::countNodes(scene.root);
  const Aabb& nb = program.bounds();
  auto boxOrNull = [](const Aabb& b) { return b.finite() && !b.empty() ? std::optional<Aabb>(b) : std::nullopt; };
  info.nodeBoundsWS = boxOrNull(nb);
  info.empty = nb.empty();
  info.boundsWS = boxOrNull(scene.bounds ? *scene.bounds : nb);
  info.boundsFromScene = scene.bounds.has_value();
  info.lipschitz = program.lipschitz();
  info.exact = program.exact();
  info.instructions = program.code().size();
  info.pointRegisters = program.pointRegisters();
  info.valueRegisters = program.valueRegisters();
  info.materials = scene.materials;
  info.warnings = scene.warnings;
  std::vector<const sdf::Node*> stack{&scene.root};
  while (!stack.empty()) {
    const sdf::Node* n = stack.back();
    stack.pop_back();
    std::shared_ptr<const sdf::FileField> f;
    if (const auto* m = n->tryAs<sdf::MeshFile>()) f = m->resolved;
    if (const auto* g = n->tryAs<sdf::GridFile>()) f = g->resolved;
    if (f) info.files.push_back((n->jsonPath.empty() ? std::string("/") : n->jsonPath) + ": " + f->description);
    for (auto it = n->children.rbegin(); it != n->children.rend(); ++it) stack.push_back(&*it);
  }
  return info;
}

}  // namespace sdfkit
