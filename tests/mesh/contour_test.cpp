#include <gtest/gtest.h>
#include <openvdb/openvdb.h>
#include <tbb/global_control.h>

#include <glm/gtc/constants.hpp>
#include <map>
#include <optional>
#include <random>

#include "eval/program.h"
#include "grid/level_set.h"
#include "grid/vdb_access.h"
#include "mesh/contour.h"
#include "mesh/self_intersections.h"
#include "mesh/vdb_mesher.h"
#include "sdf/scene.h"
#include "validate/validate.h"
#include "mesh_expect.h"
#include "mesh_fixtures.h"
#include "test_util.h"

using namespace sdfkit;
using mesh::ContourMethod;

namespace {

struct Meshed {
  mesh::Mesh mesh;
  mesh::ContourStats stats;
  double h = 0;
};

Meshed contourScene(const sdf::Scene& scene, std::optional<int> resolution, ContourMethod method, double halfWidth = 3.0,
                    std::optional<double> voxelSize = std::nullopt) {
  auto p = eval::compile(scene);
  Meshed out;
  grid::SampleOptions opt = grid::sampleOptionsFor(p, scene.bounds, voxelSize, resolution, halfWidth);
  out.h = opt.voxelSize;
  grid::LevelSet ls = grid::sample(p, opt);
  mesh::ContourOptions co;
  co.materials = scene.materials;
  co.clipBoundsWS = opt.boundsWS;  // as the pipeline does: the sampled field is max(f, box)
  out.mesh = mesh::contourLevelSet(ls, &p, method, co, &out.stats);
  return out;
}


const char* methodName(ContourMethod m) { return m == ContourMethod::MarchingCubes ? "mc" : "dc"; }

}  // namespace

TEST(Contour, EveryExampleSceneIsClosedManifoldOutward) {
  for (ContourMethod method : {ContourMethod::MarchingCubes, ContourMethod::DualContouring})
    for (const std::string& name : test::catalogueScenes()) {
      Meshed r = contourScene(sdf::loadSceneFile(test::scenePath(name)), 96, method);
      test::expectClosedManifoldOutward(r.mesh, std::string(methodName(method)) + " " + name);
      EXPECT_EQ(r.stats.unresolvedEdges, 0u) << name;
    }
}

// With a one-voxel band, a sign-changing cell's min corner, or an edge's lower end, can lie in
// a block that has no leaf: such cells and edges are owned by the leaf above them. The mesh
// must be the same as with a wide band (where every such corner is in a leaf). csg.json at 512
// has box faces exactly on voxel centres (|d| = h, inactive, next to d = 0), the worst case.
TEST(Contour, OneVoxelBandGivesTheSameClosedMesh) {
  const sdf::Scene csg = sdf::loadSceneFile(test::scenePath("csg.json"));
  Meshed wide = contourScene(csg, std::nullopt, ContourMethod::DualContouring, 3.0, 0.003125);
  Meshed thin = contourScene(csg, std::nullopt, ContourMethod::DualContouring, 1.0, 0.003125);
  EXPECT_EQ(thin.stats.crossings, wide.stats.crossings);
  EXPECT_EQ(thin.stats.cells, wide.stats.cells);
  EXPECT_EQ(thin.mesh.triangleCount(), wide.mesh.triangleCount());
  EXPECT_EQ(thin.stats.unresolvedEdges, 0u);
  test::expectClosedManifoldOutward(thin.mesh, "csg 512, 1-voxel band");
  for (ContourMethod method : {ContourMethod::MarchingCubes, ContourMethod::DualContouring})
    for (const std::string& name : test::catalogueScenes()) {
      Meshed r = contourScene(sdf::loadSceneFile(test::scenePath(name)), 64, method, 1.0);
      test::expectClosedManifoldOutward(r.mesh, std::string(methodName(method)) + ", 1-voxel band, " + name);
      EXPECT_EQ(r.stats.unresolvedEdges, 0u) << name;
    }
}

