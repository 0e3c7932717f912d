// lib/validate: statistics, sampling, distances, topology and comparisons. Every expected
// value below is derived from geometry (radii, translations, Euler's formula) or computed
// a second way (our own edge-based topology), never copied from a previous run.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <numeric>
#include <unistd.h>

#include "core/error.h"
#include "eval/program.h"
#include "grid/level_set.h"
#include "io/mesh_file.h"
#include "mesh/mesh.h"
#include "mesh/vdb_mesher.h"
#include "sdf/scene.h"
#include "mesh_fixtures.h"
#include "test_util.h"
#include "validate/validate.h"

using namespace sdfkit;
namespace fs = std::filesystem;

namespace {

using test::icosphere;

mesh::Mesh concat(const mesh::Mesh& a, const mesh::Mesh& b) {
  mesh::Mesh m = a;
  uint32_t base = uint32_t(a.positions.size());
  m.positions.insert(m.positions.end(), b.positions.begin(), b.positions.end());
  for (uint32_t i : b.indices) m.indices.push_back(base + i);
  m.triangleMaterial.assign(m.triangleCount(), 0);
  return m;
}

mesh::Mesh translated(mesh::Mesh m, const Vec3& t) {
  for (Vec3f& p : m.positions) p = Vec3f(Vec3(p) + t);
  return m;
}

std::string sphereScene() {
  std::string path = test::tmpPath("unit_sphere.json");
  test::writeFile(path, R"({"sdf": {"type": "sphere", "radius": 1.0}})");
  return path;
}

struct Sampled {
  sdf::Scene scene;
  std::unique_ptr<eval::Program> program;
  grid::LevelSet levelSet;
  double voxelSize = 0;
};

Sampled sampleAt(const std::string& scenePath, int resolution) {
  Sampled s;
  s.scene = sdf::loadSceneFile(scenePath);
  s.program = std::make_unique<eval::Program>(eval::compile(s.scene));
  grid::SampleOptions opt = grid::sampleOptionsFor(*s.program, s.scene.bounds, std::nullopt, resolution);
  s.voxelSize = opt.voxelSize;
  s.levelSet = grid::sample(*s.program, opt);
  return s;
}

/// The CGAL demo meshes, extracted at test time from Debian's libcgal-dev data archive.
/// Tests run as parallel processes: each extracts into its own folder and renames the files
/// into place (atomic), so a reader never sees a half-written file.
std::string cgalMesh(const std::string& name) {
  static bool extracted = false;
  const std::string dir = test::tmpPath("cgal-data");
  if (!extracted) {
    const char* names[] = {"bunny00.off", "fandisk.off", "knot.off", "elephant-with-holes.off", "elephant.off"};
    const std::string own = dir + "-" + std::to_string(::getpid());
    fs::create_directories(own);
    fs::create_directories(dir);
    std::string cmd = "tar xzf /usr/share/doc/libcgal-dev/data.tar.gz -C " + own;
    for (const char* n : names) cmd += std::string(" data/meshes/") + n;
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
    for (const char* n : names) fs::rename(own + "/data/meshes/" + n, dir + "/" + n);
    fs::remove_all(own);
    extracted = true;
  }
  return dir + "/" + name;
}

/// Counts from the file itself: the OFF header's V and F.
std::pair<size_t, size_t> offHeaderCounts(const std::string& path) {
  std::ifstream in(path);
  std::string magic;
  size_t v = 0, f = 0, e = 0;
  in >> magic >> v >> f >> e;
  return {v, f};
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Statistics and sampling

TEST(Stats, NearestRankPercentilesMeanAndRms) {
  std::vector<double> v(100);
  std::iota(v.begin(), v.end(), 1.0);  // 1..100
  std::vector<double> shuffled = v;
  std::reverse(shuffled.begin(), shuffled.end());
  validate::DistanceStats s = validate::summarize(shuffled);
  EXPECT_EQ(s.samples, 100u);
  EXPECT_EQ(s.max, 100.0);
  EXPECT_EQ(s.p50, 50.0);  // nearest rank: ceil(0.50 * 100) = 50th value
  EXPECT_EQ(s.p95, 95.0);
  EXPECT_EQ(s.p99, 99.0);
  EXPECT_DOUBLE_EQ(s.mean, 50.5);
  EXPECT_DOUBLE_EQ(s.rms, std::sqrt(101.0 * 201.0 / 6.0));  // sum k^2 = n(n+1)(2n+1)/6
  EXPECT_EQ(validate::summarize({}).samples, 0u);
  EXPECT_EQ(validate::summarize({7.0}).p99, 7.0);
}

TEST(Sampling, MeshSamplesAreUniformByAreaAndSeeded) {
  // Two triangles in z = 0 with areas 1 and 3.
  mesh::Mesh m;
  m.positions = {{0, 0, 0}, {2, 0, 0}, {0, 1, 0}, {10, 0, 0}, {13, 0, 0}, {10, 2, 0}};
  m.indices = {0, 1, 2, 3, 4, 5};
  std::vector<Vec3> p = validate::sampleMeshSurface(m, 40000, 7);
  ASSERT_EQ(p.size(), 40000u);
  size_t inSecond = 0;
  for (const Vec3& q : p) {
    EXPECT_EQ(q.z, 0.0);
    inSecond += q.x >= 10.0 ? 1 : 0;
  }
  EXPECT_NEAR(double(inSecond) / 40000.0, 0.75, 0.01);  // binomial sigma ~0.002
  EXPECT_EQ(validate::sampleMeshSurface(m, 100, 7), validate::sampleMeshSurface(m, 100, 7));
  EXPECT_NE(validate::sampleMeshSurface(m, 100, 7), validate::sampleMeshSurface(m, 100, 8));
}

TEST(Sampling, ImplicitSamplesLieOnTheSurfaceAndInTheBand) {
  sdf::Scene scene = sdf::loadSceneFile(sphereScene());
  eval::Program program = eval::compile(scene);
  validate::Field field = validate::Field::fromProgram(program);
  validate::ImplicitSampleOptions o;
  o.samples = 5000;
  o.bandWS = 0.05;
  o.boxWS = Aabb{Vec3(-1.1), Vec3(1.1)};
  validate::ImplicitSamples s = validate::sampleImplicit(field, o);
  ASSERT_EQ(s.bandPointsWS.size(), 5000u);
  EXPECT_EQ(s.surfacePointsWS.size() + s.notConverged + s.noSignChange, 5000u);
  EXPECT_GT(s.surfacePointsWS.size(), 4990u);
  for (size_t i = 0; i < s.bandPointsWS.size(); ++i) EXPECT_LT(std::abs(glm::length(s.bandPointsWS[i]) - 1.0), 0.05);
  // Uniform by area on a sphere: each octant holds about an eighth of the points.
  size_t positiveOctant = 0;
  for (const Vec3& p : s.surfacePointsWS) {
    EXPECT_NEAR(glm::length(p), 1.0, 1e-6);
    positiveOctant += (p.x > 0 && p.y > 0 && p.z > 0) ? 1 : 0;
  }
  EXPECT_NEAR(double(positiveOctant) / double(s.surfacePointsWS.size()), 0.125, 0.015);
}

TEST(Sampling, TouchingSolidsContributeNoContactSheet) {
  // Two unit cubes of a union touching face to face at x = 0: the union is the box
  // [-1,1] x [-0.5,0.5]^2, and its SDF is also 0 on the shared face, which bounds nothing.
  std::string path = test::tmpPath("touching_boxes.json");
  test::writeFile(path, R"({"sdf": {"type": "union", "children": [
    {"type": "translate", "offset": [-0.5, 0, 0], "child": {"type": "box", "half_extents": [0.5, 0.5, 0.5]}},
    {"type": "translate", "offset": [0.5, 0, 0], "child": {"type": "box", "half_extents": [0.5, 0.5, 0.5]}}]}})");
  sdf::Scene scene = sdf::loadSceneFile(path);
  eval::Program program = eval::compile(scene);
  validate::ImplicitSampleOptions o;
  o.samples = 20000;
  o.bandWS = 0.05;
  o.boxWS = Aabb{Vec3(-1.1, -0.6, -0.6), Vec3(1.1, 0.6, 0.6)};
  validate::ImplicitSamples s = validate::sampleImplicit(validate::Field::fromProgram(program), o);
  EXPECT_GT(s.noSignChange, 0u);  // points of the band near the contact face projected onto it
  EXPECT_GT(s.surfacePointsWS.size(), 15000u);
  for (const Vec3& p : s.surfacePointsWS) {
    Vec3 q = glm::abs(p) - Vec3(1.0, 0.5, 0.5);
    double outer = std::max(q.x, std::max(q.y, q.z));  // 0 on the boundary of the union box
    ASSERT_NEAR(outer, 0.0, 1e-6) << p.x << " " << p.y << " " << p.z;
  }
}

