// Marching cubes and dual contouring over a sparse OpenVDB level set; see contour.h. This file
// is the driver, and the only one of the mesher that includes OpenVDB: it gathers the leaves,
// their neighbourhoods and per-thread accessors, then runs the passes of contour_passes.h.
#include "core/parallel.h"
#include "mesh/contour.h"
#include "core/progress.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <memory>
#include <unordered_map>

#include "core/error.h"
#include "core/process.h"
#include "grid/vdb_access.h"
#include "mesh/contour_passes.h"
#include "mesh/self_intersections.h"
#include "mesh/vdb_mesher.h"

namespace sdfkit::mesh {

namespace detail {

using openvdb::Coord;
using GridT = openvdb::FloatGrid;

struct GridSampler {
  explicit GridSampler(const GridT& g) : acc(g.getConstAccessor()) {}
  GridT::ConstAccessor acc;
};

Scratch::Scratch() = default;
Scratch::~Scratch() = default;

void gridGradients(Scratch& t, const Vec3* points, size_t n, double h, Vec3* gradients) {
  for (size_t i = 0; i < n; ++i) {
    Vec3 ip = points[i] / h;
    Vec3 g;
    for (int a = 0; a < 3; ++a) {
      openvdb::Vec3d q1(ip.x, ip.y, ip.z), q0 = q1;
      q1[a] += 0.5, q0[a] -= 0.5;
      g[a] = openvdb::tools::BoxSampler::sample(t.grid->acc, q1) - openvdb::tools::BoxSampler::sample(t.grid->acc, q0);
    }
    gradients[i] = g;
  }
}

namespace {

uint64_t leafKey(const Coord& c) {
  return (uint64_t(uint32_t(c.x() >> 3) & 0x1fffffu) << 42) | (uint64_t(uint32_t(c.y() >> 3) & 0x1fffffu) << 21) |
         uint64_t(uint32_t(c.z() >> 3) & 0x1fffffu);
}

/// The leaves in the tree's (deterministic) order with their values, their neighbourhoods, and
/// the per-leaf programs.
void gatherLeaves(const GridT& grid, Context& ctx) {
  std::vector<LeafData>& leaves = ctx.leaves;
  leaves.reserve(grid.tree().leafCount());
  for (auto it = grid.tree().cbeginLeaf(); it; ++it) {
    LeafData d;
    const Coord o = it->origin();
    d.origin = glm::ivec3(o.x(), o.y(), o.z());
    d.values = it->buffer().data();  // loads delayed (out-of-core) leaves, here on one thread
    leaves.push_back(std::move(d));
  }
  std::unordered_map<uint64_t, uint32_t> leafIndex;
  leafIndex.reserve(leaves.size() * 2);
  for (size_t i = 0; i < leaves.size(); ++i) {
    const glm::ivec3& o = leaves[i].origin;
    leafIndex.emplace(leafKey(Coord(o.x, o.y, o.z)), uint32_t(i));
  }

  if (ctx.program && ctx.program->code().size() > 24 && !ctx.program->hasCustom()) {  // (custom: no local bounds)
    std::vector<std::array<int, 3>> origins(leaves.size());
    for (size_t i = 0; i < leaves.size(); ++i) origins[i] = {leaves[i].origin.x, leaves[i].origin.y, leaves[i].origin.z};
    ctx.leafPrograms = std::make_unique<eval::LeafPrograms>(*ctx.program, origins, ctx.h, 2);
  }

  ctx.nbrs.resize(leaves.size());
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, leaves.size(), 64), [&](const tbb::blocked_range<size_t>& r) {
    Scratch& t = ctx.local();
    for (size_t li = r.begin(); li < r.end(); ++li)
      for (int b = 0; b < 27; ++b) {
        const glm::ivec3& lo = leaves[li].origin;
        const Coord o(lo.x + 8 * (b / 9 - 1), lo.y + 8 * ((b / 3) % 3 - 1), lo.z + 8 * (b % 3 - 1));
        auto it = leafIndex.find(leafKey(o));
        ctx.nbrs[li].leaf[b] = it == leafIndex.end() ? -1 : int32_t(it->second);
        ctx.nbrs[li].value[b] = it == leafIndex.end() ? t.grid->acc.getValue(o) : 0.0f;
      }
  });
}

/// Fan centres (polygons next to split loops) sit on their crossing; their fallback is the
/// centroid of their ring's fallbacks (every ring vertex is in two of the fan's triangles).
/// Appends one fallback per vertex after the dual vertices.
void appendFanCentreFallbacks(const Mesh& mesh, std::vector<Vec3f>& fallback) {
  const size_t dualVertices = fallback.size();
  std::vector<Vec3> sum(mesh.positions.size() - dualVertices, Vec3(0.0));
  std::vector<int> count(sum.size(), 0);
  for (size_t t = 0; t < mesh.triangleCount(); ++t)
    for (int k = 0; k < 3; ++k) {
      const uint32_t c = mesh.indices[3 * t + size_t(k)];
      if (c < dualVertices) continue;
      for (int j = 1; j < 3; ++j) {
        const uint32_t o = mesh.indices[3 * t + size_t((k + j) % 3)];
        sum[c - dualVertices] += Vec3(o < dualVertices ? fallback[o] : mesh.positions[o]);
      }
      count[c - dualVertices] += 2;
    }
  for (size_t i = 0; i < sum.size(); ++i)
    fallback.push_back(count[i] ? Vec3f(sum[i] / double(count[i])) : mesh.positions[dualVertices + i]);
}

/// Moves repaired vertices back onto the surface: two Newton steps on the (clipped) SDF along the
/// vertex normal of `mesh`, at most half a voxel from where the repair put them. Empty without a
/// program (a mesh of a level set alone).
Projector surfaceProjector(const Context& ctx, const Mesh& mesh) {
  if (!ctx.program) return {};
  const eval::Program* program = ctx.program;
  auto ws = std::make_shared<eval::Workspace>(program->workspace());
  const std::optional<Aabb> clip = ctx.clip;
  const double h = ctx.h;
  return [program, ws, clip, h, &mesh](const std::vector<uint32_t>& verts, std::vector<Vec3f>& pts) {
    const size_t n = pts.size();
    std::vector<float> x(n), y(n), z(n), d(n);
    const std::vector<Vec3f> start = pts;
    for (int it = 0; it < 2; ++it) {
      for (size_t i = 0; i < n; ++i) x[i] = pts[i].x, y[i] = pts[i].y, z[i] = pts[i].z;
      program->eval(x.data(), y.data(), z.data(), n, d.data(), *ws);
      if (clip) grid::clipToBox(*clip, x.data(), y.data(), z.data(), n, d.data());
      for (size_t i = 0; i < n; ++i) {
        const Vec3 nrm(mesh.normals[verts[i]]);
        Vec3 q = Vec3(pts[i]) - double(d[i]) * nrm;
        const Vec3 off = q - Vec3(start[i]);
        const double l = glm::length(off);
        if (l > 0.5 * h) q = Vec3(start[i]) + off * (0.5 * h / l);
        pts[i] = Vec3f(q);
      }
    }
  };
}

/// The verified repair (self_intersections.h) of the placed mesh, its figures into `stats`.
void removeSelfIntersections(const Context& ctx, const std::vector<Vec3f>& fallback, std::vector<uint8_t>& feature,
                             Mesh& mesh, ContourStats& stats) {
  const Projector project = surfaceProjector(ctx, mesh);
  feature.resize(mesh.positions.size(), 0);
  // First with corners (QEF rank 3) kept in place: the repair works around them (neighbours,
  // flips), so that the sharpest features stay exact. Only if that leaves pairs, again with the
  // corners free to move to their mass points too.
  // dc vertices lie in their cells [i h, (i+1) h]^3: the lattice certificate proves most of the
  // mesh free without pair tests (self_intersections.h). mc's vertices sit on cell edges.
  const RepairStats rs = repairSelfIntersections(mesh, fallback, feature, project, true, 48, ctx.dc ? ctx.h : 0.0);
  stats.uncertifiedTriangles = rs.uncertifiedTriangles;
  stats.intersectingPairs = rs.initialPairs;
  stats.repairedVertices = rs.movedVertices;
  stats.flippedEdges = rs.flippedEdges - rs.unflippedEdges;  // the flips the returned mesh keeps
  stats.remainingIntersections = rs.remainingPairs;
  if (rs.remainingPairs > 0 && ctx.opt->collapseEdges) {
    // What no move, flip or smoothing undid: collapse edges there (verified, self_intersections.h).
    const CollapseStats cs = collapseRemainingIntersections(mesh, 4.0 * ctx.h);
    stats.collapsedEdges = cs.collapses;
    stats.remainingIntersections = cs.remainingPairs;
  }
}

}  // namespace
}  // namespace detail

