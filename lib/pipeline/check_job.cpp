// Validation as one library call (check_job.h).
#include "pipeline/check_job.h"
#include "core/progress.h"

#include <cctype>
#include <cmath>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/math.h"
#include "core/process.h"

namespace sdfkit {

const char* CheckInput::kindName() const {
  switch (kind) {
    case Kind::Scene: return "scene";
    case Kind::LevelSet: return "level_set";
    case Kind::Mesh: return "mesh";
  }
  return "?";
}

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

/// True when some triangle has non-zero area (the area formula of the surface sampling).
bool hasArea(const mesh::Mesh& m) {
  for (size_t t = 0; t < m.triangleCount(); ++t) {
    const Vec3 a(m.positions[m.indices[t * 3]]), b(m.positions[m.indices[t * 3 + 1]]),
        c(m.positions[m.indices[t * 3 + 2]]);
    if (glm::length(glm::cross(b - a, c - a)) > 0.0) return true;
  }
  return false;
}

/// One input, loaded. Not movable: the Field points into it.
struct Loaded {
  CheckInput info;
  sdf::Scene scene;
  std::unique_ptr<eval::Program> program;
  grid::LevelSet levelSet;
  mesh::Mesh mesh;
  std::optional<validate::Field> field;
  Loaded() = default;
  Loaded(const Loaded&) = delete;
  Loaded& operator=(const Loaded&) = delete;
  bool isMesh() const { return info.kind == CheckInput::Kind::Mesh; }
};

std::unique_ptr<Loaded> load(const std::string& path, const sdf::CustomResolver& functions) {
  auto in = std::make_unique<Loaded>();
  CheckInput& i = in->info;
  i.path = path;
  const std::string ext = lower(std::filesystem::path(path).extension().string());
  if (ext == ".json") {
    i.kind = CheckInput::Kind::Scene;
    in->scene = loadScene(path, functions);
    in->program = std::make_unique<eval::Program>(eval::compile(in->scene));
    try {
      in->field = validate::Field::fromProgram(*in->program, in->scene.bounds);
    } catch (const Error& e) {
      throw e.inFile(path);
    }
    i.exact = in->program->exact();
    i.lipschitz = in->program->lipschitz();
    i.clippedToBounds = in->scene.bounds.has_value();
  } else if (ext == ".vdb") {
    i.kind = CheckInput::Kind::LevelSet;
    in->levelSet = grid::readVdb(path);
    in->field = validate::Field::fromLevelSet(in->levelSet);
    i.voxelSize = in->levelSet.voxelSize();
    i.background = in->levelSet.background();
    i.activeVoxels = in->levelSet.activeVoxelCount();
  } else if (ext == ".glb" || ext == ".gltf" || ext == ".obj" || ext == ".ply" || ext == ".stl" || ext == ".off") {
    i.kind = CheckInput::Kind::Mesh;
    in->mesh = io::readMesh(path);
    if (in->mesh.triangleCount() == 0)
      throw Error(ErrorKind::InvalidInput, path + ": " + mesh::noTrianglesMessage(in->mesh) + "; expected a triangle mesh to measure");
    // Nothing to measure is never reported as 0 (docs/validation.md, exit codes): a mesh whose
    // triangles all have zero area is refused here, for a topology report as for a comparison.
    if (!hasArea(in->mesh))
      throw Error(ErrorKind::InvalidInput,
                  path + ": the mesh has no triangle of non-zero area; expected a surface to measure");
    i.triangles = in->mesh.triangleCount();
    i.vertices = in->mesh.vertexCount();
  } else {
    throw Error(ErrorKind::InvalidInput, path + ": unknown input extension '" + ext +
                                             "'; expected a scene (.json), a level set (.vdb) or a mesh "
                                             "(.glb, .gltf, .obj, .ply, .stl, .off)");
  }
  return in;
}

double toWorld(const Length& l, const std::optional<double>& voxel, const std::string& option) {
  if (!l.voxels) return l.value;
  if (!voxel)
    throwOptionError(option, "a length in voxels needs a voxel size: give a voxel_size or a resolution, "
                             "or compare against a level set (.vdb)");
  return l.value * *voxel;
}

void checkOptions(const CheckOptions& o, bool twoInputs) {
  if (o.samples < 1 || o.samples > 100000000) throwOptionError("samples", "expected a number of points in [1, 100000000]");
  if (o.voxelSize && !(*o.voxelSize > 0.0 && std::isfinite(*o.voxelSize)))
    throwOptionError("voxel_size", "expected a positive number");
  for (const auto& [name, len] : {std::pair<const char*, const std::optional<Length>*>{"band", &o.band},
                                  {"max_error", &o.maxError}})
    if (*len && (!((*len)->value >= 0.0) || !std::isfinite((*len)->value)))
      throwOptionError(name, "expected a non-negative finite length");
  if (o.band && !(o.band->value > 0.0)) throwOptionError("band", "expected a positive length");
  if (!twoInputs && o.maxError) throwOptionError("max_error", "needs two inputs to compare");
}

/// voxel_size, else resolution over a scene's sampling bounds, else a level set's voxel.
void chooseVoxel(const CheckOptions& o, const Loaded& a, const Loaded* b, CheckReport& r) {
  if (o.voxelSize) {
    r.voxelSize = o.voxelSize;
    r.voxelSource = "option";
  } else if (o.resolution) {
    const Loaded* scene = a.info.kind == CheckInput::Kind::Scene ? &a
                          : (b && b->info.kind == CheckInput::Kind::Scene ? b : nullptr);
    if (!scene) throwOptionError("resolution", "needs a scene (.json) input to derive the voxel size from");
    double h = 0.0;
    grid::samplingBounds(*scene->program, scene->scene.bounds, std::nullopt, o.resolution, 3.0, &h);
    r.voxelSize = h;
    r.voxelSource = "resolution";
  } else {
    for (const Loaded* in : {&a, b})
      if (!r.voxelSize && in && in->info.kind == CheckInput::Kind::LevelSet) {
        r.voxelSize = in->levelSet.voxelSize();
        r.voxelSource = "level_set";
      }
  }
}

validate::Comparison compareInputs(const Loaded& a, const Loaded& b, const CheckOptions& o, CheckReport& r) {
  validate::CompareOptions co;
  co.samples = o.samples;
  co.seed = o.seed;
  co.voxelSize = r.voxelSize;
  if (o.band) co.bandWS = toWorld(*o.band, r.voxelSize, "band");
  try {
    if (a.isMesh() && b.isMesh()) return validate::compare(a.mesh, b.mesh, co);
    if (a.isMesh()) return validate::compare(a.mesh, *b.field, co);
    if (b.isMesh()) return validate::compare(*a.field, b.mesh, co);
    return validate::compare(*a.field, *b.field, co);
  } catch (const Error& e) {
    if (e.kind() == ErrorKind::Internal) throw;
    throw Error(e.kind(), a.info.path + " vs " + b.info.path + ": " + e.what());
  }
}

}  // namespace

