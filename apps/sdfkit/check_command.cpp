#include "check_command.h"

#include <tbb/global_control.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/process.h"
#include "eval/program.h"
#include "grid/level_set.h"
#include "io/mesh_file.h"
#include "sdf/scene.h"
#include "validate/validate.h"

namespace sdfkit::app {

using Json = nlohmann::ordered_json;

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

/// One of the inputs, loaded. Not movable: the Field points into it.
struct Input {
  enum class Kind { Scene, LevelSet, Mesh };
  Kind kind = Kind::Mesh;
  std::string path;
  sdf::Scene scene;
  std::unique_ptr<eval::Program> program;
  grid::LevelSet levelSet;
  mesh::Mesh mesh;
  std::optional<validate::Field> field;

  Input() = default;
  Input(const Input&) = delete;
  Input& operator=(const Input&) = delete;
  const char* kindName() const {
    return kind == Kind::Scene ? "scene" : kind == Kind::LevelSet ? "level_set" : "mesh";
  }
};

std::unique_ptr<Input> load(const std::string& path) {
  auto in = std::make_unique<Input>();
  in->path = path;
  const std::string ext = lower(std::filesystem::path(path).extension().string());
  if (ext == ".json") {
    in->kind = Input::Kind::Scene;
    in->scene = sdf::loadSceneFile(path);
    in->program = std::make_unique<eval::Program>(eval::compile(in->scene));
    in->field = validate::Field::fromProgram(*in->program, in->scene.bounds);
  } else if (ext == ".vdb") {
    in->kind = Input::Kind::LevelSet;
    in->levelSet = grid::readVdb(path);
    in->field = validate::Field::fromLevelSet(in->levelSet);
  } else if (ext == ".glb" || ext == ".gltf" || ext == ".obj" || ext == ".ply" || ext == ".stl" || ext == ".off") {
    in->kind = Input::Kind::Mesh;
    in->mesh = io::readMesh(path);
    if (in->mesh.triangleCount() == 0)
      throw Error(ErrorKind::InvalidInput, path + ": the mesh has no triangles; expected a triangle mesh to measure");
  } else {
    throw Error(ErrorKind::InvalidInput, path + ": unknown input extension '" + ext +
                                             "'; expected a scene (.json), a level set (.vdb) or a mesh "
                                             "(.glb, .gltf, .obj, .ply, .stl, .off)");
  }
  return in;
}

/// A length option: world units, or voxels with the suffix "vox".
struct Length {
  double value = 0.0;
  bool voxels = false;
};

Length parseLength(const std::string& text, const std::string& option) {
  const char* s = text.c_str();
  char* end = nullptr;
  double v = std::strtod(s, &end);
  std::string rest = end ? lower(std::string(end)) : std::string();
  while (!rest.empty() && rest.front() == ' ') rest.erase(rest.begin());
  Length l;
  l.value = v;
  if (rest == "vox" || rest == "voxel" || rest == "voxels") l.voxels = true;
  else if (!rest.empty() || end == s)
    throw Error(ErrorKind::InvalidInput, option + " " + text +
                                             ": expected a length in world units (e.g. 0.01) or in voxels (e.g. 0.5vox)");
  if (!(v >= 0.0) || !std::isfinite(v))
    throw Error(ErrorKind::InvalidInput, option + " " + text + ": expected a non-negative finite length");
  return l;
}

double toWorld(const Length& l, const std::optional<double>& voxel, const std::string& option, const std::string& text) {
  if (!l.voxels) return l.value;
  if (!voxel)
    throw Error(ErrorKind::InvalidInput, option + " " + text +
                                             ": a length in voxels needs a voxel size: give --voxel-size or --resolution, "
                                             "or compare against a level set (.vdb)");
  return l.value * *voxel;
}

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

Json inputJson(const Input& in) {
  Json j{{"path", in.path}, {"kind", in.kindName()}};
  if (in.kind == Input::Kind::Scene) {
    j["exact"] = in.program->exact();
    j["lipschitz"] = in.program->lipschitz();
    j["clipped_to_bounds"] = in.scene.bounds.has_value();
  } else if (in.kind == Input::Kind::LevelSet) {
    j["voxel_size"] = in.levelSet.voxelSize();
    j["background"] = in.levelSet.background();
    j["active_voxels"] = in.levelSet.activeVoxelCount();
  } else {
    j["triangles"] = in.mesh.triangleCount();
    j["vertices"] = in.mesh.vertexCount();
  }
  return j;
}

std::string fmtLen(double world, const std::optional<double>& voxel) {
  char buf[96];
  if (voxel) std::snprintf(buf, sizeof buf, "%.6g (%.4g vox)", world, world / *voxel);
  else std::snprintf(buf, sizeof buf, "%.6g", world);
  return buf;
}

void printStatsRow(const char* name, const validate::DistanceStats& s, const std::optional<double>& voxel) {
  std::printf("  %-17s %9zu  %11.5g %11.5g %11.5g %11.5g %11.5g %11.5g\n", name, s.samples, s.max, s.mean, s.rms, s.p50,
              s.p95, s.p99);
  if (voxel) {
    validate::DistanceStats v = validate::inVoxels(s, *voxel);
    std::printf("  %-17s %9s  %11.4g %11.4g %11.4g %11.4g %11.4g %11.4g\n", "  (voxels)", "", v.max, v.mean, v.rms, v.p50,
                v.p95, v.p99);
  }
  if (s.saturated)
    std::printf("  %-17s %zu samples beyond the level set's band (their values are lower bounds)\n", "", s.saturated);
}

void printTopology(const char* label, const Input& in, const validate::TopologyReport& t) {
  std::printf("topology %s (%s): %zu triangles, %zu vertices; %s, %s, %s", label, in.path.c_str(), t.triangles, t.vertices,
              t.closed ? "closed" : "open", t.manifold ? "2-manifold" : "non-manifold",
              t.oriented ? "consistently oriented" : "inconsistently oriented");
  if (t.outwardOriented) std::printf(" (%s)", *t.outwardOriented ? "outward" : "inward");
  std::printf("\n  components %zu, boundary edges %zu", t.components, t.boundaryEdges);
  if (t.polygonMesh && t.boundaryEdges) std::printf(" in %zu loops", t.boundaryLoops);
  std::printf(", Euler characteristic %lld", t.euler);
  if (t.genus) std::printf(", genus %lld", *t.genus);
  if (t.nonManifoldEdges || t.nonManifoldVertices)
    std::printf(", non-manifold edges %zu, vertices %zu", t.nonManifoldEdges, t.nonManifoldVertices);
  if (t.degenerateTriangles) std::printf(", degenerate triangles %zu", t.degenerateTriangles);
  std::printf("\n  self-intersecting triangle pairs %zu%s, volume %.6g, area %.6g\n", t.selfIntersections,
              t.selfIntersectionsCapped ? "+" : "", t.volume, t.area);
}

}  // namespace

