// The meshes users get (pipeline::meshScene: sampled, meshed, cleaned) are free of
// self-intersections on every example scene at 64, 128 and 256, counted independently by CGAL's
// PMP::self_intersections (validate::analyzeTopology), closed and 2-manifold after welding by
// position, with no two vertices at one position. One ctest test per scene, method and resolution,
// so that they run in parallel.
#include <gtest/gtest.h>

#include <cctype>
#include <cstdio>
#include <algorithm>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <tuple>

#include <tbb/task_arena.h>

#include "core/error.h"
#include "eval/program.h"
#include "mesh/contour.h"
#include "mesh/postprocess.h"
#include "mesh/self_intersections.h"
#include "pipeline/pipeline.h"
#include "sdf/scene.h"
#include "mesh_fixtures.h"
#include "random_scenes.h"
#include "test_util.h"
#include "validate/validate.h"

using namespace sdfkit;

namespace {

/// A dc mesh as the mesher makes it before its repair (so that there are pairs to find), and the
/// voxel size it was sampled at.
mesh::Mesh unrepairedDcMesh(const sdf::Scene& scene, const eval::Program& program, const SampleOptions& so, double* h) {
  Sampled s = sample(scene, program, so);
  mesh::ContourOptions co;
  co.repairIntersections = false;
  co.clipBoundsWS = s.report.boundsWS;
  *h = s.report.voxelSize;
  return mesh::contourLevelSet(std::move(s.levelSet), &program, mesh::ContourMethod::DualContouring, co);
}

/// The same pairs in the same order; else the first difference.
::testing::AssertionResult samePairs(const std::vector<mesh::TrianglePair>& a, const std::vector<mesh::TrianglePair>& b) {
  if (a.size() != b.size()) return ::testing::AssertionFailure() << a.size() << " pairs against " << b.size();
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i].a != b[i].a || a[i].b != b[i].b)
      return ::testing::AssertionFailure() << "pair " << i << ": (" << a[i].a << ", " << a[i].b << ") against ("
                                           << b[i].a << ", " << b[i].b << ")";
  return ::testing::AssertionSuccess();
}

/// The meshing guarantee (docs/meshing.md) on a mesh as users get it: no self-intersecting pairs
/// (CGAL) or degenerate triangles; closed, 2-manifold, oriented and outward after welding by
/// position; no two vertices at one position. Returns CGAL's report for further checks.
validate::TopologyReport expectTheGuarantee(const mesh::Mesh& m, const std::string& what) {
  const validate::TopologyReport t = validate::analyzeTopology(m);
  EXPECT_EQ(t.selfIntersections, 0u) << what;
  EXPECT_EQ(t.degenerateTriangles, 0u) << what;
  size_t distinct = 0;
  const mesh::Topology w = mesh::analyzeTopology(test::weldedByPosition(m, &distinct));
  EXPECT_EQ(distinct, m.positions.size()) << what << ": coincident vertices";
  EXPECT_TRUE(w.closed()) << what;
  EXPECT_TRUE(w.manifold()) << what;
  EXPECT_TRUE(w.oriented()) << what;
  EXPECT_GT(w.signedVolume, 0.0) << what;
  return t;
}

/// A random tree's scene, or none when the reader or the compiler refuses it (e.g. a repetition
/// cell smaller than its child).
std::optional<sdf::Scene> validTree(const std::string& json) {
  try {
    sdf::Scene scene = sdf::parseScene(json, "random.json");
    (void)eval::compile(scene);
    return scene;
  } catch (const Error&) {
    return std::nullopt;
  }
}

using Case = std::tuple<std::string, std::string, int>;  // scene, method, resolution

class IntersectionFree : public ::testing::TestWithParam<Case> {};

TEST_P(IntersectionFree, ClosedManifoldAfterWeldingNoCoincidentVertices) {
  const auto& [name, method, resolution] = GetParam();
  const std::string what = name + " " + method + " @" + std::to_string(resolution);
  MeshOptions o;
  o.method = parseMeshMethod(method);
  o.resolution = resolution;
  MeshResult r = meshScene(sdfkit::loadScene(test::scenePath(name)), o);
  ASSERT_GT(r.mesh.triangleCount(), 0u) << what;
  const validate::TopologyReport t = expectTheGuarantee(r.mesh, what);
  // The repair's own count of what it could not remove agrees with CGAL's.
  EXPECT_EQ(t.selfIntersections, r.report.contour->remainingIntersections) << what;
}