// The field is clipped to the bounds (max(f, box)); the box's faces are sharp features like any
// other. A plane and a sphere cut by bounds that fall on voxel centres and between them: every
// vertex inside the bounds and on the clipped surface (within 0.05 voxel: faces, edges and dc's
// corners), and dc's volume within 0.5 % of the clipped solid's.
TEST(Contour, BoundsClipGivesFlatSharpBoxFaces) {
  struct Case {
    const char* sdf;
    Aabb bounds;
    double volume;  // of the clipped solid
  };
  const double pi = glm::pi<double>();
  auto capped = [&](double r, double cut) {  // a sphere of radius r without the cap below y = -cut
    const double hc = r - cut;
    return 4.0 / 3.0 * pi * r * r * r - pi * hc * hc * (3 * r - hc) / 3.0;
  };
  const std::vector<Case> cases = {
      {R"({"type": "plane"})", {Vec3(-1.0), Vec3(1.0)}, 4.0},                                         // on voxel centres
      {R"({"type": "plane"})", {Vec3(-1.0, -1.03, -1.0), Vec3(1.0)}, 2.0 * 2.0 * 1.03},              // off in y
      {R"({"type": "plane"})", {Vec3(-0.97, -1.03, -1.011), Vec3(1.013, 0.5, 0.993)}, 1.983 * 1.03 * 2.004},
      {R"({"type": "sphere", "radius": 1})", {Vec3(-1.2, -0.5, -1.2), Vec3(1.2)}, capped(1.0, 0.5)},
      {R"({"type": "sphere", "radius": 1})", {Vec3(-1.2, -0.4837, -1.2), Vec3(1.2)}, capped(1.0, 0.4837)},
      // the cut on voxel centres (h = 2.4 / 32 and 2.4 / 64: -0.6 is -8 and -16 voxels)
      {R"({"type": "sphere", "radius": 1})", {Vec3(-1.2, -0.6, -1.2), Vec3(1.2)}, capped(1.0, 0.6)},
  };
  for (const Case& c : cases) {
    sdf::Scene scene = sdf::parseScene(c.sdf, "clip");
    scene.bounds = c.bounds;
    auto p = eval::compile(scene);
    for (ContourMethod method : {ContourMethod::DualContouring, ContourMethod::MarchingCubes})
      for (int res : {32, 64}) {
        Meshed r = contourScene(scene, res, method, 1.0);
        const std::string what = std::string(c.sdf) + " " + methodName(method) + " @" + std::to_string(res) +
                                 " bounds y " + std::to_string(c.bounds.min.y);
        test::expectClosedManifoldOutward(r.mesh, what);
        double worst = 0.0, outside = 0.0;
        for (const Vec3f& v : r.mesh.positions) {
          const Vec3 q(v);
          const Vec3 d = glm::abs(q - c.bounds.center()) - 0.5 * c.bounds.size();
          const double box = glm::length(glm::max(d, Vec3(0.0))) + std::min(std::max(d.x, std::max(d.y, d.z)), 0.0);
          const double f = std::max(p.distance(q), box);
          worst = std::max(worst, std::abs(f) / r.h);
          for (int a = 0; a < 3; ++a) outside = std::max({outside, c.bounds.min[a] - q[a], q[a] - c.bounds.max[a]});
        }
        EXPECT_LE(outside, 1e-6) << what;
        EXPECT_LE(worst, 0.05) << what;
        if (method == ContourMethod::DualContouring) {
          EXPECT_NEAR(mesh::analyzeTopology(r.mesh).signedVolume, c.volume, 0.005 * c.volume) << what;
        }
      }
  }
}

TEST(Contour, SphereVolumeAndGenus) {
  sdf::Scene scene = sdf::parseScene(R"({"type": "sphere", "radius": 1})", "sphere");
  const double v = 4.0 / 3.0 * glm::pi<double>();
  for (ContourMethod method : {ContourMethod::MarchingCubes, ContourMethod::DualContouring}) {
    Meshed r = contourScene(scene, 128, method);
    mesh::Topology t = mesh::analyzeTopology(r.mesh);
    EXPECT_NEAR(t.signedVolume, v, 0.002 * v) << methodName(method);
    EXPECT_EQ(t.euler, 2);
    EXPECT_EQ(t.components, 1u);
  }
  Meshed csg = contourScene(sdf::loadSceneFile(test::scenePath("csg.json")), 128, ContourMethod::DualContouring);
  EXPECT_EQ(mesh::analyzeTopology(csg.mesh).euler, -8);
}