int runCheck(const CheckArgs& args) {
  Stopwatch total;
  if (args.threads < 0) throw Error(ErrorKind::InvalidInput, "--threads: expected a number >= 0 (0 = all cores)");
  std::unique_ptr<tbb::global_control> threads;
  if (args.threads > 0)
    threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, size_t(args.threads));
  if (args.samples < 1 || args.samples > 100000000)
    throw Error(ErrorKind::InvalidInput, "--samples: expected a number of points in [1, 100000000]");
  if (args.voxelSize && !(*args.voxelSize > 0.0 && std::isfinite(*args.voxelSize)))
    throw Error(ErrorKind::InvalidInput, "--voxel-size: expected a positive number");
  // Parse the lengths before any work, so that bad options fail fast.
  std::optional<Length> maxError, band;
  if (!args.maxError.empty()) maxError = parseLength(args.maxError, "--max-error");
  if (!args.band.empty()) {
    band = parseLength(args.band, "--band");
    if (!(band->value > 0.0)) throw Error(ErrorKind::InvalidInput, "--band " + args.band + ": expected a positive length");
  }
  if (args.b.empty() && maxError)
    throw Error(ErrorKind::InvalidInput, "--max-error needs two inputs to compare");

  Stopwatch clock;
  std::unique_ptr<Input> a = load(args.a);
  std::unique_ptr<Input> b = args.b.empty() ? nullptr : load(args.b);
  const double tLoad = clock.seconds();
  if (!b && a->kind != Input::Kind::Mesh)
    throw Error(ErrorKind::InvalidInput, args.a + ": a single input must be a mesh (for its topology report); "
                                                  "give a second input to compare a " + std::string(a->kindName()) +
                                                  " with");

  // Voxel size: --voxel-size, else --resolution over a scene's sampling bounds, else a level set's.
  std::optional<double> voxel;
  std::string voxelSource;
  if (args.voxelSize) {
    voxel = args.voxelSize;
    voxelSource = "option";
  } else if (args.resolution) {
    const Input* scene = a->kind == Input::Kind::Scene ? a.get() : (b && b->kind == Input::Kind::Scene ? b.get() : nullptr);
    if (!scene) throw Error(ErrorKind::InvalidInput, "--resolution needs a scene (.json) input to derive the voxel size from");
    double h = 0.0;
    grid::samplingBounds(*scene->program, scene->scene.bounds, std::nullopt, args.resolution, 3.0, &h);
    voxel = h;
    voxelSource = "resolution";
  } else {
    for (const Input* in : {a.get(), b.get()})
      if (!voxel && in && in->kind == Input::Kind::LevelSet) {
        voxel = in->levelSet.voxelSize();
        voxelSource = "level_set";
      }
  }

  // Topology of every mesh.
  clock.reset();
  validate::TopologyOptions topt;
  topt.selfIntersections = args.selfIntersections;
  std::optional<validate::TopologyReport> topoA, topoB;
  if (a->kind == Input::Kind::Mesh) topoA = validate::analyzeTopology(a->mesh, topt);
  if (b && b->kind == Input::Kind::Mesh) topoB = validate::analyzeTopology(b->mesh, topt);
  const double tTopology = clock.seconds();

  // Distances.
  clock.reset();
  std::optional<validate::Comparison> cmp;
  if (b) {
    validate::CompareOptions co;
    co.samples = args.samples;
    co.seed = args.seed;
    co.voxelSize = voxel;
    if (band) co.bandWS = toWorld(*band, voxel, "--band", args.band);
    const bool meshA = a->kind == Input::Kind::Mesh, meshB = b->kind == Input::Kind::Mesh;
    try {
      if (meshA && meshB) cmp = validate::compare(a->mesh, b->mesh, co);
      else if (meshA) cmp = validate::compare(a->mesh, *b->field, co);
      else if (meshB) cmp = validate::compare(*a->field, b->mesh, co);
      else cmp = validate::compare(*a->field, *b->field, co);
    } catch (const Error& e) {
      if (e.kind() == ErrorKind::Internal) throw;
      throw Error(e.kind(), args.a + " vs " + args.b + ": " + e.what());
    }
    if (!voxel) voxel = cmp->voxelSize;
  }
  const double tDistances = clock.seconds();

  std::optional<double> limit;
  bool passed = true;
  if (maxError && cmp) {
    limit = toWorld(*maxError, voxel, "--max-error", args.maxError);
    passed = !(cmp->hausdorffWS > *limit);
  }

  Json report;
  report["a"] = inputJson(*a);
  report["b"] = b ? inputJson(*b) : Json(nullptr);
  report["comparison"] = b ? Json(std::string(a->kindName()) + "_vs_" + b->kindName()) : Json(nullptr);
  report["samples"] = args.samples;
  report["seed"] = args.seed;
  report["voxel_size"] = orNull(voxel);
  report["voxel_size_source"] = voxelSource.empty() ? Json(nullptr) : Json(voxelSource);
  if (cmp) {
    report["hausdorff"] = cmp->hausdorffWS;
    report["hausdorff_voxels"] = voxel ? Json(cmp->hausdorffWS / *voxel) : Json(nullptr);
    report["hausdorff_method"] = cmp->hausdorffMethod;
    report["hausdorff_error_bound"] = orNull(cmp->hausdorffErrorBoundWS);
    Json ab = statsJson(cmp->aToB, voxel), ba = statsJson(cmp->bToA, voxel);
    report["a_to_b"] = ab;
    report["b_to_a"] = ba;
    const bool meshA = a->kind == Input::Kind::Mesh, meshB = b->kind == Input::Kind::Mesh;
    report["mesh_to_surface"] = meshA ? ab : meshB ? ba : Json(nullptr);
    report["surface_to_mesh"] = meshA ? ba : meshB ? ab : Json(nullptr);
    if (cmp->band) {
      const validate::BandStats& s = *cmp->band;
      report["signed"] = Json{{"band", s.bandWS},
                              {"band_voxels", voxel ? Json(s.bandWS / *voxel) : Json(nullptr)},
                              {"abs_difference", statsJson(s.absDifference, voxel)},
                              {"mean_difference", s.meanDifference},
                              {"sign_mismatches", s.signMismatches},
                              {"sign_mismatch_fraction",
                               s.absDifference.samples ? double(s.signMismatches) / double(s.absDifference.samples) : 0.0},
                              {"sign_mismatches_far", s.signMismatchesFar},
                              {"far_threshold", s.farThreshold}};
      report["signed_unavailable"] = nullptr;
    } else {
      report["signed"] = nullptr;
      report["signed_unavailable"] = cmp->bandUnavailable;
    }
    report["surface_candidates"] = cmp->surfaceCandidates;
    report["not_converged"] = cmp->notConverged;
    report["no_sign_change"] = cmp->noSignChange;
  } else {
    for (const char* k : {"hausdorff", "hausdorff_voxels", "hausdorff_method", "hausdorff_error_bound", "a_to_b", "b_to_a",
                          "mesh_to_surface", "surface_to_mesh", "signed", "signed_unavailable"})
      report[k] = nullptr;
  }
  report["topology"] = Json{{"a", topoA ? topologyJson(*topoA) : Json(nullptr)},
                            {"b", topoB ? topologyJson(*topoB) : Json(nullptr)}};
  report["max_error"] = limit ? Json{{"given", args.maxError}, {"limit", *limit}, {"passed", passed}} : Json(nullptr);
  report["passed"] = passed;
  report["seconds"] = Json{{"load", tLoad}, {"topology", tTopology}, {"distances", tDistances}, {"total", total.seconds()}};
  report["peak_rss_mb"] = peakRssMb();

  if (args.json) {
    std::cout << report.dump(2) << "\n";
  } else {
    auto describe = [&](const char* label, const Input& in) {
      std::printf("%s: %s (%s", label, in.path.c_str(), in.kindName());
      if (in.kind == Input::Kind::Scene)
        std::printf(", %s", in.program->exact() ? "exact SDF" : "distance bound: |f| underestimates distances");
      if (in.kind == Input::Kind::LevelSet) std::printf(", voxel %.6g", in.levelSet.voxelSize());
      if (in.kind == Input::Kind::Mesh) std::printf(", %zu triangles", in.mesh.triangleCount());
      std::printf(")\n");
    };
    describe("A", *a);
    if (b) describe("B", *b);
    if (voxel) std::printf("voxel size %.6g (from %s)\n", *voxel, voxelSource.empty() ? "level set" : voxelSource.c_str());
    if (cmp) {
      std::printf("distances (world units)  samples          max        mean         rms         p50         p95         p99\n");
      printStatsRow("A -> B", cmp->aToB, voxel);
      printStatsRow("B -> A", cmp->bToA, voxel);
      std::printf("Hausdorff distance %s (%s%s)\n", fmtLen(cmp->hausdorffWS, voxel).c_str(),
                  cmp->hausdorffMethod == "sampled" ? "larger sampled maximum" : "CGAL bounded error",
                  cmp->hausdorffErrorBoundWS ? (", +-" + fmtLen(*cmp->hausdorffErrorBoundWS, std::nullopt)).c_str() : "");
      if (cmp->band) {
        const validate::BandStats& s = *cmp->band;
        std::printf("signed, in the band |f| < %s: |difference| max %s, mean %.5g, bias %.3g; sign mismatches %zu of %zu "
                    "(%zu farther than the Hausdorff distance)\n",
                    fmtLen(s.bandWS, voxel).c_str(), fmtLen(s.absDifference.max, voxel).c_str(), s.absDifference.mean,
                    s.meanDifference, s.signMismatches, s.absDifference.samples, s.signMismatchesFar);
      } else if (!cmp->bandUnavailable.empty()) {
        std::printf("signed comparison: not available (%s)\n", cmp->bandUnavailable.c_str());
      }
    }
    if (topoA) printTopology("A", *a, *topoA);
    if (topoB) printTopology("B", *b, *topoB);
    if (limit)
      std::printf("max error %s: %s\n", fmtLen(*limit, voxel).c_str(), passed ? "passed" : "FAILED");
  }
  if (!passed) {
    std::cerr << "sdfkit: check failed: Hausdorff distance " << fmtLen(cmp->hausdorffWS, voxel) << " exceeds --max-error "
              << args.maxError << "\n";
    return 1;
  }
  return 0;
}

}  // namespace sdfkit::app
