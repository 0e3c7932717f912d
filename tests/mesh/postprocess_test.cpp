#include <gtest/gtest.h>

#include <cstring>

#include "core/error.h"
#include "eval/program.h"
#include "grid/level_set.h"
#include "mesh/contour.h"
#include "mesh/postprocess.h"
#include "mesh/self_intersections.h"
#include "sdf/scene.h"
#include "test_util.h"

using namespace sdfkit;

namespace {
mesh::Mesh meshOf(const sdf::Scene& scene, const eval::Program& p, int resolution, double* h) {
  grid::SampleOptions opt = grid::sampleOptionsFor(p, scene.bounds, std::nullopt, resolution);
  *h = opt.voxelSize;
  mesh::ContourOptions co;
  co.materials = scene.materials;
  co.clipBoundsWS = opt.boundsWS;
  return mesh::contourLevelSet(grid::sample(p, opt), &p, mesh::ContourMethod::DualContouring, co);
}
}  // namespace

TEST(Decimate, KeepsTopologyAndStaysWithinTheErrorBound) {
  sdf::Scene scene = sdf::loadSceneFile(test::scenePath("materials.json"));
  auto p = eval::compile(scene);
  double h = 0;
  mesh::Mesh m = meshOf(scene, p, 64, &h);
  mesh::Topology before = mesh::analyzeTopology(m);
  const size_t runsBefore = mesh::materialRuns(m).size();
  mesh::DecimateOptions d;
  d.maxError = 0.5 * h;
  mesh::PostStats st;
  mesh::decimate(m, d, &p, &st);
  mesh::Topology after = mesh::analyzeTopology(m);
  EXPECT_LT(m.triangleCount(), st.trianglesBefore / 3);
  EXPECT_TRUE(after.closed());
  EXPECT_TRUE(after.manifold());
  EXPECT_TRUE(after.oriented());
  EXPECT_EQ(after.euler, before.euler);
  EXPECT_EQ(after.components, before.components);
  EXPECT_LE(std::abs(after.signedVolume - before.signedVolume), before.area * d.maxError);  // volume moves at most area x error
  // Decimation collapses halfedges, so kept vertices are original ones (on the surface);
  // face centroids stay within the tolerance of the implicit surface (plus the meshing error).
  double worstVertex = 0, worstCentroid = 0;
  for (const Vec3f& v : m.positions) worstVertex = std::max(worstVertex, std::abs(p.distance(Vec3(v))));
  for (size_t t = 0; t < m.triangleCount(); ++t) {
    Vec3 c = (Vec3(m.positions[m.indices[t * 3]]) + Vec3(m.positions[m.indices[t * 3 + 1]]) +
              Vec3(m.positions[m.indices[t * 3 + 2]])) / 3.0;
    worstCentroid = std::max(worstCentroid, std::abs(p.distance(c)));
  }
  EXPECT_LT(worstVertex, 0.05 * h);
  EXPECT_LT(worstCentroid, d.maxError * 1.2);
  EXPECT_EQ(mesh::materialRuns(m).size(), runsBefore);  // every material keeps triangles
  EXPECT_EQ(m.normals.size(), m.positions.size());
}

TEST(Decimate, MaxTrianglesIsHonoured) {
  sdf::Scene scene = sdf::parseScene(R"({"type": "sphere", "radius": 1})", "s");
  auto p = eval::compile(scene);
  double h = 0;
  mesh::Mesh m = meshOf(scene, p, 64, &h);
  mesh::DecimateOptions d;
  d.maxTriangles = 2000;
  mesh::decimate(m, d, &p);
  EXPECT_LE(m.triangleCount(), 2000u);
  EXPECT_GT(m.triangleCount(), 1900u);
  EXPECT_TRUE(mesh::analyzeTopology(m).closed());
  EXPECT_THROW(mesh::decimate(m, mesh::DecimateOptions{}, &p), Error);
}

// Collapses that would make triangles intersect are refused and the result is verified: an
// intersection-free input (the meshers' output) stays intersection-free, down to few triangles,
// on the twisted and showcase scenes.
TEST(Decimate, DecimationAddsNoSelfIntersections) {
  for (const char* name : {"twisted.json", "showcase.json"}) {
    sdf::Scene scene = sdf::loadSceneFile(test::scenePath(name));
    auto p = eval::compile(scene);
    double h = 0;
    mesh::Mesh m = meshOf(scene, p, 40, &h);
    ASSERT_TRUE(mesh::selfIntersectingPairs(m).empty()) << name;
    for (size_t keep : {size_t(10), size_t(0)}) {  // a triangle budget; an error bound (0.5 voxel) only
      mesh::Mesh d = m;
      mesh::DecimateOptions o;
      o.maxTriangles = keep ? m.triangleCount() / keep : 0;
      o.maxError = keep ? 0.0 : 0.5 * h;
      mesh::PostStats st;
      mesh::decimate(d, o, &p, &st);
      EXPECT_LT(d.triangleCount(), m.triangleCount()) << name;
      EXPECT_FALSE(st.decimationKeptInput) << name;
      EXPECT_TRUE(mesh::selfIntersectingPairs(d).empty()) << name << " 1/" << keep;
      const mesh::Topology t = mesh::analyzeTopology(d);
      EXPECT_TRUE(t.closed() && t.manifold() && t.oriented()) << name;
    }
  }
}