namespace {
// Shares of the "checking" bar, from csg and showcase meshed at 256 and checked on the 2-core
// machine (load 2-4 %, a mesh's counts 13-23 %, its self-intersection test 35-70 %, the distances
// of a pair 50 %): the estimate is rough while one of the long steps runs.
constexpr uint64_t kLoadShare = 3, kCountsShare = 8, kSelfIntersectionsShare = 24, kDistancesShare = 35;
}  // namespace

CheckReport check(const std::string& pathA, const std::string& pathB, const CheckOptions& o) {
  // The total is known once the inputs are: assume meshes until they are loaded (a field's
  // topology shares are then added at once).
  const uint64_t perMesh = kCountsShare + (o.selfIntersections ? kSelfIntersectionsShare : 0);
  ProgressStage progress("checking", kLoadShare + (pathB.empty() ? perMesh : 2 * perMesh + kDistancesShare));
  Stopwatch total;
  ThreadLimit limit(o.threads);
  checkOptions(o, !pathB.empty());
  CheckReport r;
  r.options = o;
  Stopwatch clock;
  std::unique_ptr<Loaded> a = load(pathA, o.functions);
  std::unique_ptr<Loaded> b = pathB.empty() ? nullptr : load(pathB, o.functions);
  r.loadSeconds = clock.seconds();
  if (!b && !a->isMesh())
    throw Error(ErrorKind::InvalidInput, pathA + ": a single input must be a mesh (for its topology report); "
                                                 "give a second input to compare a " + std::string(a->info.kindName()) +
                                                 " with");
  r.a = a->info;
  if (b) r.b = b->info;
  chooseVoxel(o, *a, b.get(), r);

  progress.add(kLoadShare);
  clock.reset();
  validate::TopologyOptions topt;
  topt.selfIntersections = o.selfIntersections;
  topt.progressCounts = kCountsShare;
  topt.progressSelfIntersections = perMesh - kCountsShare;
  for (const Loaded* in : {a.get(), b.get()}) {
    if (!in) continue;
    if (in->isMesh()) (in == a.get() ? r.topologyA : r.topologyB) = validate::analyzeTopology(in->mesh, topt);
    else progress.add(perMesh);
  }
  r.topologySeconds = clock.seconds();

  clock.reset();
  if (b) {
    r.comparison = compareInputs(*a, *b, o, r);
    if (!r.voxelSize) r.voxelSize = r.comparison->voxelSize;
    progress.add(kDistancesShare);
  }
  r.distanceSeconds = clock.seconds();
  if (o.maxError && r.comparison) {
    r.limitWS = toWorld(*o.maxError, r.voxelSize, "max_error");
    r.passed = !(r.comparison->hausdorffWS > *r.limitWS);
  }
  r.totalSeconds = total.seconds();
  return r;
}