std::vector<Case> cases() {
  std::vector<Case> out;
  for (const std::string& name : test::exampleScenes())
    for (const char* method : {"dc", "mc"})
      for (int res : {64, 128, 256}) {
        // The city (4 M triangles at 512) at lower resolutions: 48, 96, 160.
        if (name == "city.json") res = res == 64 ? 48 : res == 128 ? 96 : 160;
        out.emplace_back(name, method, res);
      }
  return out;
}

std::string caseName(const ::testing::TestParamInfo<Case>& info) {
  std::string n = std::get<0>(info.param);
  n = n.substr(0, n.find('.'));
  for (char& c : n)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';  // gtest names: letters, digits, '_'
  return n + "_" + std::get<1>(info.param) + "_" + std::to_string(std::get<2>(info.param));
}

INSTANTIATE_TEST_SUITE_P(ExampleScenes, IntersectionFree, ::testing::ValuesIn(cases()), caseName);

// Random scene trees (tests/common/random_scenes.h: every analytic node type, nested, sometimes
// clipped by bounds that cut the model or joined to an unbounded sheet, plane or cylinder): the
// same guarantees as the example scenes, for dc (two trees in three) and mc at resolutions 32 to
// 72, some decimated or reduced to a triangle budget. Eight batches of six trees, one ctest test
// each. 773 trees of an earlier version of the generator (sdfkit mesh with --topology and
// --self-intersections, tiles and decimation included) found nothing before this test was written.
class RandomTrees : public ::testing::TestWithParam<int> {};

TEST_P(RandomTrees, IntersectionFreeClosedManifold) {
  const int batch = GetParam();
  test::RandomScenes scenes(uint32_t(1000 + batch));
  int meshed = 0;
  size_t repaired = 0;
  for (int i = 0; i < 6; ++i) {
    const std::string json = scenes.next();
    const std::optional<sdf::Scene> scene = validTree(json);
    if (!scene) continue;
    MeshOptions o;
    o.method = i % 3 == 2 ? MeshMethod::MarchingCubes : MeshMethod::DualContouring;
    o.resolution = 32 + (13 * i + 7 * batch) % 41;
    if (i == 3) o.decimate = Length::inVoxels(0.5);
    if (i == 4 && batch % 2 == 0) o.maxTriangles = 1500;
    const std::string what = "batch " + std::to_string(batch) + " tree " + std::to_string(i) + " @" +
                             std::to_string(*o.resolution) + ": " + json;
    MeshResult r;
    try {
      r = meshScene(*scene, o);
    } catch (const Error& e) {
      // only an empty scene (an intersection of shapes that do not overlap) may be refused
      ASSERT_NE(std::string(e.what()).find("the scene is empty"), std::string::npos) << what << ": " << e.what();
      continue;
    }
    if (r.mesh.triangleCount() == 0) continue;  // bounds that miss the model
    ++meshed;
    if (r.report.contour) repaired += r.report.contour->intersectingPairs;
    expectTheGuarantee(r.mesh, what);
  }
  std::printf("[ random   ] batch %d: %d of 6 trees meshed, %zu intersecting pairs repaired\n", batch, meshed, repaired);
  EXPECT_GE(meshed, 3);
}

INSTANTIATE_TEST_SUITE_P(Batches, RandomTrees, ::testing::Range(0, 8));

