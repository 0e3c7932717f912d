#include "commands.h"

#include <tbb/global_control.h>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/process.h"
#include "eval/program.h"
#include "grid/level_set.h"
#include "io/mesh_file.h"
#include "mesh/contour.h"
#include "mesh/postprocess.h"
#include "mesh/vdb_mesher.h"
#include "sdf/scene.h"

namespace sdfkit::app {

using Json = nlohmann::ordered_json;

namespace {

std::unique_ptr<tbb::global_control> limitThreads(int threads) {
  if (threads < 0) throw Error(ErrorKind::InvalidInput, "--threads: expected a number >= 0 (0 = all cores)");
  if (threads == 0) return nullptr;
  return std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, size_t(threads));
}

bool endsWith(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  std::string tail = s.substr(s.size() - suffix.size());
  for (char& c : tail) c = char(std::tolower(static_cast<unsigned char>(c)));
  return tail == suffix;
}

Json boxJson(const Aabb& b) {
  return Json{{"min", {b.min.x, b.min.y, b.min.z}}, {"max", {b.max.x, b.max.y, b.max.z}}};
}

std::string withCommas(uint64_t v) {
  std::string s = std::to_string(v);
  for (int i = int(s.size()) - 3; i > 0; i -= 3) s.insert(size_t(i), ",");
  return s;
}

struct Sampled {
  grid::LevelSet levelSet;
  grid::SampleStats stats;
  double voxelSize = 0;
  Aabb bounds;
};

Sampled sampleScene(const sdf::Scene& scene, const eval::Program& program, const ResolutionArgs& res, bool dense,
                    double defaultHalfWidth = 3.0) {
  Sampled s;
  grid::SampleOptions opt = grid::sampleOptionsFor(program, scene.bounds, res.voxelSize, res.resolution,
                                                   res.halfWidthOr(defaultHalfWidth));
  opt.dense = dense;
  s.voxelSize = opt.voxelSize;
  s.bounds = opt.boundsWS;
  s.levelSet = grid::sample(program, opt, &s.stats);
  return s;
}

}  // namespace

double parseLength(const std::string& text, double voxelSize, const std::string& option) {
  std::string num = text;
  double scale = 1.0;
  if (num.size() > 3 && num.compare(num.size() - 3, 3, "vox") == 0) {
    num = num.substr(0, num.size() - 3);
    scale = voxelSize;
  }
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(num, &used);
  } catch (...) {
    used = 0;
  }
  if (used != num.size() || num.empty() || !(v >= 0.0) || !std::isfinite(v))
    throw Error(ErrorKind::InvalidInput, option + ": expected a length such as 0.01 (world units) or 0.5vox (voxels), got '" + text + "'");
  return v * scale;
}