// ---------------------------------------------------------------------------------------
// Scene and grid against meshes

TEST(Compare, SphereMeshedAt128IsWithinAQuarterVoxelOfItsScene) {
  Sampled s = sampleAt(sphereScene(), 128);
  EXPECT_DOUBLE_EQ(s.voxelSize, 2.0 / 128);
  mesh::Mesh m = mesh::meshVdb(s.levelSet, s.program.get(), {});
  validate::CompareOptions o;
  o.samples = 50000;
  o.voxelSize = s.voxelSize;
  validate::Comparison c = validate::compare(validate::Field::fromProgram(*s.program), m, o);
  EXPECT_EQ(c.bToA.samples, 50000u);
  EXPECT_GT(c.aToB.samples, 49000u);
  EXPECT_LT(c.hausdorffWS / s.voxelSize, 0.25);
  EXPECT_EQ(c.hausdorffWS, std::max(c.aToB.max, c.bToA.max));
  EXPECT_LE(c.aToB.p50, c.aToB.p95);
  EXPECT_LE(c.aToB.p95, c.aToB.p99);
  EXPECT_LE(c.aToB.p99, c.aToB.max);
  EXPECT_LE(c.aToB.mean, c.aToB.rms);
  ASSERT_TRUE(c.band.has_value());
  // The sphere's SDF is exact: it differs from the mesh's signed distance by at most the
  // distance between the surfaces, and no sign disagrees far from both surfaces.
  EXPECT_LE(c.band->absDifference.max, c.hausdorffWS * 1.5 + 1e-9);
  EXPECT_EQ(c.band->signMismatchesFar, 0u);
  // The grid of the same sphere against the mesh: also well under a voxel.
  validate::Comparison g = validate::compare(validate::Field::fromLevelSet(s.levelSet), m, o);
  EXPECT_LT(g.hausdorffWS / s.voxelSize, 0.25);
  EXPECT_EQ(g.voxelSize.value(), s.voxelSize);
}