// Random fields are saddle-heavy: many ambiguous faces, and the configurations where the dual
// would join two loops twice. Both meshers must stay closed and 2-manifold on every one.
TEST(Contour, RandomFieldsAlwaysGiveClosedManifolds) {
  openvdb::initialize();
  uint64_t ambiguous = 0, splits = 0, repaired = 0;
  for (unsigned seed = 1; seed <= 300; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    const float h = 0.1f, bg = 3 * h;
    auto g = openvdb::FloatGrid::create(bg);
    g->setTransform(openvdb::math::Transform::createLinearTransform(h));
    g->setGridClass(openvdb::GRID_LEVEL_SET);
    auto acc = g->getAccessor();
    const int n = 6;
    for (int x = -1; x <= n; ++x)
      for (int y = -1; y <= n; ++y)
        for (int z = -1; z <= n; ++z) {
          bool border = x < 0 || y < 0 || z < 0 || x >= n || y >= n || z >= n;
          acc.setValue(openvdb::Coord(x, y, z), border ? h : u(rng) * h);
        }
    grid::LevelSet ls = grid::wrapVdbGrid(g);
    for (ContourMethod method : {ContourMethod::MarchingCubes, ContourMethod::DualContouring}) {
      mesh::ContourStats st;
      mesh::Mesh m = mesh::contourLevelSet(ls, nullptr, method, {}, &st);
      mesh::Topology t = mesh::analyzeTopology(m);
      ASSERT_EQ(t.boundaryEdges, 0u) << "seed " << seed << " " << methodName(method);
      ASSERT_EQ(t.nonManifoldEdges, 0u) << "seed " << seed << " " << methodName(method);
      ASSERT_EQ(t.nonManifoldVertices, 0u) << "seed " << seed << " " << methodName(method);
      ASSERT_EQ(t.misorientedEdges, 0u) << "seed " << seed << " " << methodName(method);
      ASSERT_EQ(st.unresolvedEdges, 0u);
      ASSERT_EQ(st.remainingIntersections, 0u) << "seed " << seed << " " << methodName(method);
      ASSERT_TRUE(mesh::selfIntersectingPairs(m).empty()) << "seed " << seed << " " << methodName(method);
      // As the example scenes are checked (IntersectionFree.*): CGAL's count, and closed,
      // 2-manifold and oriented once welded by position, with no two vertices at one point.
      const validate::TopologyReport cg = validate::analyzeTopology(m);
      ASSERT_EQ(cg.selfIntersections, 0u) << "seed " << seed << " " << methodName(method);
      ASSERT_EQ(cg.degenerateTriangles, 0u) << "seed " << seed << " " << methodName(method);
      size_t distinct = 0;
      const mesh::Topology w = mesh::analyzeTopology(test::weldedByPosition(m, &distinct));
      ASSERT_EQ(distinct, m.positions.size()) << "seed " << seed << " " << methodName(method) << ": coincident vertices";
      ASSERT_TRUE(w.closed() && w.manifold() && w.oriented()) << "seed " << seed << " " << methodName(method);
      repaired += st.intersectingPairs;
      if (method == ContourMethod::DualContouring) {
        ambiguous += st.ambiguousFaces;
        splits += st.splitLoops;
      }
    }
  }
  EXPECT_GT(ambiguous, 1000u);
  EXPECT_GT(splits, 0u);  // the repair path is exercised
  EXPECT_GT(repaired, 1000u);  // the intersection repair is exercised (49,163 pairs when written)
}

namespace {
struct Sharpness {
  double worstCornerVoxels = 0;  // max over true corners of the distance to the nearest vertex, in voxels
  double meanNormalErrorDeg = 0; // area-weighted mean angle between triangle and true face normals
};

Sharpness boxSharpness(const std::string& json, const std::vector<Vec3>& corners, int resolution, ContourMethod* method) {
  sdf::Scene scene = sdf::parseScene(json, "box");
  auto p = eval::compile(scene);
  grid::SampleOptions opt = grid::sampleOptionsFor(p, scene.bounds, std::nullopt, resolution);
  const double h = opt.voxelSize;
  grid::LevelSet ls = grid::sample(p, opt);
  mesh::Mesh m = method ? mesh::contourLevelSet(ls, &p, *method, {}) : mesh::meshVdb(ls, &p, {});
  Sharpness s;
  s.worstCornerVoxels = test::worstCornerVoxels(m, corners, h);
  s.meanNormalErrorDeg = test::meanNormalErrorDegrees(m, p);
  return s;
}
}  // namespace