int runMesh(const MeshArgs& a) {
  Stopwatch total;
  auto threads = limitThreads(a.threads);
  io::MeshFormat format = io::meshFormatFromPath(a.output);  // fail before any work
  checkWritableTarget(a.output);

  if (a.method != "vdb" && a.method != "mc" && a.method != "dc")
    throw Error(ErrorKind::InvalidInput, "--method: expected vdb, mc or dc, got '" + a.method + "'");
  Json bounds = nullptr, meshDetail = nullptr, thin = nullptr, post = Json::object();
  mesh::Mesh mesh;
  std::optional<eval::Program> program;  // absent for .vdb inputs
  // Runs the chosen mesher on a level set (program may be null for .vdb inputs).
  auto runMesher = [&](grid::LevelSet ls, const eval::Program* program, const std::vector<Material>& materials) {
    if (a.method == "vdb") {
      mesh::VdbMeshOptions mo;
      mo.adaptivity = a.adaptivity;
      mo.materials = materials;
      mesh::MeshStats ms;
      mesh::Mesh m = mesh::meshLevelSet(ls, program, mo, &ms);
      meshDetail = Json{{"extract", ms.extractSeconds}, {"attributes", ms.attributeSeconds}, {"sort", ms.sortSeconds}};
      return m;
    }
    mesh::ContourOptions co;
    co.materials = materials;
    mesh::ContourStats cs;
    mesh::Mesh m = mesh::contourLevelSet(std::move(ls), program, a.method == "mc" ? mesh::ContourMethod::MarchingCubes
                                                                       : mesh::ContourMethod::DualContouring, co, &cs);
    meshDetail = Json{{"cells", cs.cells}, {"crossings", cs.crossings}, {"loops", cs.loops},
                                 {"ambiguous_faces", cs.ambiguousFaces}, {"split_loops", cs.splitLoops},
                                 {"unresolved_edges", cs.unresolvedEdges}};
    Json phases = Json::object();
    for (const auto& [name, sec] : cs.phaseSeconds) phases[name] = sec;
    meshDetail["seconds"] = phases;
    thin = Json{{"possible", cs.thinPossible}, {"detected", cs.thinDetected}};
    if (cs.thinDetected > 0)
      std::cerr << "sdfkit: warning: " << cs.thinDetected
                << " cell edges have a sign change between their samples that the grid missed (features thinner "
                   "than a voxel); try a finer --voxel-size (e.g. half the current one)\n";
    return m;
  };
  double tSample = 0, tMesh = 0, tWrite = 0;
  uint64_t evaluations = 0, activeVoxels = 0, leaves = 0;
  double voxelSize = 0;
  Stopwatch clock;
  if (endsWith(a.input, ".vdb")) {
    grid::LevelSet ls = grid::readVdb(a.input);
    tSample = clock.seconds();
    voxelSize = ls.voxelSize();
    activeVoxels = ls.activeVoxelCount();
    leaves = ls.leafCount();
    clock.reset();
    mesh = runMesher(std::move(ls), nullptr, {});
    tMesh = clock.seconds();
  } else {
    sdf::Scene scene = sdf::loadSceneFile(a.input);
    program.emplace(eval::compile(scene));
    // dc and mc read the signs of all voxels but the values only at the ends of sign-changing
    // edges (|d| <= L h there), so a band of one voxel is all they need; vdb keeps OpenVDB's 3.
    Sampled s = sampleScene(scene, *program, a.res, false, a.method == "vdb" ? 3.0 : 1.0);
    tSample = clock.seconds();
    voxelSize = s.voxelSize;
    activeVoxels = s.stats.activeVoxels;
    leaves = s.stats.leafNodes;
    clock.reset();
    mesh = runMesher(std::move(s.levelSet), &*program, scene.materials);
    tMesh = clock.seconds();
    bounds = boxJson(s.bounds);
  }
  // Post-processing: clean, then decimate.
  clock.reset();
  if (a.clean) {
    mesh::PostStats ps;
    mesh::weldAndClean(mesh, a.weld, &ps);
    post["welded_vertices"] = ps.weldedVertices;
    post["degenerate_removed"] = ps.degenerateRemoved;
  }
  if (!a.decimate.empty() || a.maxTriangles > 0) {
    mesh::DecimateOptions d;
    d.maxError = a.decimate.empty() ? 0.0 : parseLength(a.decimate, voxelSize, "--decimate");
    d.maxTriangles = a.maxTriangles;
    mesh::PostStats ps;
    mesh::decimate(mesh, d, program ? &*program : nullptr, &ps);
    post["decimated_from"] = ps.trianglesBefore;
    post["decimate_seconds"] = ps.seconds;
    post["max_error"] = d.maxError;
  }
  tMesh += clock.seconds();
  if (mesh.triangleCount() == 0)
    std::cerr << "sdfkit: warning: the surface is empty inside the bounds; writing an empty mesh\n";
  if (program) evaluations = program->evaluationCount();
  clock.reset();
  io::WriteOptions wo;
  wo.binary = !a.asciiOutput;
  io::writeMesh(mesh, a.output, wo);
  tWrite = clock.seconds();

  Json report{{"output", a.output},
              {"format", io::formatName(format)},
              {"method", a.method},
              {"triangles", mesh.triangleCount()},
              {"vertices", mesh.vertexCount()},
              {"active_voxels", activeVoxels},
              {"leaf_nodes", leaves},
              {"sdf_evaluations", evaluations},
              {"voxel_size", voxelSize},
              {"materials", mesh::materialRuns(mesh).size()},
              {"bounds", bounds},
              {"mesh_detail", meshDetail},
              {"thin_features", thin},
                {"post", post}};
  if (a.topology) {
    mesh::Topology t = mesh::analyzeTopology(mesh);
    report["topology"] = Json{{"closed", t.closed()},
                              {"manifold", t.manifold()},
                              {"oriented", t.oriented()},
                              {"boundary_edges", t.boundaryEdges},
                              {"non_manifold_edges", t.nonManifoldEdges},
                              {"non_manifold_vertices", t.nonManifoldVertices},
                              {"components", t.components},
                              {"euler", t.euler},
                              {"volume", t.signedVolume},
                              {"area", t.area}};
  }
  double seconds = total.seconds();
  report["seconds"] = Json{{"sample", tSample}, {"mesh", tMesh}, {"write", tWrite}, {"total", seconds}};
  report["triangles_per_s"] = tMesh > 0 ? double(mesh.triangleCount()) / tMesh : 0.0;  // of the mesh stage
  report["peak_rss_mb"] = peakRssMb();
  if (a.json) {
    std::cout << report.dump(2) << "\n";
  } else {
    std::printf("wrote %s: %s triangles, %s vertices, %s active voxels (voxel %.6g), %.3f s (sample %.3f, mesh %.3f, write %.3f), peak %.0f MB\n",
                a.output.c_str(), withCommas(mesh.triangleCount()).c_str(), withCommas(mesh.vertexCount()).c_str(),
                withCommas(activeVoxels).c_str(), voxelSize, seconds, tSample, tMesh, tWrite, peakRssMb());
    if (a.topology) {
      const Json& t = report["topology"];
      std::printf("topology: closed=%s manifold=%s oriented=%s components=%d euler=%lld volume=%.6g area=%.6g\n",
                  t["closed"].get<bool>() ? "yes" : "no", t["manifold"].get<bool>() ? "yes" : "no",
                  t["oriented"].get<bool>() ? "yes" : "no", t["components"].get<int>(), t["euler"].get<long long>(),
                  t["volume"].get<double>(), t["area"].get<double>());
    }
  }
  return 0;
}