Mesh contourLevelSet(grid::LevelSet levelSet, const eval::Program* program, ContourMethod method,
                     const ContourOptions& opt, ContourStats* statsOut) {
  using namespace detail;
  Stopwatch clock, phase;
  ContourStats stats;
  // Progress: each pass advances the stage by its usual share of the mesh time (csg and
  // showcase at 256 and 512, dc), so the estimate is rough before the first passes end.
  ProgressStage progress("meshing", 100);
  auto endPhase = [&](const char* name) {
    stats.phaseSeconds.emplace_back(name, phase.seconds());
    phase.reset();
    static const std::pair<const char*, uint64_t> kShare[] = {{"setup", 5},     {"cells", 20},  {"crossings", 25},
                                                              {"vertices", 25}, {"polygons", 8}, {"intersections", 12},
                                                              {"materials", 3}, {"sort", 2}};
    for (const auto& s : kShare)
      if (std::string(s.first) == name) progress.add(s.second);
  };
  auto gridPtr = grid::vdbGrid(levelSet);
  if (!gridPtr) throw Error(ErrorKind::Internal, "contourLevelSet: empty level set");
  const GridT& grid = *gridPtr;
  Context ctx;
  ctx.program = program;
  ctx.opt = &opt;
  ctx.dc = method == ContourMethod::DualContouring;
  ctx.h = grid.voxelSize()[0];
  ctx.tolerance = 1e-4 * ctx.h;
  if (program) ctx.clip = opt.clipBoundsWS;
  const uint64_t evalStart = program ? program->evaluationCount() : 0;
  tbb::enumerable_thread_specific<std::unique_ptr<Scratch>> tls([&] {
    auto t = std::make_unique<Scratch>();
    t->grid = std::make_unique<GridSampler>(grid);
    if (program) t->ws.emplace(program->workspace());
    return t;
  });
  ctx.tls = &tls;

  gatherLeaves(grid, ctx);
  endPhase("setup");
  scanLeaves(ctx);
  const Totals totals = numberLeaves(ctx.leaves, stats);
  endPhase("cells");
  Crossings xs = computeCrossings(ctx, totals);
  endPhase("crossings");

  Mesh mesh;
  mesh.materials = opt.materials.empty() ? std::vector<Material>{Material{"default"}} : opt.materials;
  std::vector<Vec3f> fallback;
  std::vector<uint8_t> feature;
  if (!ctx.dc) {
    marchingCubes(ctx, std::move(xs), totals, mesh, fallback);
  } else {
    DualTopology topo = placeDualVertices(ctx, xs, totals, mesh);
    // The grid is not read again: free it if the caller gave it away.
    tls.clear();
    gridPtr.reset();
    levelSet = grid::LevelSet();
    endPhase("vertices");
    fallback = std::move(topo.fallback);
    feature = std::move(topo.feature);
    writeDualPolygons(ctx, xs, std::move(topo), mesh, stats);
    appendFanCentreFallbacks(mesh, fallback);
  }

  endPhase("polygons");
  if (opt.repairIntersections) removeSelfIntersections(ctx, fallback, feature, mesh, stats);
  fallback = std::vector<Vec3f>();
  endPhase("intersections");
  if (program) {
    if (!ctx.dc) attachMaterials(mesh, *program);
    stats.sdfEvaluations = program->evaluationCount() - evalStart;
  } else {
    mesh.triangleMaterial.assign(mesh.triangleCount(), kDefaultMaterial);
  }
  endPhase("materials");
  sortByMaterial(mesh);
  endPhase("sort");
  stats.seconds = clock.seconds();
  if (statsOut) *statsOut = stats;
  return mesh;
}

}  // namespace sdfkit::mesh