TEST(Compare, IcosphereOfRadius1_1IsAbout0_1FromTheUnitSphere) {
  sdf::Scene scene = sdf::loadSceneFile(sphereScene());
  eval::Program program = eval::compile(scene);
  mesh::Mesh ico = icosphere(1.1, 5);
  validate::CompareOptions o;
  o.samples = 20000;
  validate::Comparison c = validate::compare(validate::Field::fromProgram(program), ico, o);
  // Every icosphere vertex is at 1.1, every point of its faces between the inscribed
  // radius and 1.1, so both directions are at most 0.1 and the largest is about 0.1.
  const double sagitta = 1.1 * (1.0 - std::cos(0.5 * 1.1071487 / 32.0));  // half the edge angle, level 5
  EXPECT_LE(c.hausdorffWS, 0.1 + 1e-6);
  EXPECT_GE(c.hausdorffWS, 0.1 - 3.0 * sagitta);
  EXPECT_NEAR(c.bToA.mean, 0.1, 3.0 * sagitta);
  EXPECT_NEAR(c.aToB.mean, 0.1, 3.0 * sagitta);
  ASSERT_TRUE(c.band.has_value());
  // f - d_mesh = (|p| - 1) - (|p| - 1.1) = 0.1 everywhere in the band (up to the sagitta).
  EXPECT_NEAR(c.band->meanDifference, 0.1, 3.0 * sagitta);
  EXPECT_GT(c.band->signMismatches, 0u);  // points between radius 1 and 1.1
  EXPECT_EQ(c.band->signMismatchesFar, 0u);
  // Same numbers with the inputs swapped, directions exchanged.
  validate::Comparison r = validate::compare(ico, validate::Field::fromProgram(program), o);
  EXPECT_EQ(r.aToB.max, c.bToA.max);
  EXPECT_EQ(r.bToA.max, c.aToB.max);
}