int runSample(const SampleArgs& a) {
  Stopwatch total;
  auto threads = limitThreads(a.threads);
  if (!endsWith(a.output, ".vdb"))
    throw Error(ErrorKind::InvalidInput, a.output + ": expected an output path ending in .vdb");
  checkWritableTarget(a.output);
  sdf::Scene scene = sdf::loadSceneFile(a.input);
  eval::Program program = eval::compile(scene);
  Sampled s = sampleScene(scene, program, a.res, a.dense);
  Stopwatch clock;
  grid::writeVdb(s.levelSet, a.output);
  double tWrite = clock.seconds();
  Json report{{"output", a.output},
              {"active_voxels", s.stats.activeVoxels},
              {"leaf_nodes", s.stats.leafNodes},
              {"leaves_evaluated", s.stats.leavesEvaluated},
              {"inside_tiles", s.stats.insideTiles},
              {"sdf_evaluations", s.stats.sdfEvaluations},
              {"dense_voxels", s.stats.denseVoxels},
              {"mean_instructions_per_leaf", s.stats.meanInstructionsPerLeaf},
              {"instructions", program.code().size()},
              {"voxel_size", s.voxelSize},
              {"background", s.levelSet.background()},
              {"bounds", boxJson(s.bounds)},
              {"grid_memory_mb", double(s.levelSet.memoryBytes()) / (1024.0 * 1024.0)},
              {"seconds", Json{{"sample", s.stats.seconds}, {"write", tWrite}, {"total", total.seconds()}}},
              {"peak_rss_mb", peakRssMb()}};
  if (a.json) std::cout << report.dump(2) << "\n";
  else
    std::printf("wrote %s: %s active voxels in %s leaves (voxel %.6g), %s SDF evaluations (%.2f%% of dense), %.3f s, peak %.0f MB\n",
                a.output.c_str(), withCommas(s.stats.activeVoxels).c_str(), withCommas(s.stats.leafNodes).c_str(),
                s.voxelSize, withCommas(s.stats.sdfEvaluations).c_str(),
                100.0 * double(s.stats.sdfEvaluations) / double(std::max<uint64_t>(1, s.stats.denseVoxels)),
                total.seconds(), peakRssMb());
  return 0;
}

int runInfo(const InfoArgs& a) {
  sdf::Scene scene = sdf::loadSceneFile(a.input);
  eval::Program program = eval::compile(scene);
  Json mats = Json::array();
  for (const Material& m : scene.materials)
    mats.push_back(Json{{"name", m.name},
                        {"base_color", {m.baseColor.x, m.baseColor.y, m.baseColor.z}},
                        {"metallic", m.metallic},
                        {"roughness", m.roughness}});
  const Aabb& nb = program.bounds();
  auto boxOrNull = [](const Aabb& b) { return b.finite() && !b.empty() ? boxJson(b) : Json(nullptr); };
  Json report{{"nodes", sdf::countNodes(scene.root)},
              {"bounds", boxOrNull(scene.bounds ? *scene.bounds : nb)},
              {"node_bounds", boxOrNull(nb)},
              {"lipschitz", program.lipschitz()},
              {"exact", program.exact()},
              {"instructions", program.code().size()},
              {"registers", Json{{"point", program.pointRegisters()}, {"value", program.valueRegisters()}}},
              {"materials", mats}};
  if (a.json) {
    std::cout << report.dump(2) << "\n";
    return 0;
  }
  std::printf("%s: %zu nodes, %zu instructions, Lipschitz bound %g (%s)\n", a.input.c_str(), sdf::countNodes(scene.root),
              program.code().size(), program.lipschitz(), program.exact() ? "exact distance" : "distance bound");
  if (!report["bounds"].is_null()) {
    const Json& b = report["bounds"];
    std::printf("bounds: [%g, %g, %g] .. [%g, %g, %g]%s\n", b["min"][0].get<double>(), b["min"][1].get<double>(),
                b["min"][2].get<double>(), b["max"][0].get<double>(), b["max"][1].get<double>(), b["max"][2].get<double>(),
                scene.bounds ? " (from the scene file)" : " (from the nodes)");
  } else {
    std::printf("bounds: unbounded (add \"bounds\" to the scene to mesh it)\n");
  }
  std::printf("materials:");
  for (const Material& m : scene.materials) std::printf(" %s", m.name.c_str());
  std::printf("\n");
  return 0;
}

}  // namespace sdfkit::app