// ---------------------------------------------------------------------------------------------
// JSON (schema: docs/validation.md)

namespace {

using Json = nlohmann::ordered_json;

Json vec(const Vec3& p) { return Json::array({p.x, p.y, p.z}); }
Json orNull(const std::optional<double>& v) { return v ? Json(*v) : Json(nullptr); }

Json statsJson(const validate::DistanceStats& s, const std::optional<double>& voxel) {
  Json j{{"samples", s.samples}, {"max", s.max},   {"mean", s.mean}, {"rms", s.rms},
         {"p50", s.p50},         {"p95", s.p95},   {"p99", s.p99},   {"max_at", vec(s.maxAtWS)},
         {"saturated", s.saturated}};
  if (voxel) {
    validate::DistanceStats v = validate::inVoxels(s, *voxel);
    j["voxels"] = Json{{"max", v.max}, {"mean", v.mean}, {"rms", v.rms}, {"p50", v.p50}, {"p95", v.p95}, {"p99", v.p99}};
  } else {
    j["voxels"] = nullptr;
  }
  return j;
}

Json topologyJson(const validate::TopologyReport& t) {
  return Json{{"vertices", t.vertices},
              {"triangles", t.triangles},
              {"closed", t.closed},
              {"manifold", t.manifold},
              {"oriented", t.oriented},
              {"outward_oriented", t.outwardOriented ? Json(*t.outwardOriented) : Json(nullptr)},
              {"components", t.components},
              {"boundary_edges", t.boundaryEdges},
              {"boundary_loops", t.boundaryLoops},
              {"non_manifold_edges", t.nonManifoldEdges},
              {"non_manifold_vertices", t.nonManifoldVertices},
              {"degenerate_triangles", t.degenerateTriangles},
              {"euler", t.euler},
              {"genus", t.genus ? Json(*t.genus) : Json(nullptr)},
              {"self_intersections", t.selfIntersections},
              {"self_intersections_capped", t.selfIntersectionsCapped},
              {"volume", t.volume},
              {"area", t.area},
              {"polygon_mesh", t.polygonMesh}};
}

Json inputJson(const CheckInput& in) {
  Json j{{"path", in.path}, {"kind", in.kindName()}};
  if (in.kind == CheckInput::Kind::Scene) {
    j["exact"] = in.exact;
    j["lipschitz"] = in.lipschitz;
    j["clipped_to_bounds"] = in.clippedToBounds;
  } else if (in.kind == CheckInput::Kind::LevelSet) {
    j["voxel_size"] = in.voxelSize;
    j["background"] = in.background;
    j["active_voxels"] = in.activeVoxels;
  } else {
    j["triangles"] = in.triangles;
    j["vertices"] = in.vertices;
  }
  return j;
}

Json bandJson(const validate::BandStats& s, const std::optional<double>& voxel) {
  return Json{{"band", s.bandWS},
              {"band_voxels", voxel ? Json(s.bandWS / *voxel) : Json(nullptr)},
              {"abs_difference", statsJson(s.absDifference, voxel)},
              {"mean_difference", s.meanDifference},
              {"sign_mismatches", s.signMismatches},
              {"sign_mismatch_fraction",
               s.absDifference.samples ? double(s.signMismatches) / double(s.absDifference.samples) : 0.0},
              {"sign_mismatches_far", s.signMismatchesFar},
              {"far_threshold", s.farThreshold}};
}

void comparisonJson(const CheckReport& r, Json& report) {
  const std::optional<double>& voxel = r.voxelSize;
  if (!r.comparison) {
    for (const char* k : {"hausdorff", "hausdorff_voxels", "hausdorff_method", "hausdorff_error_bound", "a_to_b", "b_to_a",
                          "mesh_to_surface", "surface_to_mesh", "signed", "signed_unavailable"})
      report[k] = nullptr;
    return;
  }
  const validate::Comparison& cmp = *r.comparison;
  report["hausdorff"] = cmp.hausdorffWS;
  report["hausdorff_voxels"] = voxel ? Json(cmp.hausdorffWS / *voxel) : Json(nullptr);
  report["hausdorff_method"] = cmp.hausdorffMethod;
  report["hausdorff_error_bound"] = orNull(cmp.hausdorffErrorBoundWS);
  Json ab = statsJson(cmp.aToB, voxel), ba = statsJson(cmp.bToA, voxel);
  report["a_to_b"] = ab;
  report["b_to_a"] = ba;
  const bool meshA = r.a.kind == CheckInput::Kind::Mesh, meshB = r.b && r.b->kind == CheckInput::Kind::Mesh;
  report["mesh_to_surface"] = meshA ? ab : meshB ? ba : Json(nullptr);
  report["surface_to_mesh"] = meshA ? ba : meshB ? ab : Json(nullptr);
  if (cmp.band) {
    report["signed"] = bandJson(*cmp.band, voxel);
    report["signed_unavailable"] = nullptr;
  } else {
    report["signed"] = nullptr;
    report["signed_unavailable"] = cmp.bandUnavailable;
  }
  report["surface_candidates"] = cmp.surfaceCandidates;
  report["not_converged"] = cmp.notConverged;
  report["no_sign_change"] = cmp.noSignChange;
}

}  // namespace