TEST(Compare, NothingToMeasureIsAnErrorNotAZero) {
  sdf::Scene scene = sdf::loadSceneFile(sphereScene());
  eval::Program program = eval::compile(scene);
  mesh::Mesh ico = icosphere(1.0, 2);
  validate::CompareOptions o;
  o.samples = 10;
  o.bandWS = 1e-15;  // no uniform point lands this close to the surface
  EXPECT_THROW(validate::compare(validate::Field::fromProgram(program), ico, o), Error);
  // Bounds that miss the surface: the clipped field has no zero set.
  validate::Field outside = validate::Field::fromProgram(program, Aabb{Vec3(5.0), Vec3(6.0)});
  o.bandWS.reset();
  EXPECT_THROW(validate::compare(outside, ico, o), Error);
  // A mesh of zero area.
  mesh::Mesh flat;
  flat.positions = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  flat.indices = {0, 1, 2};
  EXPECT_THROW(validate::compare(validate::Field::fromProgram(program), flat, o), Error);
}

TEST(Compare, GridValuesBeyondTheBandAreCountedAsSaturated) {
  Sampled s = sampleAt(sphereScene(), 64);  // band: 3 voxels = 0.09375
  mesh::Mesh ico = icosphere(1.3, 4);        // 0.3 from the surface: beyond the band by far
  validate::CompareOptions o;
  o.samples = 5000;
  validate::Comparison c = validate::compare(validate::Field::fromLevelSet(s.levelSet), ico, o);
  EXPECT_EQ(c.bToA.saturated, c.bToA.samples);  // the whole mesh lies beyond the band
  EXPECT_NEAR(c.bToA.max, s.levelSet.background(), 1e-6);
  EXPECT_LE(c.band->bandWS, s.levelSet.background());
}

TEST(Compare, SceneAgainstItsGrid) {
  Sampled s = sampleAt(test::scenePath("csg.json"), 96);
  validate::CompareOptions o;
  o.samples = 20000;
  validate::Field scene = validate::Field::fromProgram(*s.program, s.scene.bounds);
  validate::Comparison c = validate::compare(scene, validate::Field::fromLevelSet(s.levelSet), o);
  EXPECT_EQ(c.voxelSize.value(), s.voxelSize);
  EXPECT_GT(c.aToB.samples, 19000u);
  EXPECT_GT(c.bToA.samples, 19000u);
  // The grid holds the SDF at voxel centres: trilinear interpolation misses sharp CSG edges
  // by a fraction of a voxel.
  EXPECT_LT(c.hausdorffWS, s.voxelSize);
  EXPECT_LT(c.aToB.p95, 0.1 * s.voxelSize);
}

TEST(Compare, DeterministicForAnyThreadCount) {
  Sampled s = sampleAt(test::scenePath("blob.json"), 64);
  mesh::Mesh m = mesh::meshVdb(s.levelSet, s.program.get(), {});
  validate::CompareOptions o;
  o.samples = 20000;
  o.seed = 42;
  validate::Field f = validate::Field::fromProgram(*s.program);
  validate::Comparison one, two;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = validate::compare(f, m, o);
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    two = validate::compare(f, m, o);
  }
  EXPECT_EQ(one.aToB.max, two.aToB.max);
  EXPECT_EQ(one.aToB.mean, two.aToB.mean);
  EXPECT_EQ(one.bToA.p99, two.bToA.p99);
  EXPECT_EQ(one.band->absDifference.rms, two.band->absDifference.rms);
  EXPECT_EQ(one.band->signMismatches, two.band->signMismatches);
  o.seed = 43;
  validate::Comparison other = validate::compare(f, m, o);
  EXPECT_NE(other.aToB.mean, one.aToB.mean);
  // blob.json is a smooth union: not an exact distance, but its mesh still sits within a voxel.
  EXPECT_FALSE(s.program->exact());
  EXPECT_LT(one.hausdorffWS, s.voxelSize);
}

// ---------------------------------------------------------------------------------------
// Mesh distances and topology