/// Bitwise equality of two meshes' arrays (floats compared as bits, so -0 and NaN count).
::testing::AssertionResult sameBits(const mesh::Mesh& a, const mesh::Mesh& b) {
  auto bytes = [](const auto& v) { return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(v[0])); };
  if (bytes(a.positions) != bytes(b.positions)) return ::testing::AssertionFailure() << "positions differ";
  if (bytes(a.normals) != bytes(b.normals)) return ::testing::AssertionFailure() << "normals differ";
  if (bytes(a.indices) != bytes(b.indices)) return ::testing::AssertionFailure() << "indices differ";
  if (bytes(a.triangleMaterial) != bytes(b.triangleMaterial)) return ::testing::AssertionFailure() << "materials differ";
  if (bytes(a.colors) != bytes(b.colors)) return ::testing::AssertionFailure() << "colours differ";
  return ::testing::AssertionSuccess();
}

// The same random trees give the same mesh, bit for bit, on one thread and on all: every mesher,
// with decimation, a triangle budget, vertex colours and welding on some (200 random cases of
// sdfkit mesh and render, every format and tracer, found no difference before this test).
TEST(RandomTrees, SameMeshWhateverTheThreadCount) {
  test::RandomScenes scenes(2000);
  int compared = 0;
  for (int i = 0; i < 12; ++i) {
    const std::string json = scenes.next();
    const std::optional<sdf::Scene> scene = validTree(json);
    if (!scene) continue;
    MeshOptions o;
    o.method = i % 3 == 0 ? MeshMethod::DualContouring : i % 3 == 1 ? MeshMethod::MarchingCubes : MeshMethod::Vdb;
    o.resolution = 24 + (11 * i) % 33;
    if (i % 4 == 1) o.decimate = Length::inVoxels(0.5);
    if (i % 4 == 2) o.maxTriangles = 1200;
    if (i % 4 == 3) o.vertexColors = true, o.weld = true;
    MeshResult one, all;
    try {
      o.threads = 1;
      one = meshScene(*scene, o);
      o.threads = 0;
      all = meshScene(*scene, o);
    } catch (const Error& e) {
      ASSERT_NE(std::string(e.what()).find("the scene is empty"), std::string::npos) << e.what() << ": " << json;
      continue;
    }
    ++compared;
    EXPECT_TRUE(sameBits(one.mesh, all.mesh)) << "tree " << i << " (" << one.mesh.triangleCount() << " and "
                                              << all.mesh.triangleCount() << " triangles): " << json;
  }
  std::printf("[ random   ] %d trees meshed on one thread and on all\n", compared);
  EXPECT_GE(compared, 8);
}

// The lattice certificate (mesh/self_intersections.h) finds exactly the pairs the general index
// finds, on dc meshes before their repair (so that there are pairs to find): every example scene
// but the city at 64 and 96, with band half widths 1 (as sdfkit mesh samples) and 3.
TEST(LatticeCheck, FindsTheSamePairsAsTheIndexOnUnrepairedDcMeshes) {
  size_t pairs = 0, uncertified = 0, triangles = 0;
  for (const std::string& name : test::exampleScenes()) {
    if (name == "city.json") continue;
    const sdf::Scene scene = sdfkit::loadScene(test::scenePath(name));
    const eval::Program program = eval::compile(scene);
    for (int res : {64, 96})
      for (double hw : {1.0, 3.0}) {
        SampleOptions so;
        so.resolution = res;
        so.halfWidth = hw;
        double h = 0.0;
        const mesh::Mesh m = unrepairedDcMesh(scene, program, so, &h);
        mesh::LatticeCheckStats ls;
        const std::vector<mesh::TrianglePair> a = mesh::selfIntersectingPairsOnLattice(m, h, &ls);
        const std::string what = name + " @" + std::to_string(res) + " hw " + std::to_string(hw);
        ASSERT_TRUE(samePairs(a, mesh::selfIntersectingPairs(m))) << what;
        pairs += a.size(), uncertified += ls.uncertifiedTriangles, triangles += m.triangleCount();
      }
  }
  EXPECT_GT(pairs, 100u);  // there was something to find
  std::printf("lattice check: %zu pairs, %zu of %zu triangles uncertified\n", pairs, uncertified, triangles);
}