std::string toJson(const CheckReport& r, const std::string& maxErrorGiven) {
  Json report;
  report["a"] = inputJson(r.a);
  report["b"] = r.b ? inputJson(*r.b) : Json(nullptr);
  report["comparison"] = r.b ? Json(std::string(r.a.kindName()) + "_vs_" + r.b->kindName()) : Json(nullptr);
  report["samples"] = r.options.samples;
  report["seed"] = r.options.seed;
  report["voxel_size"] = orNull(r.voxelSize);
  report["voxel_size_source"] = r.voxelSource.empty() ? Json(nullptr) : Json(r.voxelSource);
  comparisonJson(r, report);
  report["topology"] = Json{{"a", r.topologyA ? topologyJson(*r.topologyA) : Json(nullptr)},
                            {"b", r.topologyB ? topologyJson(*r.topologyB) : Json(nullptr)}};
  report["max_error"] = r.limitWS ? Json{{"given", maxErrorGiven}, {"limit", *r.limitWS}, {"passed", r.passed}} : Json(nullptr);
  report["passed"] = r.passed;
  report["seconds"] = Json{{"load", r.loadSeconds}, {"topology", r.topologySeconds}, {"distances", r.distanceSeconds},
                           {"total", r.totalSeconds}};
  report["peak_rss_mb"] = peakRssMb();
  return report.dump(2);
}

}  // namespace sdfkit