TEST(MeshDistance, ExactDistancesAndSignsOnAClosedMesh) {
  mesh::Mesh cube;
  cube.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  cube.indices = {0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4, 1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6, 3, 0, 4, 3, 4, 7};
  validate::MeshDistance md(cube);
  ASSERT_TRUE(md.canSign());
  std::vector<Vec3> p = {{0.5, 0.5, 0.5}, {2, 0.5, 0.5}, {0.5, 0.5, 0.1}, {2, 2, 2}, {-1, 0.5, 0.5}};
  std::vector<double> d(p.size()), s(p.size());
  md.distances(p.data(), p.size(), d.data());
  md.signedDistances(p.data(), p.size(), s.data());
  const double expected[] = {-0.5, 1.0, -0.1, std::sqrt(3.0), 1.0};
  for (size_t i = 0; i < p.size(); ++i) {
    EXPECT_NEAR(s[i], expected[i], 1e-12) << i;
    EXPECT_NEAR(d[i], std::abs(expected[i]), 1e-12) << i;
  }
  validate::TopologyReport t = validate::analyzeTopology(cube);
  EXPECT_TRUE(t.closed);
  EXPECT_EQ(t.euler, 2);
  EXPECT_EQ(t.genus.value(), 0);
  EXPECT_NEAR(t.volume, 1.0, 1e-12);
  EXPECT_NEAR(t.area, 6.0, 1e-12);
  EXPECT_TRUE(t.outwardOriented.value());
  // Turned inside out: negative volume, inward.
  mesh::Mesh inverted = cube;
  for (size_t i = 0; i < inverted.indices.size(); i += 3) std::swap(inverted.indices[i + 1], inverted.indices[i + 2]);
  validate::TopologyReport ti = validate::analyzeTopology(inverted);
  EXPECT_NEAR(ti.volume, -1.0, 1e-12);
  EXPECT_FALSE(ti.outwardOriented.value());
}

TEST(Topology, OpenMeshIsNotClosedAndCountsItsBoundaryEdges) {
  mesh::Mesh closed = icosphere(1.0, 2);
  // Remove the fan of triangles around vertex 0 (an icosahedron vertex: valence 5).
  mesh::Mesh open = closed;
  open.indices.clear();
  size_t removed = 0;
  for (size_t t = 0; t < closed.triangleCount(); ++t) {
    const uint32_t* v = &closed.indices[t * 3];
    if (v[0] == 0 || v[1] == 0 || v[2] == 0) {
      ++removed;
      continue;
    }
    open.indices.insert(open.indices.end(), v, v + 3);
  }
  open.triangleMaterial.assign(open.triangleCount(), 0);
  ASSERT_EQ(removed, 5u);
  validate::TopologyReport t = validate::analyzeTopology(open);
  mesh::Topology own = mesh::analyzeTopology(open);
  EXPECT_FALSE(t.closed);
  EXPECT_EQ(t.boundaryEdges, removed);  // the rim of the removed fan
  EXPECT_EQ(t.boundaryEdges, own.boundaryEdges);
  EXPECT_EQ(t.boundaryLoops, 1u);
  EXPECT_EQ(t.euler, 1);  // a disk: one vertex, five edges and five faces fewer than the sphere's 2
  EXPECT_EQ(t.genus.value(), 0);
  EXPECT_FALSE(t.outwardOriented.has_value());
  EXPECT_EQ(t.selfIntersections, 0u);
  // The band comparison needs a sign, which an open mesh has not.
  sdf::Scene scene = sdf::loadSceneFile(sphereScene());
  eval::Program program = eval::compile(scene);
  validate::CompareOptions o;
  o.samples = 2000;
  validate::Comparison c = validate::compare(validate::Field::fromProgram(program), open, o);
  EXPECT_FALSE(c.band.has_value());
  EXPECT_FALSE(c.bandUnavailable.empty());
}