TEST(Contour, DualContouringKeepsBoxCornersAndFacesSharp) {
  // Off-grid axis-aligned box, and the same box rotated about a skew axis.
  Vec3 he(0.53, 0.41, 0.29), off(0.013, -0.021, 0.007);
  std::vector<Vec3> corners;
  for (int c = 0; c < 8; ++c) corners.push_back(off + Vec3(c & 1 ? he.x : -he.x, c & 2 ? he.y : -he.y, c & 4 ? he.z : -he.z));
  std::string axisBox = R"({"type": "translate", "offset": [0.013, -0.021, 0.007], "child": {"type": "box", "half_extents": [0.53, 0.41, 0.29]}})";
  ContourMethod dc = ContourMethod::DualContouring;
  // The figures of docs/meshing.md's table (no worse than documented; the issue's bound on
  // corners is 0.05 voxel).
  Sharpness a = boxSharpness(axisBox, corners, 64, &dc);
  EXPECT_LT(a.worstCornerVoxels, 0.02);
  EXPECT_LT(a.meanNormalErrorDeg, 0.01);

  glm::dquat q = glm::angleAxis(glm::radians(30.0), glm::normalize(Vec3(1, 2, 3)));
  std::vector<Vec3> rc;
  for (const Vec3& c : corners) rc.push_back(q * (c - off) + off);
  std::string rotBox = R"({"type": "translate", "offset": [0.013, -0.021, 0.007], "child": {"type": "rotate", "axis": [1, 2, 3], "degrees": 30, "child": {"type": "box", "half_extents": [0.53, 0.41, 0.29]}}})";
  Sharpness r = boxSharpness(rotBox, rc, 64, &dc);
  EXPECT_LT(r.worstCornerVoxels, 0.001);
  EXPECT_LT(r.meanNormalErrorDeg, 0.135);
  std::cout << "[figures] dc axis box: corner " << a.worstCornerVoxels << " vox, normal " << a.meanNormalErrorDeg
            << " deg; rotated: corner " << r.worstCornerVoxels << " vox, normal " << r.meanNormalErrorDeg << " deg\n";
}

// The repair's moves go halfway and then all the way to a vertex's mass point (a third of a voxel
// and more here); once the pairs are gone every moved vertex goes back as far as its triangles
// stay free, so no vertex of the rotated box, whose dc mesh has 24 pairs to repair at 64, ends
// up more than a hundredth of a voxel from where the mesher put one.
TEST(Contour, RepairedVerticesGoBackAsFarAsTheyStayFree) {
  sdf::Scene scene = sdf::parseScene(R"({"type": "translate", "offset": [0.013, -0.021, 0.007], "child": {"type": "rotate",
    "axis": [1, 2, 3], "degrees": 30, "child": {"type": "box", "half_extents": [0.53, 0.41, 0.29]}}})", "box");
  auto p = eval::compile(scene);
  grid::SampleOptions so = grid::sampleOptionsFor(p, scene.bounds, std::nullopt, 64);
  const double h = so.voxelSize;
  grid::LevelSet ls = grid::sample(p, so);
  mesh::ContourOptions off;
  off.repairIntersections = false;
  mesh::ContourStats before, after;
  mesh::Mesh input = mesh::contourLevelSet(ls, &p, ContourMethod::DualContouring, off, &before);
  mesh::Mesh repaired = mesh::contourLevelSet(ls, &p, ContourMethod::DualContouring, {}, &after);
  ASSERT_EQ(mesh::selfIntersectingPairs(input).size(), 24u);
  EXPECT_EQ(validate::analyzeTopology(repaired).selfIntersections, 0u);
  EXPECT_EQ(after.remainingIntersections, 0u);
  EXPECT_GT(after.repairedVertices, 0u);
  ASSERT_EQ(repaired.positions.size(), input.positions.size());
  // Distance from every repaired vertex to the nearest input vertex (a grid of voxel cells).
  std::map<std::array<int64_t, 3>, std::vector<Vec3f>> cells;
  auto cellOf = [&](const Vec3f& q) {
    return std::array<int64_t, 3>{int64_t(std::floor(q.x / h)), int64_t(std::floor(q.y / h)), int64_t(std::floor(q.z / h))};
  };
  for (const Vec3f& q : input.positions) cells[cellOf(q)].push_back(q);
  double worst = 0.0;
  size_t moved = 0;
  for (const Vec3f& q : repaired.positions) {
    const auto c = cellOf(q);
    double best = 1e30;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          auto it = cells.find({c[0] + dx, c[1] + dy, c[2] + dz});
          if (it == cells.end()) continue;
          for (const Vec3f& r : it->second) best = std::min(best, glm::length(Vec3(q) - Vec3(r)));
        }
    worst = std::max(worst, best / h);
    moved += best > 0.0;
  }
  std::cout << "[figures] rotated box: " << after.repairedVertices << " vertices repaired, " << moved
            << " not back at their place, the farthest " << worst << " voxel away\n";
  EXPECT_LT(worst, 0.01);
}

