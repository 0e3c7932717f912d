// Tiled meshing through the C++ API (pipeline/tiles.h): tilings welded equal the untiled mesh
// exactly (the same triangles, the same vertex positions bit for bit), the merged mesh is closed
// and 2-manifold, tiles partition the lattice, and bad tile options are refused.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <random>

#include "mesh_expect.h"
#include "pipeline/pipeline.h"
#include "core/error.h"
#include "pipeline/tiles.h"
#include "test_util.h"

using namespace sdfkit;

namespace {

using Tri = std::array<uint32_t, 9>;

/// The triangles as position bit patterns, each rotated to start at its smallest corner (the
/// orientation kept), sorted: two meshes with the same triangles give equal lists.
std::vector<Tri> canonicalTriangles(const mesh::Mesh& m) {
  std::vector<Tri> out;
  out.reserve(m.triangleCount());
  for (size_t t = 0; t < m.triangleCount(); ++t) {
    std::array<std::array<uint32_t, 3>, 3> c;
    for (int k = 0; k < 3; ++k) std::memcpy(c[size_t(k)].data(), &m.positions[m.indices[3 * t + size_t(k)]], 12);
    const size_t first = size_t(std::min_element(c.begin(), c.end()) - c.begin());
    Tri tri;
    for (size_t k = 0; k < 3; ++k)
      for (size_t a = 0; a < 3; ++a) tri[3 * k + a] = c[(first + k) % 3][a];
    out.push_back(tri);
  }
  std::sort(out.begin(), out.end());
  return out;
}

mesh::Mesh tiledMesh(const Scene& scene, const eval::Program& program, const MeshOptions& o, std::array<int, 3> counts) {
  TileOptions t;
  t.tiles = counts;
  const TilePlan plan = planTiles(scene, program, o, t);
  TileMerger merger(plan);
  for (size_t i = 0; i < plan.size(); ++i) merger.add(meshTile(scene, program, plan, i, o).mesh);
  return merger.take();
}

void expectTilingsEqualUntiled(const std::string& sceneName, MeshMethod method, int resolution) {
  const Scene scene = loadScene(test::scenePath(sceneName));
  const eval::Program program = eval::compile(scene);
  MeshOptions o;
  o.method = method;
  o.resolution = resolution;
  o.clean = false;  // compare the meshers' output itself (tiles are never cleaned)
  const mesh::Mesh whole = meshScene(scene, program, o).mesh;
  ASSERT_GT(whole.triangleCount(), 1000u);
  const std::vector<Tri> expected = canonicalTriangles(whole);
  const mesh::Topology wholeTopo = mesh::analyzeTopology(whole);
  for (std::array<int, 3> counts : {std::array<int, 3>{2, 2, 2}, std::array<int, 3>{3, 1, 2}}) {
    SCOPED_TRACE(sceneName + " " + methodName(method) + " tiles " + std::to_string(counts[0]) + "x" +
                 std::to_string(counts[1]) + "x" + std::to_string(counts[2]));
    const mesh::Mesh merged = tiledMesh(scene, program, o, counts);
    EXPECT_EQ(merged.triangleCount(), whole.triangleCount());
    EXPECT_EQ(merged.vertexCount(), whole.vertexCount());  // every shared vertex welded, no other
    EXPECT_TRUE(canonicalTriangles(merged) == expected) << "the welded tiles differ from the untiled mesh";
    const mesh::Topology topo = mesh::analyzeTopology(merged);
    EXPECT_TRUE(topo.closed()) << topo.boundaryEdges << " boundary edges";
    EXPECT_TRUE(topo.manifold());
    EXPECT_TRUE(topo.oriented());
    // vdb's raw output has zero-area triangles (the clean step collapses them): as many as untiled.
    EXPECT_EQ(topo.degenerateTriangles, wholeTopo.degenerateTriangles);
    if (method != MeshMethod::Vdb) {
      EXPECT_EQ(topo.degenerateTriangles, 0u);
    }
  }
}

}  // namespace