// The incidence the check and the repair share (mesh/self_intersections.h): each vertex's corners
// in triangle order, the same lists on 1, 2 and 3 threads, against a plain count. The mesh is
// large enough (600,000 corners) to be split into parts; random corners, some vertices unused.
TEST(VertexCorners, EveryVertexsCornersInTriangleOrderWhateverTheThreadCount) {
  mesh::Mesh m;
  const uint32_t nv = 70000;
  m.positions.assign(nv, Vec3f(0.0f));
  std::mt19937 rng(7);
  std::uniform_int_distribution<uint32_t> pick(0, nv - 1000);  // the last 999 vertices unused
  for (int c = 0; c < 600000; ++c) m.indices.push_back(pick(rng));
  std::vector<std::vector<uint32_t>> expected(nv);
  for (size_t c = 0; c < m.indices.size(); ++c) expected[m.indices[c]].push_back(uint32_t(c));
  for (int threads : {1, 2, 3}) {
    tbb::task_arena arena(threads);
    mesh::VertexCorners vc;
    arena.execute([&] { vc = mesh::VertexCorners(m); });
    ASSERT_EQ(vc.start.size(), size_t(nv) + 1) << threads;
    ASSERT_EQ(vc.start.back(), m.indices.size()) << threads;
    for (uint32_t v = 0; v < nv; ++v) {
      const std::vector<uint32_t> got(vc.corner.begin() + vc.start[v], vc.corner.begin() + vc.start[v + 1]);
      ASSERT_EQ(got, expected[v]) << "vertex " << v << " on " << threads << " threads";
    }
  }
}

// The lattice covers cell coordinates in (-2^20, 2^20) on each axis: a mesh 900,000 cells from
// the origin (a scene far from it, or a fine voxel size) is certified as it is at the origin,
// not left to the whole-mesh index. The translation is by whole cells of a power-of-two size,
// which keeps every vertex in its cell (floats there are multiples of 2^-9, the cell faces
// multiples of 2^-5); the mesh is first rounded as far away, so the two are the same shape.
TEST(LatticeCheck, CertifiesFarFromTheOriginAsAtIt) {
  const sdf::Scene scene = sdfkit::loadScene(test::scenePath("showcase.json"));
  const eval::Program program = eval::compile(scene);
  SampleOptions so;
  so.voxelSize = 1.0 / 32.0;
  double h = 0.0;
  mesh::Mesh m = unrepairedDcMesh(scene, program, so, &h);
  ASSERT_EQ(h, 1.0 / 32.0);
  const Vec3f offset(float(900000 * h), float(-900000 * h), float(524000 * h));
  for (Vec3f& p : m.positions) p = (p + offset) - offset;  // (exact: both are multiples of 2^-9)
  mesh::LatticeCheckStats near;
  const std::vector<mesh::TrianglePair> nearPairs = mesh::selfIntersectingPairsOnLattice(m, h, &near);
  EXPECT_GT(nearPairs.size(), 0u);  // unrepaired: there is something to find
  for (Vec3f& p : m.positions) p += offset;
  mesh::LatticeCheckStats far;
  const std::vector<mesh::TrianglePair> a = mesh::selfIntersectingPairsOnLattice(m, h, &far);
  EXPECT_FALSE(far.fellBack);
  EXPECT_EQ(far.uncertifiedTriangles, near.uncertifiedTriangles);
  EXPECT_LT(far.uncertifiedTriangles, m.triangleCount() / 4);
  ASSERT_TRUE(samePairs(a, mesh::selfIntersectingPairs(m)));
  ASSERT_TRUE(samePairs(a, nearPairs));
  std::printf("far from the origin: %zu of %zu triangles uncertified, %zu pairs (at the origin the same)\n",
              far.uncertifiedTriangles, m.triangleCount(), a.size());
}