// Flips made while the vertices were at their fallbacks are undone once the vertices have gone
// back, where the quad's own diagonal is free again, whichever edge of its triangle was flipped
// (undoing only flips of a triangle's first edge left 2 in 3 of them in place). mandelbulb dc at
// 96: 5,293 pairs, 150 flips made by the successful attempt, 9 kept.
TEST(Contour, RepairUndoesTheFlipsItNoLongerNeeds) {
  Meshed r = contourScene(sdf::loadSceneFile(test::scenePath("mandelbulb.json")), 96, ContourMethod::DualContouring);
  EXPECT_GT(r.stats.intersectingPairs, 1000u);
  EXPECT_EQ(r.stats.remainingIntersections, 0u);
  EXPECT_LE(r.stats.flippedEdges, 20u);
  EXPECT_EQ(validate::analyzeTopology(r.mesh).selfIntersections, 0u);
  std::cout << "[figures] mandelbulb dc 96: " << r.stats.intersectingPairs << " pairs, " << r.stats.flippedEdges
            << " flips kept\n";
}

TEST(Contour, VerticesLieOnSmoothSurfaces) {
  for (const char* name : {"blob.json"}) {
    sdf::Scene scene = sdf::loadSceneFile(test::scenePath(name));
    auto p = eval::compile(scene);
    for (ContourMethod method : {ContourMethod::MarchingCubes, ContourMethod::DualContouring}) {
      Meshed r = contourScene(scene, 128, method);
      double worst = 0;
      for (const Vec3f& v : r.mesh.positions) worst = std::max(worst, std::abs(p.distance(Vec3(v))));
      EXPECT_LT(worst / r.h, 0.012) << methodName(method) << " " << name;  // docs/meshing.md: 0.0116 and 0.0117
      std::cout << "[figures] " << methodName(method) << " " << name << " max |sdf| at vertices: " << worst / r.h << " voxel\n";
    }
  }
  sdf::Scene sphere = sdf::parseScene(R"({"type": "sphere", "radius": 1})", "sphere");
  auto sp = eval::compile(sphere);
  for (ContourMethod method : {ContourMethod::MarchingCubes, ContourMethod::DualContouring}) {
    Meshed r = contourScene(sphere, 128, method);
    double worst = 0;
    for (const Vec3f& v : r.mesh.positions) worst = std::max(worst, std::abs(sp.distance(Vec3(v))));
    EXPECT_LT(worst / r.h, 0.002) << methodName(method);  // docs/meshing.md: 0.0001 and 0.0010
  }
}

TEST(Contour, OutputDoesNotDependOnThreadCount) {
  sdf::Scene scene = sdf::loadSceneFile(test::scenePath("gyroid.json"));
  for (ContourMethod method : {ContourMethod::MarchingCubes, ContourMethod::DualContouring}) {
    Meshed a, b;
    {
      tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
      a = contourScene(scene, 80, method);
    }
    {
      tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
      b = contourScene(scene, 80, method);
    }
    EXPECT_TRUE(a.mesh.positions == b.mesh.positions);
    EXPECT_TRUE(a.mesh.indices == b.mesh.indices);
    EXPECT_TRUE(a.mesh.triangleMaterial == b.mesh.triangleMaterial);
  }
}