TEST(Decimate, TestingTheChosenEdgeOnlyGivesTheSameMesh) {
  // The intersection module decides a whole vertex at once (the edge the decimater keeps) instead
  // of testing every edge: the same mesh, bit for bit, with an error bound, a budget and both, on
  // flat faces (csg) and blends (showcase). Serial (OpenMesh): left out of the TSan run.
  struct Case {
    const char* scene;
    double maxErrorVoxels;
    size_t keep;  // maxTriangles = triangles / keep; 0 = none
  } cases[] = {{"csg.json", 0.5, 0}, {"showcase.json", 0.0, 8}, {"csg.json", 0.5, 12}};
  for (const Case& c : cases) {
    sdf::Scene scene = sdf::loadSceneFile(test::scenePath(c.scene));
    auto p = eval::compile(scene);
    double h = 0;
    const mesh::Mesh m = meshOf(scene, p, 28, &h);
    mesh::DecimateOptions o;
    o.maxError = c.maxErrorVoxels * h;
    o.maxTriangles = c.keep ? m.triangleCount() / c.keep : 0;
    mesh::Mesh lazy = m, eager = m;
    mesh::decimate(lazy, o, &p);
    o.testChosenEdgeOnly = false;
    mesh::decimate(eager, o, &p);
    EXPECT_LT(lazy.triangleCount(), m.triangleCount() / 2) << c.scene;
    EXPECT_EQ(lazy.indices, eager.indices) << c.scene;
    ASSERT_EQ(lazy.positions.size(), eager.positions.size()) << c.scene;
    EXPECT_EQ(std::memcmp(lazy.positions.data(), eager.positions.data(), 12 * lazy.positions.size()), 0) << c.scene;
  }
}

TEST(Clean, CollapsesZeroAreaTrianglesAndKeepsClosedness) {
  // An octahedron with one vertex duplicated onto an edge midpoint, making a zero-area sliver.
  mesh::Mesh m;
  m.positions = {Vec3f(1, 0, 0), Vec3f(-1, 0, 0), Vec3f(0, 1, 0), Vec3f(0, -1, 0), Vec3f(0, 0, 1), Vec3f(0, 0, -1)};
  m.indices = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
  mesh::Topology t0 = mesh::analyzeTopology(m);
  ASSERT_TRUE(t0.closed());
  // Split edge (0,2) at its midpoint with a new vertex 6 -> faces (0,6,4),(6,2,4),(6,0,5),(2,6,5).
  m.positions.push_back(Vec3f(0.5f, 0.5f, 0.0f));
  m.indices = {0, 6, 4, 6, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 6, 0, 5, 2, 6, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
  // Move vertex 6 onto vertex 0: the two triangles at edge (0,6) get zero area.
  m.positions[6] = m.positions[0];
  mesh::PostStats st;
  mesh::weldAndClean(m, false, &st);
  mesh::Topology t = mesh::analyzeTopology(m);
  EXPECT_EQ(t.degenerateTriangles, 0u);
  EXPECT_TRUE(t.closed());
  EXPECT_TRUE(t.manifold());
  EXPECT_EQ(t.euler, 2);
  EXPECT_GT(st.degenerateRemoved, 0u);
}

TEST(Clean, WeldMergesSoupVertices) {
  mesh::Mesh soup;  // a tetrahedron as an unindexed soup
  Vec3f v[4] = {Vec3f(0, 0, 0), Vec3f(1, 0, 0), Vec3f(0, 1, 0), Vec3f(0, 0, 1)};
  uint32_t f[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  for (int i = 0; i < 12; ++i) {
    soup.positions.push_back(v[f[i]]);
    soup.indices.push_back(uint32_t(i));
  }
  EXPECT_FALSE(mesh::analyzeTopology(soup).closed());
  mesh::PostStats st;
  mesh::weldAndClean(soup, true, &st);
  EXPECT_EQ(soup.positions.size(), 4u);
  EXPECT_EQ(st.weldedVertices, 8u);
  EXPECT_TRUE(mesh::analyzeTopology(soup).closed());
}

// Many zero-area triangles spread over a real mesh (each made by moving a vertex onto a
// neighbour): the indexed collapse must remove them all and keep the mesh closed, 2-manifold,
// oriented, with the same Euler characteristic, and drop only the vertices it collapsed.
TEST(Clean, CollapsesScatteredDegeneraciesOnARealMesh) {
  sdf::Scene scene = sdf::loadSceneFile(test::scenePath("csg.json"));
  eval::Program p = eval::compile(scene);
  double h = 0;
  mesh::Mesh m = meshOf(scene, p, 64, &h);
  const mesh::Topology before = mesh::analyzeTopology(m);
  ASSERT_TRUE(before.closed() && before.manifold());
  std::vector<uint8_t> touched(m.positions.size(), 0);
  size_t moved = 0;
  for (size_t t = 0; t < m.triangleCount() && moved < 40; t += m.triangleCount() / 53) {
    const uint32_t a = m.indices[3 * t], b = m.indices[3 * t + 1];
    if (touched[a] || touched[b]) continue;
    touched[a] = touched[b] = 1;
    m.positions[b] = m.positions[a];
    ++moved;
  }
  ASSERT_GE(moved, 30u);
  EXPECT_GT(mesh::analyzeTopology(m).degenerateTriangles, 0u);
  const size_t verticesBefore = m.positions.size();
  mesh::PostStats st;
  mesh::weldAndClean(m, false, &st);
  const mesh::Topology after = mesh::analyzeTopology(m);
  EXPECT_EQ(after.degenerateTriangles, 0u);
  EXPECT_TRUE(after.closed());
  EXPECT_TRUE(after.manifold());
  EXPECT_EQ(after.misorientedEdges, 0u);
  EXPECT_EQ(after.euler, before.euler);
  EXPECT_EQ(m.positions.size() + st.degenerateRemoved, verticesBefore);  // one vertex per collapse
  EXPECT_EQ(m.triangleMaterial.size(), m.triangleCount());
}