// TriangleIndex::pairsOf after the kinds of change a repair makes, against a fresh index of the
// changed mesh: vertices moved (their triangles added to a Changed), corners replaced (flips),
// triangles larger than a cell before indexing (the size levels) and after (a Changed's list),
// and vertices moved without being filed again, covered by the margin.
TEST(TriangleIndex, PairsOfAfterMovesFlipsAndLargeTriangles) {
  const sdf::Scene scene = sdfkit::loadScene(test::scenePath("gyroid.json"));
  const eval::Program program = eval::compile(scene);
  SampleOptions so;
  so.resolution = 48;
  double h = 0.0;
  mesh::Mesh m = unrepairedDcMesh(scene, program, so, &h);
  const size_t nv = m.positions.size(), nt = m.triangleCount();
  ASSERT_GT(nt, 10000u);
  std::mt19937 rng(7);
  auto vertex = [&] { return uint32_t(std::uniform_int_distribution<size_t>(0, nv - 1)(rng)); };
  auto triangle = [&] { return uint32_t(std::uniform_int_distribution<size_t>(0, nt - 1)(rng)); };
  auto distinct = [&](uint32_t t) {
    const uint32_t* v = &m.indices[3 * size_t(t)];
    return v[0] != v[1] && v[1] != v[2] && v[0] != v[2];
  };
  // Large triangles before indexing: one corner replaced by a vertex anywhere.
  for (int i = 0; i < 200; ++i) {
    const uint32_t t = triangle();
    const uint32_t keep = m.indices[3 * size_t(t)];
    m.indices[3 * size_t(t)] = vertex();
    if (!distinct(t)) m.indices[3 * size_t(t)] = keep;
  }
  const mesh::TriangleIndex index(m);
  mesh::TriangleIndex::Changed changed(index);
  std::vector<std::vector<uint32_t>> around(nv);
  for (size_t t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k) around[m.indices[3 * t + size_t(k)]].push_back(uint32_t(t));
  std::uniform_real_distribution<float> offset(float(-1.5 * h), float(1.5 * h));
  for (int i = 0; i < 3000; ++i) {  // moves, each filed again
    const uint32_t v = vertex();
    m.positions[v] += Vec3f(offset(rng), offset(rng), offset(rng));
    for (uint32_t t : around[v]) changed.add(m, t);
  }
  for (int i = 0; i < 500; ++i) {  // corners replaced: by a nearby vertex, or (1 in 5) any vertex
    const uint32_t t = triangle();
    const int k = int(rng() % 3);
    const uint32_t keep = m.indices[3 * size_t(t) + size_t(k)];
    const uint32_t u = i % 5 == 0 ? vertex() : m.indices[3 * size_t(around[keep][rng() % around[keep].size()]) + rng() % 3];
    m.indices[3 * size_t(t) + size_t(k)] = u;
    if (!distinct(t)) {
      m.indices[3 * size_t(t) + size_t(k)] = keep;
      continue;
    }
    changed.add(m, t);
  }
  std::vector<uint32_t> all(nt);
  for (size_t t = 0; t < nt; ++t) all[t] = uint32_t(t);
  const std::vector<mesh::TrianglePair> expected = mesh::selfIntersectingPairs(m);
  EXPECT_GT(expected.size(), 1000u);  // the changes made many
  EXPECT_TRUE(samePairs(index.pairsOf(m, all, changed, 0.0), expected));
  // A vertex moved again without being filed again (as the repair's trial moves): the margin
  // covers it. Expected: a fresh index of the mesh. Large trial moves (up to 4 voxels, so that the
  // vertex's own fan folds) of any vertex; and small ones (up to 3/4 voxel) of vertices moved far
  // (up to 6 voxels) and filed again first, whose triangles are filed near where they are now
  // only in the Changed.
  std::vector<uint32_t> movedFar;
  std::uniform_real_distribution<float> farOffset(float(-6.0 * h), float(6.0 * h));
  for (int i = 0; i < 300; ++i) {
    const uint32_t v = vertex();
    m.positions[v] += Vec3f(farOffset(rng), farOffset(rng), farOffset(rng));
    for (size_t t = 0; t < nt; ++t)
      if (m.indices[3 * t] == v || m.indices[3 * t + 1] == v || m.indices[3 * t + 2] == v) changed.add(m, uint32_t(t));
    movedFar.push_back(v);
  }
  std::uniform_real_distribution<float> large(float(-4.0 * h), float(4.0 * h)), small(float(-0.75 * h), float(0.75 * h));
  size_t checked = 0;
  for (int i = 0; i < 400; ++i) {
    const bool trialOfFar = i % 2 == 1;
    const uint32_t v = trialOfFar ? movedFar[size_t(i / 2) % movedFar.size()] : vertex();
    auto& dist = trialOfFar ? small : large;
    const Vec3f d(dist(rng), dist(rng), dist(rng)), keep = m.positions[v];
    m.positions[v] += d;
    std::vector<uint32_t> only;
    for (size_t t = 0; t < nt; ++t)
      if (m.indices[3 * t] == v || m.indices[3 * t + 1] == v || m.indices[3 * t + 2] == v) only.push_back(uint32_t(t));
    const mesh::TriangleIndex fresh(m);
    const std::vector<mesh::TrianglePair> want = fresh.pairsOf(m, only, mesh::TriangleIndex::Changed(fresh), 0.0);
    EXPECT_TRUE(samePairs(index.pairsOf(m, only, changed, 2.0 * double(glm::length(d))), want)) << "vertex " << v;
    checked += want.size();
    m.positions[v] = keep;
  }
  std::printf("pairsOf: %zu pairs after the changes, %zu around the unfiled trial moves\n", expected.size(), checked);
}