TEST(Contour, ThinFeaturesAreCounted) {
  // A sheet 0.2 voxels thick between voxel planes: the grid sees no sign change.
  std::string json = R"({"bounds": {"min": [-1, -1, -1], "max": [1, 1, 1]},
    "sdf": {"type": "translate", "offset": [0, 0.0156, 0], "child": {"type": "box", "half_extents": [0.7, 0.003, 0.7]}}})";
  Meshed r = contourScene(sdf::parseScene(json, "sheet"), 64, ContourMethod::MarchingCubes);  // h = 2/64 = 0.03125
  EXPECT_GT(r.stats.thinDetected, 100u);
  Meshed fat = contourScene(sdf::parseScene(R"({"type": "sphere", "radius": 0.7})", "s"), 64, ContourMethod::MarchingCubes);
  EXPECT_EQ(fat.stats.thinDetected, 0u);
}

// The last resort of the repair (collapseRemainingIntersections): a vertex of a closed sphere
// mesh pushed sideways past its neighbour folds its fan over the neighbours' triangles, which
// an edge collapse removes; the result is closed, 2-manifold, oriented, free of pairs over the
// whole mesh, with one vertex and two triangles fewer and the normals following the vertices.
TEST(Contour, CollapseRemovesAFoldThatNoMoveUndoes) {
  sdf::Scene scene = sdf::parseScene(R"({"type": "sphere", "radius": 1})", "sphere");
  Meshed r = contourScene(scene, 32, ContourMethod::DualContouring);
  mesh::Mesh m = r.mesh;
  ASSERT_TRUE(mesh::selfIntersectingPairs(m).empty());
  // The vertex nearest the top and its nearest neighbour.
  uint32_t top = 0;
  for (uint32_t i = 0; i < m.positions.size(); ++i)
    if (m.positions[i].y > m.positions[top].y) top = i;
  uint32_t nb = UINT32_MAX;
  float best = 1e30f;
  for (size_t t = 0; t < m.triangleCount(); ++t)
    for (int k = 0; k < 3; ++k)
      if (m.indices[3 * t + size_t(k)] == top)
        for (int j = 1; j < 3; ++j) {
          const uint32_t o = m.indices[3 * t + size_t((k + j) % 3)];
          const float d = glm::length(m.positions[o] - m.positions[top]);
          if (d < best) best = d, nb = o;
        }
  ASSERT_NE(nb, UINT32_MAX);
  m.positions[top] = m.positions[top] + 1.6f * (m.positions[nb] - m.positions[top]);  // past its neighbour
  const size_t folded = mesh::selfIntersectingPairs(m).size();
  ASSERT_GT(folded, 0u);
  const size_t nv = m.positions.size(), nt = m.triangleCount();
  const mesh::CollapseStats cs = mesh::collapseRemainingIntersections(m, 4.0 * r.h);
  EXPECT_EQ(cs.initialPairs, folded);
  EXPECT_GE(cs.collapses, 1u);
  EXPECT_EQ(cs.remainingPairs, 0u);
  EXPECT_TRUE(mesh::selfIntersectingPairs(m).empty());
  EXPECT_EQ(m.positions.size(), nv - cs.collapses);
  EXPECT_EQ(m.triangleCount(), nt - 2 * cs.collapses);
  EXPECT_EQ(m.normals.size(), m.positions.size());
  EXPECT_EQ(m.triangleMaterial.size(), m.triangleCount());
  test::expectClosedManifoldOutward(m, "collapsed");
  EXPECT_EQ(mesh::analyzeTopology(m).euler, 2);
  // Nothing to do on a mesh without pairs: untouched.
  mesh::Mesh clean = r.mesh;
  const mesh::CollapseStats none = mesh::collapseRemainingIntersections(clean, 4.0 * r.h);
  EXPECT_EQ(none.collapses, 0u);
  EXPECT_EQ(clean.indices, r.mesh.indices);
}