TEST(Topology, SelfIntersectionsAreFlagged) {
  mesh::Mesh one = icosphere(1.0, 2);
  EXPECT_EQ(validate::analyzeTopology(one).selfIntersections, 0u);
  // Two overlapping spheres in one mesh: two closed components whose surfaces cross.
  mesh::Mesh two = concat(one, translated(one, Vec3(1.0, 0.0, 0.0)));
  validate::TopologyReport t = validate::analyzeTopology(two);
  EXPECT_TRUE(t.closed);
  EXPECT_EQ(t.components, 2u);
  EXPECT_EQ(t.euler, 4);
  EXPECT_GT(t.selfIntersections, 0u);
  // Apart, they do not intersect.
  EXPECT_EQ(validate::analyzeTopology(concat(one, translated(one, Vec3(3.0, 0.0, 0.0)))).selfIntersections, 0u);
  // Exactly one crossing pair: two triangles piercing each other.
  mesh::Mesh cross;
  cross.positions = {{-1, -1, 0}, {1, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0.5, 1}, {0, -0.5, 1}};
  cross.indices = {0, 1, 2, 3, 4, 5};
  validate::TopologyReport tc = validate::analyzeTopology(cross);
  EXPECT_EQ(tc.selfIntersections, 1u);
  EXPECT_EQ(tc.components, 2u);
  EXPECT_EQ(tc.boundaryEdges, 6u);
}

TEST(Topology, NonManifoldSoupsUseOurOwnCounts) {
  // A fin: three triangles sharing one edge.
  mesh::Mesh fin;
  fin.positions = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {0, 1, 0}, {-1, -1, 0}};
  fin.indices = {0, 1, 2, 0, 1, 3, 0, 1, 4};
  validate::TopologyReport t = validate::analyzeTopology(fin);
  EXPECT_FALSE(t.polygonMesh);
  EXPECT_FALSE(t.manifold);
  EXPECT_EQ(t.nonManifoldEdges, 1u);
  EXPECT_EQ(t.boundaryEdges, 6u);
  EXPECT_FALSE(t.genus.has_value());
}

TEST(Compare, MeshAgainstItselfIsZeroAndAgainstATranslatedCopyIsTheTranslation) {
  mesh::Mesh m = icosphere(1.0, 3);
  validate::CompareOptions o;
  o.samples = 5000;
  validate::Comparison self = validate::compare(m, m, o);
  EXPECT_EQ(self.hausdorffWS, 0.0);
  EXPECT_LT(self.aToB.max, 1e-12);
  EXPECT_LT(self.bToA.max, 1e-12);
  // For B = A + t the Hausdorff distance is exactly |t|: every point moves by |t|, and A's
  // extreme point along t is |t| away from all of B.
  const Vec3 shift(0.03, -0.04, 0.0);  // |t| = 0.05
  validate::Comparison c = validate::compare(m, translated(m, shift), o);
  EXPECT_EQ(c.hausdorffMethod, "cgal_bounded_error");
  EXPECT_NEAR(c.hausdorffWS, 0.05, *c.hausdorffErrorBoundWS + 1e-6);
  EXPECT_LE(c.aToB.max, 0.05 + 1e-6);
  EXPECT_LE(c.bToA.max, 0.05 + 1e-6);
  EXPECT_GE(c.hausdorffWS + *c.hausdorffErrorBoundWS, c.aToB.max);
}

// ---------------------------------------------------------------------------------------
// Real meshes from Debian's libcgal-demo data

TEST(CgalDemoMeshes, ClosedMeshesHaveTheirKnownGenus) {
  // Closed triangle meshes: every edge has two triangles, so E = 3F/2 and the Euler
  // characteristic follows from the OFF header alone: V - F/2 = 2 - 2 genus.
  struct Known {
    const char* file;
    long long genus;  // bunny and fandisk are spheres topologically, the knot a torus
  };
  for (Known k : {Known{"bunny00.off", 0}, Known{"fandisk.off", 0}, Known{"knot.off", 1}}) {
    std::string path = cgalMesh(k.file);
    auto [v, f] = offHeaderCounts(path);
    mesh::Mesh m = io::readMesh(path);
    ASSERT_EQ(m.triangleCount(), f) << k.file;
    validate::TopologyReport t = validate::analyzeTopology(m);
    mesh::Topology own = mesh::analyzeTopology(m);
    EXPECT_TRUE(t.polygonMesh) << k.file;
    EXPECT_TRUE(t.closed) << k.file;
    EXPECT_TRUE(t.manifold) << k.file;
    EXPECT_EQ(t.components, 1u) << k.file;
    EXPECT_EQ(t.components, own.components) << k.file;
    EXPECT_EQ(t.boundaryEdges, 0u) << k.file;
    EXPECT_EQ(t.euler, (long long)v - (long long)f / 2) << k.file;
    EXPECT_EQ(t.euler, own.euler) << k.file;
    EXPECT_EQ(t.genus.value(), k.genus) << k.file;
    EXPECT_EQ(t.selfIntersections, 0u) << k.file;
    EXPECT_TRUE(t.outwardOriented.value()) << k.file;
    EXPECT_GT(t.volume, 0.0) << k.file;
    EXPECT_NEAR(t.volume, own.signedVolume, 1e-9 * std::abs(own.signedVolume)) << k.file;
    EXPECT_NEAR(t.area, own.area, 1e-9 * own.area) << k.file;
  }
}