TEST(Tiles, CsgDcTilingsEqualTheUntiledMesh) { expectTilingsEqualUntiled("csg.json", MeshMethod::DualContouring, 96); }
TEST(Tiles, GyroidDcTilingsEqualTheUntiledMesh) { expectTilingsEqualUntiled("gyroid.json", MeshMethod::DualContouring, 80); }
TEST(Tiles, ShowcaseDcTilingsEqualTheUntiledMesh) { expectTilingsEqualUntiled("showcase.json", MeshMethod::DualContouring, 96); }
TEST(Tiles, CsgMcTilingsEqualTheUntiledMesh) { expectTilingsEqualUntiled("csg.json", MeshMethod::MarchingCubes, 96); }
TEST(Tiles, GyroidMcTilingsEqualTheUntiledMesh) { expectTilingsEqualUntiled("gyroid.json", MeshMethod::MarchingCubes, 64); }
TEST(Tiles, ShowcaseVdbTilingsEqualTheUntiledMesh) { expectTilingsEqualUntiled("showcase.json", MeshMethod::Vdb, 96); }
TEST(Tiles, CsgVdbTilingsEqualTheUntiledMesh) { expectTilingsEqualUntiled("csg.json", MeshMethod::Vdb, 96); }

// The owned boxes partition space: every point belongs to exactly one tile, points on the cut
// planes included; the cuts cover the lattice in increasing order.
TEST(Tiles, EveryPointBelongsToExactlyOneTile) {
  const Scene scene = loadScene(test::scenePath("showcase.json"));
  const eval::Program program = eval::compile(scene);
  MeshOptions o;
  o.resolution = 70;
  TileOptions t;
  t.tiles = std::array<int, 3>{3, 2, 5};
  const TilePlan plan = planTiles(scene, program, o, t);
  ASSERT_EQ(plan.size(), 30u);
  for (size_t a = 0; a < 3; ++a) {
    ASSERT_EQ(plan.cuts[a].size(), size_t(plan.counts[a]) + 1);
    EXPECT_EQ(plan.cuts[a].front(), plan.lattice.min[a]);
    EXPECT_EQ(plan.cuts[a].back(), plan.lattice.max[a]);
    for (size_t i = 0; i + 1 < plan.cuts[a].size(); ++i) EXPECT_LT(plan.cuts[a][i], plan.cuts[a][i + 1]);
  }
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Vec3> points;
  const Aabb big = plan.boundsWS.expanded(0.5);
  for (int i = 0; i < 3000; ++i) {
    Vec3 p = big.center() + 0.5 * big.size() * Vec3(u(rng), u(rng), u(rng));
    if (i % 3 == 0) p.x = double(plan.cuts[0][1 + size_t(i) % 2]) * plan.voxelSize;  // on a cut plane
    if (i % 5 == 0) p.z = double(plan.cuts[2][1 + size_t(i) % 4]) * plan.voxelSize;
    points.push_back(p);
  }
  for (const Vec3& p : points) {
    int owners = 0;
    for (size_t i = 0; i < plan.size(); ++i) owners += plan.owns(plan.tile(i), p) ? 1 : 0;
    EXPECT_EQ(owners, 1) << p.x << " " << p.y << " " << p.z;
  }
  // Sampled boxes contain the owned cells and the margin.
  const Tile mid = plan.tile(plan.size() / 2);
  for (size_t a = 0; a < 3; ++a) {
    EXPECT_LE(mid.sampled.min[a], mid.owned.min[a] - (mid.cell[a] > 0 ? plan.marginVoxels : 0));
    EXPECT_GE(mid.sampled.max[a], mid.owned.max[a] + (mid.cell[a] + 1 < plan.counts[a] ? plan.marginVoxels : 0));
  }
}

