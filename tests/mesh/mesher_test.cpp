#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <glm/gtc/constants.hpp>

#include "eval/program.h"
#include "grid/level_set.h"
#include "mesh/vdb_mesher.h"
#include "sdf/scene.h"
#include "mesh_expect.h"
#include "test_util.h"

using namespace sdfkit;

namespace {
mesh::Mesh meshScene(const sdf::Scene& scene, int resolution, double* voxel = nullptr) {
  auto p = eval::compile(scene);
  grid::SampleOptions opt = grid::sampleOptionsFor(p, scene.bounds, std::nullopt, resolution);
  if (voxel) *voxel = opt.voxelSize;
  grid::LevelSet ls = grid::sample(p, opt);
  mesh::VdbMeshOptions mo;
  mo.materials = scene.materials;
  return mesh::meshVdb(ls, &p, mo);
}
}  // namespace

TEST(VdbMesher, SphereVolumeAreaClosedOutward) {
  sdf::Scene scene = sdf::parseScene(R"({"type": "sphere", "radius": 1})", "sphere");
  mesh::Mesh m = meshScene(scene, 256);
  mesh::Topology t = mesh::analyzeTopology(m);
  const double pi = glm::pi<double>();
  EXPECT_NEAR(t.signedVolume, 4.0 / 3.0 * pi, 0.005 * 4.0 / 3.0 * pi);  // positive: outward
  EXPECT_NEAR(t.area, 4.0 * pi, 0.01 * 4.0 * pi);
  EXPECT_TRUE(t.closed());
  EXPECT_TRUE(t.manifold());
  EXPECT_TRUE(t.oriented());
  EXPECT_EQ(t.components, 1u);
  EXPECT_EQ(t.euler, 2);
  EXPECT_EQ(t.degenerateTriangles, 0u);
  // Normals from the gradient point outward and agree with the position.
  for (size_t i = 0; i < m.positions.size(); i += 97)
    EXPECT_GT(glm::dot(glm::normalize(m.normals[i]), glm::normalize(m.positions[i])), 0.999f);
}

TEST(VdbMesher, EveryExampleSceneIsClosedManifoldOutward) {
  for (const std::string& name : test::catalogueScenes()) {
    sdf::Scene scene = sdf::loadSceneFile(test::scenePath(name));
    mesh::Mesh m = meshScene(scene, 96);
    EXPECT_GT(m.triangleCount(), 1000u) << name;
    test::expectClosedManifoldOutward(m, "vdb " + name);
  }
}

TEST(VdbMesher, CsgSolidHasGenusFiveAndTheRightVolume) {
  sdf::Scene scene = sdf::loadSceneFile(test::scenePath("csg.json"));
  mesh::Mesh m = meshScene(scene, 192);
  mesh::Topology t = mesh::analyzeTopology(m);
  EXPECT_EQ(t.components, 1u);
  EXPECT_EQ(t.euler, -8);  // 2 - 2g with g = 5
  // Monte Carlo volume of the analytic solid (seeded) against the mesh volume.
  auto p = eval::compile(scene);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-0.8, 0.8);
  size_t inside = 0, n = 400000;
  for (size_t i = 0; i < n; ++i) inside += p.distance(Vec3(u(rng), u(rng), u(rng))) < 0;
  double mc = double(inside) / double(n) * std::pow(1.6, 3);
  EXPECT_NEAR(t.signedVolume, mc, 0.01 * mc);
}

TEST(VdbMesher, TrianglesTakeTheDominantMaterial) {
  sdf::Scene scene = sdf::loadSceneFile(test::scenePath("materials.json"));
  mesh::Mesh m = meshScene(scene, 128);
  auto runs = mesh::materialRuns(m);
  ASSERT_EQ(runs.size(), 3u);  // red, green, blue all appear, each one contiguous run
  auto p = eval::compile(scene);
  for (size_t t = 0; t < m.triangleCount(); t += 53) {
    Vec3 c = (Vec3(m.positions[m.indices[t * 3]]) + Vec3(m.positions[m.indices[t * 3 + 1]]) +
              Vec3(m.positions[m.indices[t * 3 + 2]])) / 3.0;
    EXPECT_EQ(m.triangleMaterial[t], p.material(c));
  }
}

TEST(VdbMesher, OutputDoesNotDependOnThreadCount) {
  sdf::Scene scene = sdf::loadSceneFile(test::scenePath("showcase.json"));
  mesh::Mesh a, b;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    a = meshScene(scene, 128);
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    b = meshScene(scene, 128);
  }
  ASSERT_EQ(a.positions.size(), b.positions.size());
  EXPECT_TRUE(a.positions == b.positions);
  EXPECT_TRUE(a.indices == b.indices);
  EXPECT_TRUE(a.normals == b.normals);
  EXPECT_TRUE(a.triangleMaterial == b.triangleMaterial);
}

TEST(Topology, DetectsOpenAndNonManifoldMeshes) {
  mesh::Mesh tet;
  tet.positions = {Vec3f(0, 0, 0), Vec3f(1, 0, 0), Vec3f(0, 1, 0), Vec3f(0, 0, 1)};
  tet.indices = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  mesh::Topology t = mesh::analyzeTopology(tet);
  EXPECT_TRUE(t.closed());
  EXPECT_TRUE(t.oriented());
  EXPECT_NEAR(t.signedVolume, 1.0 / 6.0, 1e-9);
  EXPECT_EQ(t.euler, 2);
  mesh::Mesh open = tet;
  open.indices.resize(9);
  t = mesh::analyzeTopology(open);
  EXPECT_EQ(t.boundaryEdges, 3u);
  EXPECT_FALSE(t.closed());
  mesh::Mesh flipped = tet;
  std::swap(flipped.indices[0], flipped.indices[1]);
  EXPECT_EQ(mesh::analyzeTopology(flipped).misorientedEdges, 3u);
  // Two tetrahedra sharing one vertex: closed, but that vertex is not a disk.
  mesh::Mesh bow = tet;
  for (const Vec3f& p : tet.positions) bow.positions.push_back(-p + Vec3f(0, 0, 0));
  bow.positions[4] = Vec3f(0, 0, 0);
  for (size_t i = 0; i < tet.indices.size(); i += 3) {
    uint32_t v[3];
    for (int k = 0; k < 3; ++k) v[k] = tet.indices[i + k] == 0 ? 0u : tet.indices[i + k] + 4u;
    bow.indices.insert(bow.indices.end(), {v[0], v[2], v[1]});
  }
  t = mesh::analyzeTopology(bow);
  EXPECT_TRUE(t.closed());
  EXPECT_EQ(t.nonManifoldVertices, 1u);
}
