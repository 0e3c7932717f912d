// Scene -> level set -> mesh -> file, as library calls (pipeline.h).
#include "pipeline/pipeline.h"

#include <tbb/global_control.h>

#include <algorithm>
#include <cctype>
#include <utility>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/process.h"
#include "pipeline/resources.h"
#include "validate/validate.h"

namespace sdfkit {

namespace detail {
void checkSceneJob(const Scene& scene, const eval::Program& program, std::optional<double> voxelSize,
                   std::optional<int> resolution, double halfWidth, bool mesh, bool vdbMesher,
                   std::optional<uint64_t> maxMemory);  // resources.cpp
}  // namespace detail

struct ThreadLimit::Impl {
  tbb::global_control control;
  explicit Impl(size_t n) : control(tbb::global_control::max_allowed_parallelism, n) {}
};

ThreadLimit::ThreadLimit(int threads) {
  if (threads < 0) throwOptionError("threads", "expected a number >= 0 (0 = all cores)");
  if (threads > 0) impl_ = std::make_unique<Impl>(size_t(threads));
}
ThreadLimit::~ThreadLimit() = default;

Scene loadScene(const std::string& path) { return sdf::loadSceneFile(path); }
Scene parseScene(const std::string& jsonText, const std::string& sourceName) {
  return sdf::parseScene(jsonText, sourceName);
}
Scene parseScene(const std::string& jsonText, const std::string& sourceName, const sdf::CustomResolver& resolver) {
  return sdf::parseScene(jsonText, sourceName, resolver);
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
  return s;
}

Sampled sample(const Scene& scene, const SampleOptions& options) {
  eval::Program program = eval::compile(scene);
  return sample(scene, program, options);
}

void saveLevelSet(const grid::LevelSet& levelSet, const std::string& path) {
  if (!isLevelSetPath(path)) throw Error(ErrorKind::InvalidInput, path + ": expected an output path ending in .vdb");
  grid::writeVdb(levelSet, path);
}

grid::LevelSet loadLevelSet(const std::string& path) { return grid::readVdb(path); }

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
  if (o.maxMemory && *o.maxMemory == 0) throwOptionError("max_memory", "expected a positive size such as 4G or 512M");
  if (input == MeshInput::LevelSet) {
    const char* own = "does not apply to a level set input (the level set has its own voxel size and band)";
    if (o.voxelSize) throwOptionError("voxel_size", own);
    if (o.resolution) throwOptionError("resolution", own);
    if (o.halfWidth) throwOptionError("half_width", own);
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

/// Runs the chosen mesher; fills the mesher's part of the report.
mesh::Mesh runMesher(grid::LevelSet levelSet, const eval::Program* program, const std::vector<Material>& materials,
                     const MeshOptions& o, MeshReport& r) {
  if (o.method == MeshMethod::Vdb) {
    mesh::VdbMeshOptions mo;
    mo.adaptivity = o.adaptivity;
    mo.materials = materials;
    mesh::MeshStats ms;
    mesh::Mesh m = mesh::meshVdb(levelSet, program, mo, &ms);
    r.vdb = ms;
    return m;
  }
  mesh::ContourOptions co;
  co.materials = materials;
  if (program) co.clipBoundsWS = r.boundsWS;  // the sampled field is max(f, box)
  mesh::ContourStats cs;
  mesh::Mesh m = mesh::contourLevelSet(std::move(levelSet), program,
                                       o.method == MeshMethod::MarchingCubes ? mesh::ContourMethod::MarchingCubes
                                                                             : mesh::ContourMethod::DualContouring,
                                       co, &cs);
  if (cs.thinDetected > 0)
    r.warnings.push_back(std::to_string(cs.thinDetected) +
                         " cell edges have a sign change between their samples that the grid missed (features thinner "
                         "than a voxel); try a finer voxel size (e.g. half the current one)");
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
  r.meshSeconds += clock.seconds();
  if (m.triangleCount() == 0) r.warnings.push_back("the surface is empty inside the bounds; writing an empty mesh");
  if (program) r.sdfEvaluations = program->evaluationCount();
  r.triangles = m.triangleCount();
  r.vertices = m.vertexCount();
  r.materials = mesh::materialRuns(m).size();
  if (o.topology) r.topology = mesh::analyzeTopology(m);
  if (o.selfIntersections || o.topology) r.selfIntersections = validate::analyzeTopology(m).selfIntersections;
}

}  // namespace

MeshResult meshScene(const Scene& scene, const eval::Program& program, const MeshOptions& o) {
  checkMeshOptions(o);
  ThreadLimit limit(o.threads);
  MeshResult out;
  MeshReport& r = out.report;
  r.method = o.method;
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
  out.mesh = runMesher(std::move(s.levelSet), &program, scene.materials, o, r);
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
  out.mesh = runMesher(std::move(levelSet), nullptr, {}, o, r);
  r.meshSeconds = clock.seconds();
  postProcess(out.mesh, nullptr, o, r);
  return out;
}

MeshResult meshFile(const std::string& inputPath, const MeshOptions& o) {
  checkMeshOptions(o);
  for (const char* ext : {".glb", ".gltf", ".obj", ".ply", ".stl", ".off"})
    if (hasExtension(inputPath, ext))
      throw Error(ErrorKind::InvalidInput, inputPath + ": this is a mesh; expected a scene (.json) or a level set (.vdb) to mesh");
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

void saveMesh(const mesh::Mesh& m, const std::string& path, const SaveOptions& options) {
  io::WriteOptions wo;
  wo.binary = options.binary;
  io::writeMesh(m, path, wo);
}

ConvertReport convert(const std::string& inputPath, const std::string& outputPath, const MeshOptions& options,
                      const SaveOptions& save) {
  Stopwatch total;
  ConvertReport r;
  r.output = outputPath;
  validateMeshOptions(options, isLevelSetPath(inputPath) ? MeshInput::LevelSet : MeshInput::Scene);  // before any work
  r.format = io::meshFormatFromPath(outputPath);
  checkWritableTarget(outputPath);
  MeshResult m = meshFile(inputPath, options);
  Stopwatch clock;
  saveMesh(m.mesh, outputPath, save);
  r.writeSeconds = clock.seconds();
  r.mesh = std::move(m.report);
  r.totalSeconds = total.seconds();
  r.peakRssMb = peakRssMb();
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
  info.boundsWS = boxOrNull(scene.bounds ? *scene.bounds : nb);
  info.boundsFromScene = scene.bounds.has_value();
  info.lipschitz = program.lipschitz();
  info.exact = program.exact();
  info.instructions = program.code().size();
  info.pointRegisters = program.pointRegisters();
  info.valueRegisters = program.valueRegisters();
  info.materials = scene.materials;
  return info;
}

}  // namespace sdfkit