// A tile size gives ceil(cells / size) tiles per axis, each at most that many cells wide.
TEST(Tiles, TileSizeCutsTheLatticeIntoTilesOfAtMostThatSize) {
  const Scene scene = loadScene(test::scenePath("csg.json"));
  const eval::Program program = eval::compile(scene);
  MeshOptions o;
  o.resolution = 100;
  TileOptions t;
  t.tileSize = 32;
  const TilePlan plan = planTiles(scene, program, o, t);
  for (size_t a = 0; a < 3; ++a) {
    const int cells = plan.lattice.max[a] - plan.lattice.min[a];
    EXPECT_EQ(plan.counts[a], (cells + 31) / 32);
    for (size_t i = 0; i + 1 < plan.cuts[a].size(); ++i) EXPECT_LE(plan.cuts[a][i + 1] - plan.cuts[a][i], 32);
  }
}

// Two distinct vertices of one part at the same position stay two; a vertex shared by parts is
// welded once per part.
TEST(Tiles, MergerWeldsAcrossPartsOnly) {
  TilePlan plan;
  plan.voxelSize = 1.0;
  plan.counts = {2, 1, 1};
  plan.cuts = {std::vector<int>{0, 10, 20}, std::vector<int>{0, 10}, std::vector<int>{0, 10}};
  mesh::Mesh a;
  a.positions = {Vec3f(10, 1, 1), Vec3f(10, 1, 1), Vec3f(9, 2, 1)};
  a.indices = {0, 1, 2};
  mesh::Mesh b;
  b.positions = {Vec3f(10, 1, 1), Vec3f(10, 1, 1), Vec3f(11, 2, 1)};
  b.indices = {0, 1, 2};
  TileMerger m(plan);
  m.add(a);
  m.add(b);
  EXPECT_EQ(m.weldedVertices(), 2u);
  const mesh::Mesh out = m.take();
  EXPECT_EQ(out.vertexCount(), 4u);
  EXPECT_EQ(out.triangleCount(), 2u);
}

TEST(Tiles, BadTileOptionsAreRefusedByName) {
  MeshOptions o;
  auto message = [&](const TileOptions& t) {
    try {
      validateTileOptions(t, o);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  TileOptions t;
  EXPECT_EQ(message(t), "tiles: expected tiles (NX, NY, NZ) or tile_size");
  t.tiles = std::array<int, 3>{2, 0, 1};
  EXPECT_EQ(message(t), "tiles: expected three tile counts in [1, 1024], got 0");
  t.tiles.reset();
  t.tileSize = 8;
  EXPECT_EQ(message(t), "tile_size: expected at least 16 cells per tile side");
  t.tileSize = 64;
  o.maxTriangles = 1000;
  EXPECT_NE(message(t).find("decimate: decimation is not available with tiles"), std::string::npos) << message(t);
  o.maxTriangles = 0;
  o.method = MeshMethod::Vdb;
  o.adaptivity = 0.5;
  EXPECT_NE(message(t).find("adaptivity: tiles need adaptivity 0"), std::string::npos) << message(t);
}

// Balanced assignment: every tile to exactly one worker, and the same on every call.
TEST(Tiles, AssignmentCoversEveryTileOnceAndIsDeterministic) {
  const Scene scene = loadScene(test::scenePath("gyroid.json"));
  const eval::Program program = eval::compile(scene);
  MeshOptions o;
  o.resolution = 128;
  TileOptions t;
  t.tiles = std::array<int, 3>{3, 3, 2};
  const TilePlan plan = planTiles(scene, program, o, t);
  const auto a = assignTiles(program, plan, 4), b = assignTiles(program, plan, 4);
  EXPECT_EQ(a, b);
  std::vector<int> seen(plan.size(), 0);
  for (const auto& w : a)
    for (size_t i : w) seen[i]++;
  for (int s : seen) EXPECT_EQ(s, 1);
  for (const auto& w : a) EXPECT_FALSE(w.empty());
}