// The same certificate against CGAL's own count (PMP::self_intersections, through
// validate::analyzeTopology) on unrepaired dc meshes of scenes with many pairs, at resolutions the
// test above does not use, and against the general index pair by pair. The certificate takes the
// triangle across a link edge from the polygon pass's order (the neighbour written next to it),
// so this also checks that a mesh in that order is what it sees.
TEST(LatticeCheck, AgreesWithCgalOnUnrepairedDcMeshes) {
  size_t pairs = 0, meshes = 0;
  for (const std::string name : {"gyroid.json", "showcase.json", "mandelbulb.json", "twisted.json", "materials.json"}) {
    const sdf::Scene scene = sdfkit::loadScene(test::scenePath(name));
    const eval::Program program = eval::compile(scene);
    for (int res : {56, 112}) {
      SampleOptions so;
      so.resolution = res;
      double h = 0.0;
      mesh::Mesh m = unrepairedDcMesh(scene, program, so, &h);
      // Zero-area triangles removed (as sdfkit mesh does after the mesher): CGAL counts the faces
      // touching along a degenerate one where the check has one entry (t, t). Collapses keep
      // positions, so the vertices stay in their cells; the order changes only where they were.
      mesh::weldAndClean(m, false);
      const std::string what = name + " @" + std::to_string(res);
      mesh::LatticeCheckStats ls;
      const std::vector<mesh::TrianglePair> a = mesh::selfIntersectingPairsOnLattice(m, h, &ls);
      // The fractal's crumbs leave too much uncertified: the check falls back to the index there.
      if (name != "mandelbulb.json") {
        EXPECT_FALSE(ls.fellBack) << what;
      }
      validate::TopologyOptions to;
      to.maxSelfIntersections = 10000000;
      const validate::TopologyReport t = validate::analyzeTopology(m, to);
      ASSERT_TRUE(t.polygonMesh) << what;  // CGAL counted the mesh as given
      ASSERT_FALSE(t.selfIntersectionsCapped) << what;
      EXPECT_EQ(t.degenerateTriangles, 0u) << what;
      EXPECT_EQ(a.size(), t.selfIntersections) << what;
      ASSERT_TRUE(samePairs(a, mesh::selfIntersectingPairs(m))) << what;
      pairs += a.size(), ++meshes;
    }
  }
  EXPECT_GT(pairs, 100u);
  std::printf("lattice check against CGAL: %zu pairs on %zu meshes\n", pairs, meshes);
}

}  // namespace