TEST(CgalDemoMeshes, ElephantWithHoles) {
  std::string path = cgalMesh("elephant-with-holes.off");
  mesh::Mesh m = io::readMesh(path);
  auto [v, f] = offHeaderCounts(path);
  ASSERT_EQ(m.triangleCount(), f);
  validate::TopologyReport t = validate::analyzeTopology(m);
  mesh::Topology own = mesh::analyzeTopology(m);
  EXPECT_FALSE(t.closed);
  EXPECT_TRUE(t.manifold);
  EXPECT_GT(t.boundaryEdges, 0u);
  EXPECT_EQ(t.boundaryEdges, own.boundaryEdges);  // CGAL border edges = edges with one triangle
  EXPECT_GT(t.boundaryLoops, 1u);
  EXPECT_LE(t.boundaryLoops * 3, t.boundaryEdges);  // a loop has at least three edges
  // Edges from the face count: 3F = 2 E_interior + E_boundary.
  const long long edges = (3 * (long long)f + (long long)t.boundaryEdges) / 2;
  EXPECT_EQ(t.euler, (long long)v - edges + (long long)f);
  EXPECT_EQ(t.euler, own.euler);
  ASSERT_TRUE(t.genus.has_value());
  EXPECT_EQ(2 * *t.genus, 2 * (long long)t.components - (long long)t.boundaryLoops - t.euler);
  // Cutting holes keeps the genus: it is that of the closed elephant.off, whose header gives
  // it by Euler's formula (closed: V - F/2 = 2 - 2 genus).
  auto [cv, cf] = offHeaderCounts(cgalMesh("elephant.off"));
  EXPECT_EQ(2 - 2 * *t.genus, (long long)cv - (long long)cf / 2);
  // CGAL's own OFF reader and PMP::self_intersections find crossing pairs in this file too.
  EXPECT_GT(t.selfIntersections, 0u);
}

TEST(CgalDemoMeshes, MeshVsMeshDistances) {
  mesh::Mesh knot = io::readMesh(cgalMesh("knot.off"));
  mesh::Mesh fandisk = io::readMesh(cgalMesh("fandisk.off"));
  validate::CompareOptions o;
  o.samples = 5000;
  EXPECT_EQ(validate::compare(fandisk, fandisk, o).hausdorffWS, 0.0);
  const Aabb box = mesh::boundsOf(knot);
  const Vec3 shift = 0.01 * glm::length(box.size()) * glm::normalize(Vec3(1, 2, 2));
  validate::Comparison c = validate::compare(knot, translated(knot, shift), o);
  EXPECT_NEAR(c.hausdorffWS, glm::length(shift), *c.hausdorffErrorBoundWS + 1e-6);
  // Symmetric: the same value with the arguments swapped.
  validate::Comparison r = validate::compare(translated(knot, shift), knot, o);
  EXPECT_NEAR(r.hausdorffWS, c.hausdorffWS, 2.0 * *c.hausdorffErrorBoundWS);
  // Two different models: at least the gap between their boxes, at most the largest
  // distance between points of the two boxes.
  validate::Comparison kf = validate::compare(knot, fandisk, o);
  const Aabb fb = mesh::boundsOf(fandisk);
  Vec3 far = glm::max(glm::abs(box.max - fb.min), glm::abs(fb.max - box.min));
  EXPECT_LE(kf.hausdorffWS, glm::length(far));
  EXPECT_GE(kf.hausdorffWS + *kf.hausdorffErrorBoundWS, std::max(kf.aToB.max, kf.bToA.max));
}