namespace {

// Exact 2D predicates on small integers, the reference for triangles in a plane.
struct I2 {
  int64_t x, y;
};
int64_t orient(const I2& a, const I2& b, const I2& c) { return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x); }
int sgn(int64_t v) { return (v > 0) - (v < 0); }
bool onSegment(const I2& p, const I2& q, const I2& r) {  // r on the closed segment p q (given collinear)
  return std::min(p.x, q.x) <= r.x && r.x <= std::max(p.x, q.x) && std::min(p.y, q.y) <= r.y && r.y <= std::max(p.y, q.y);
}
bool segmentsMeet(const I2& p, const I2& q, const I2& r, const I2& s) {
  const int d1 = sgn(orient(r, s, p)), d2 = sgn(orient(r, s, q)), d3 = sgn(orient(p, q, r)), d4 = sgn(orient(p, q, s));
  if (d1 * d2 < 0 && d3 * d4 < 0) return true;
  return (d1 == 0 && onSegment(r, s, p)) || (d2 == 0 && onSegment(r, s, q)) || (d3 == 0 && onSegment(p, q, r)) ||
         (d4 == 0 && onSegment(p, q, s));
}
bool insideTriangle(const I2& p, const I2 t[3]) {  // closed
  const int s0 = sgn(orient(t[0], t[1], p)), s1 = sgn(orient(t[1], t[2], p)), s2 = sgn(orient(t[2], t[0], p));
  return !((s0 < 0 || s1 < 0 || s2 < 0) && (s0 > 0 || s1 > 0 || s2 > 0));
}
bool segmentMeetsTriangle(const I2& p, const I2& q, const I2 t[3]) {
  return insideTriangle(p, t) || insideTriangle(q, t) || segmentsMeet(p, q, t[0], t[1]) || segmentsMeet(p, q, t[1], t[2]) ||
         segmentsMeet(p, q, t[2], t[0]);
}

}  // namespace

// Two triangles sharing one corner in a plane (the flat fans decimation ranks by the thousand:
// the planes of csg's faces are parallel to coordinate planes, where CGAL's coplanar filters
// fail and its exact arithmetic took a third of a decimation's time): trianglesIntersect against
// exact integer geometry, in the planes z = 3, x = -2 and x + y + z = 1, on a small lattice so
// that touching corners, collinear edges and overlapping sectors come up often.
TEST(TrianglesIntersect, FansSharingACornerInAPlaneAgreeWithExactGeometry) {
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> coord(-6, 6);
  size_t meeting = 0, apart = 0;
  for (int plane = 0; plane < 3; ++plane) {
    auto lift = [&](const I2& p) {  // lattice point -> a point of the plane (exact floats)
      const float a = float(p.x) / 4.0f, b = float(p.y) / 4.0f;
      return plane == 0 ? Vec3f(a, b, 3.0f) : plane == 1 ? Vec3f(-2.0f, a, b) : Vec3f(a, b, 1.0f - a - b);
    };
    for (int i = 0; i < 20000; ++i) {
      const I2 v{coord(rng), coord(rng)};
      I2 a[3] = {v, {coord(rng), coord(rng)}, {coord(rng), coord(rng)}};
      I2 b[3] = {v, {coord(rng), coord(rng)}, {coord(rng), coord(rng)}};
      if (orient(a[0], a[1], a[2]) == 0 || orient(b[0], b[1], b[2]) == 0) continue;  // degenerate
      bool same = false;  // only the corner v shared, by id and by position
      for (int j = 1; j < 3; ++j)
        for (int k = 1; k < 3; ++k) same = same || (a[j].x == b[k].x && a[j].y == b[k].y);
      if (same) continue;
      const bool want = segmentMeetsTriangle(b[1], b[2], a) || segmentMeetsTriangle(a[1], a[2], b);
      const uint32_t ia[3] = {0, 1, 2}, ib[3] = {0, 3, 4};
      const Vec3f pa[3] = {lift(a[0]), lift(a[1]), lift(a[2])}, pb[3] = {lift(b[0]), lift(b[1]), lift(b[2])};
      ASSERT_EQ(mesh::trianglesIntersect(ia, pa, ib, pb), want)
          << "plane " << plane << ": v (" << v.x << ", " << v.y << ") a (" << a[1].x << ", " << a[1].y << ") (" << a[2].x
          << ", " << a[2].y << ") b (" << b[1].x << ", " << b[1].y << ") (" << b[2].x << ", " << b[2].y << ")";
      (want ? meeting : apart)++;
    }
  }
  EXPECT_GT(meeting, 5000u);
  EXPECT_GT(apart, 5000u);
}
