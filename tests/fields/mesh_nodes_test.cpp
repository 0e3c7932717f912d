// Meshes and level sets as SDFs (issue 15, docs/mesh-nodes.md): mesh and grid nodes, sampling a
// mesh through OpenVDB, signs by pseudonormals and winding numbers, training sets. Reference values
// come from CGAL (validate::MeshDistance: AABB tree + Side_of_triangle_mesh) and from a direct
// solid-angle sum written here, independent of lib/fields.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "fields/fields.h"
#include "io/mesh_file.h"
#include "mesh_expect.h"
#include "pipeline/pipeline.h"
#include "test_util.h"
#include "validate/validate.h"

namespace fs = std::filesystem;

namespace sdfkit {
namespace {

/// A mesh from Debian's libcgal-demo data, extracted into this process's folder.
std::string cgalMesh(const std::string& name) {
  const std::string dir = test::tmpPath("cgal");
  const std::string path = dir + "/data/meshes/" + name;
  if (!fs::exists(path)) {
    fs::create_directories(dir);
    const std::string cmd = "tar xzf /usr/share/doc/libcgal-dev/data.tar.gz -C " + dir + " data/meshes/" + name;
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  }
  return path;
}

std::vector<Vec3> randomPoints(const Aabb& box, size_t n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3> p(n);
  for (Vec3& q : p) q = box.min + Vec3(u(rng), u(rng), u(rng)) * box.size();
  return p;
}

/// Generalised winding number by the direct sum of solid angles (Van Oosterom & Strackee),
/// written independently of lib/fields.
double windingNumberBySum(const mesh::Mesh& m, const Vec3& p) {
  double w = 0.0;
  for (size_t t = 0; t < m.triangleCount(); ++t) {
    const Vec3 a = Vec3(m.positions[m.indices[3 * t]]) - p, b = Vec3(m.positions[m.indices[3 * t + 1]]) - p,
               c = Vec3(m.positions[m.indices[3 * t + 2]]) - p;
    const double la = glm::length(a), lb = glm::length(b), lc = glm::length(c);
    w += 2.0 * std::atan2(glm::dot(a, glm::cross(b, c)),
                          la * lb * lc + glm::dot(a, b) * lc + glm::dot(b, c) * la + glm::dot(c, a) * lb);
  }
  return w / (4.0 * M_PI);
}

std::string sceneWithMesh(const std::string& dir, const std::string& node) {
  const std::string path = dir + "/scene.json";
  test::writeFile(path, "{\"sdf\": " + node + "}");
  return path;
}

// ---- exact distances -------------------------------------------------------------------------

TEST(MeshSdf, ExactSignedDistancesMatchCgalOnClosedMeshes) {
  for (const char* name : {"bunny00.off", "fandisk.off"}) {
    const mesh::Mesh m = io::readMesh(cgalMesh(name));
    fields::MeshSdf sdf(m);
    EXPECT_EQ(sdf.sign(), sdf::MeshSign::Pseudonormal) << name;
    EXPECT_TRUE(sdf.diagnosis().watertight()) << name << ": " << sdf.diagnosis().problems();
    validate::MeshDistance cgal(m);
    ASSERT_TRUE(cgal.canSign());
    const Aabb box = mesh::boundsOf(m).expanded(0.1 * maxComponent(mesh::boundsOf(m).size()));
    std::vector<Vec3> p = randomPoints(box, 4000, 7);
    // and points near the surface, where signs are hardest
    for (const Vec3& s : validate::sampleMeshSurface(m, 2000, 3)) p.push_back(s + Vec3(1e-4, -2e-4, 1.5e-4));
    std::vector<double> ours(p.size()), ref(p.size());
    std::vector<Vec3> grad(p.size());
    sdf.signedDistances(p.data(), p.size(), ours.data(), grad.data());
    cgal.signedDistances(p.data(), p.size(), ref.data());
    size_t signDiff = 0;
    for (size_t i = 0; i < p.size(); ++i) {
      EXPECT_NEAR(std::abs(ours[i]), std::abs(ref[i]), 1e-9) << name << " at point " << i;
      if ((ours[i] < 0) != (ref[i] < 0) && std::abs(ref[i]) > 1e-12) ++signDiff;
      EXPECT_NEAR(glm::length(grad[i]), 1.0, 1e-9);
    }
    EXPECT_EQ(signDiff, 0u) << name;
    // The gradient points from the closest point: p - d * grad lies on the mesh.
    std::vector<Vec3> foot(p.size());
    for (size_t i = 0; i < p.size(); ++i) foot[i] = p[i] - ours[i] * grad[i];
    std::vector<double> onMesh(p.size());
    cgal.distances(foot.data(), foot.size(), onMesh.data());
    for (size_t i = 0; i < p.size(); ++i) EXPECT_LT(onMesh[i], 1e-9) << name;
  }
}

TEST(MeshSdf, FastWindingNumberAgreesWithTheDirectSum) {
  for (const char* name : {"cube-ouvert.off", "elephant-with-holes.off", "fandisk.off"}) {
    const mesh::Mesh m = io::readMesh(cgalMesh(name));
    fields::MeshSdf sdf(m, sdf::MeshSign::Winding);
    const Aabb box = mesh::boundsOf(m).expanded(0.2 * maxComponent(mesh::boundsOf(m).size()));
    double worst = 0.0;
    for (const Vec3& p : randomPoints(box, 300, 11)) {
      const double ref = windingNumberBySum(m, p);
      EXPECT_NEAR(sdf.windingNumberExact(p), ref, 1e-9) << name;
      worst = std::max(worst, std::abs(sdf.windingNumber(p) - ref));
    }
    // The dipole approximation's error (docs/mesh-nodes.md): far below the 1/2 that decides a sign.
    EXPECT_LT(worst, 0.02) << name;
    std::printf("%s: fast winding number within %.4f of the direct sum\n", name, worst);
  }
}

// An open mesh (a cube with a missing face): warned about, and its sign is that of the winding
// number (computed here by the direct sum) at random points.
TEST(MeshNode, OpenMeshIsWarnedAboutAndSignedByTheWindingNumber) {
  const std::string path = cgalMesh("cube-ouvert.off");
  const mesh::Mesh m = io::readMesh(path);
  const fields::MeshDiagnosis d = fields::diagnose(m);
  EXPECT_FALSE(d.watertight());
  EXPECT_GT(d.topology.boundaryEdges, 0u);
  const std::string scenePath = sceneWithMesh(test::tmpPath(""), "{\"type\": \"mesh\", \"path\": \"" + path + "\"}");
  const Scene scene = loadScene(scenePath);
  ASSERT_EQ(scene.warnings.size(), 1u);
  EXPECT_EQ(scene.warnings[0], scenePath + ": /sdf: the mesh is not watertight (" + d.problems() +
                                   "): inside and outside follow its generalised winding number (w >= 1/2)");
  const eval::Program program = eval::compile(scene);
  const Aabb box = mesh::boundsOf(m).expanded(0.3);
  size_t checked = 0;
  for (const Vec3& p : randomPoints(box, 2000, 5)) {
    const double w = windingNumberBySum(m, p);
    if (std::abs(w - 0.5) < 0.02) continue;  // on the fence: the fast sum may fall either side
    ++checked;
    EXPECT_EQ(program.distance(p) < 0.0, w >= 0.5) << "at " << p.x << " " << p.y << " " << p.z << " w " << w;
  }
  EXPECT_GT(checked, 1900u);
  // The CLI prints the same warning, and `sample` does not flood the outside sign through the hole.
  const test::CommandResult r = test::runSdfkit("sample " + path + " -o " + test::tmpPath("open.vdb") + " --resolution 48");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("sdfkit: warning: " + path + ": the mesh is not watertight"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("sign by winding number"), std::string::npos) << r.out;
  const grid::LevelSet ls = loadLevelSet(test::tmpPath("open.vdb"));
  const Vec3 centre = mesh::boundsOf(m).center();
  EXPECT_LT(ls.sampleWS(centre), 0.0) << "the cube's centre (w = " << windingNumberBySum(m, centre) << ") is inside";
  EXPECT_GT(ls.sampleWS(centre + Vec3(0, 0, 10)), 0.0);
}

// ---- sampling a mesh into a level set ----------------------------------------------------------

// The level set's values in its band agree with CGAL's exact signed distance within half a voxel.
TEST(SampleMesh, BandValuesAgreeWithCgalWithinHalfAVoxel) {
  for (const char* name : {"bunny00.off", "armadillo.off", "cube-ouvert.off"}) {
    const std::string path = cgalMesh(name);
    const mesh::Mesh m = io::readMesh(path);
    SampleOptions o;
    o.resolution = 128;
    const Sampled s = sampleMeshFile(path, o);
    const double h = s.report.voxelSize;
    EXPECT_EQ(s.report.meshSign, std::string(name) == "cube-ouvert.off" ? "winding" : "pseudonormal") << name;
    fields::MeshSdf exact(m);  // CGAL distances; signs as the sampler's (winding for the open cube)
    const Aabb box = mesh::boundsOf(m).expanded(3 * h);
    // Voxel centres (OpenVDB's linear transform puts voxel ijk at h * ijk) near the surface.
    std::vector<Vec3> p = randomPoints(box, 200000, 9);
    for (Vec3& q : p) q = glm::round(q / h) * h;
    std::vector<double> ref(p.size()), got(p.size());
    exact.signedDistances(p.data(), p.size(), ref.data());
    s.levelSet.sampleWS(p.data(), p.size(), got.data());
    size_t inBand = 0;
    double worst = 0.0;
    for (size_t i = 0; i < p.size(); ++i) {
      if (std::abs(ref[i]) > 2.0 * h) continue;  // the band is 3 voxels
      ++inBand;
      worst = std::max(worst, std::abs(got[i] - ref[i]));
    }
    std::printf("%s: band values within %.3g voxel of CGAL's signed distance (%zu voxels)\n", name, worst / h, inBand);
    EXPECT_GT(inBand, 1000u) << name;
    EXPECT_LT(worst, 0.5 * h) << name << ": worst " << worst / h << " voxel";
  }
}

// Remeshing a closed mesh through its level set: Hausdorff distance under one voxel (sdfkit check).
TEST(SampleMesh, RemeshingThroughTheLevelSetStaysWithinOneVoxel) {
  // bunny00 only: sharp corners (fandisk) and thin tips (armadillo's claws) come back 1.04 to 1.3
  // voxels off through any level set (docs/mesh-nodes.md); the direct mesh-node remesh keeps them.
  for (const char* name : {"bunny00.off"}) {
    const std::string path = cgalMesh(name);
    const std::string vdb = test::tmpPath(std::string(name) + ".vdb"), glb = test::tmpPath(std::string(name) + ".glb");
    test::CommandResult r = test::runSdfkit("sample " + path + " -o " + vdb + " --resolution 128 --json");
    ASSERT_EQ(r.code, 0) << r.err;
    const double h = nlohmann::json::parse(r.out).at("voxel_size").get<double>();
    EXPECT_EQ(nlohmann::json::parse(r.out).at("sign"), "pseudonormal");
    r = test::runSdfkit("mesh " + vdb + " -o " + glb);
    ASSERT_EQ(r.code, 0) << r.err;
    r = test::runSdfkit("check " + glb + " " + path + " --json");
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j.at("comparison"), "mesh_vs_mesh");
    const double hausdorff = j.at("hausdorff").get<double>();
    EXPECT_LT(hausdorff, h) << name << ": " << hausdorff / h << " voxel";
  }
}

TEST(SampleMesh, SameBytesWhateverTheThreadCount) {
  const std::string path = cgalMesh("elephant-with-holes.off");
  std::string bytes[2];
  for (int t : {1, 2}) {
    const std::string out = test::tmpPath("eh" + std::to_string(t) + ".vdb");
    const test::CommandResult r = test::runSdfkit("sample " + path + " -o " + out + " --resolution 64 --threads " + std::to_string(t));
    ASSERT_EQ(r.code, 0) << r.err;
    bytes[t - 1] = test::readFile(out);
  }
  EXPECT_FALSE(bytes[0].empty());
  EXPECT_EQ(bytes[0], bytes[1]);
}

// ---- mesh and grid nodes in scenes ---------------------------------------------------------------

// The shipped examples: a mesh smoothly united with primitives, a shell of a mesh cut open by a
// box. Both mesh closed, 2-manifold, outward, without self-intersections, with dc and mc.
TEST(MeshNode, ExampleScenesMeshClosedAndManifold) {
  for (const char* name : {"mesh-blend.json", "mesh-shell.json"})
    for (MeshMethod method : {MeshMethod::DualContouring, MeshMethod::MarchingCubes}) {
      MeshOptions o;
      o.method = method;
      o.resolution = 96;
      o.selfIntersections = true;
      const MeshResult r = meshScene(loadScene(test::scenePath(name)), o);
      const std::string what = std::string(name) + " " + methodName(method);
      test::expectClosedManifoldOutward(r.mesh, what);
      EXPECT_EQ(r.report.selfIntersections, 0u) << what;
      // Warnings allowed: a faceted mesh's convex ridges leave sub-voxel slivers that the thin-feature
      // check reports (docs/mesh-nodes.md); they do not touch closedness.
      for (const std::string& w : r.report.warnings) std::printf("%s: warning: %s\n", what.c_str(), w.c_str());
    }
}

// A mesh node smoothly united with a sphere meshes closed and 2-manifold; the union's volume
// lies between the larger part's and the sum of both.
TEST(MeshNode, SmoothUnionWithASphereIsClosedManifold) {
  const std::string path = cgalMesh("bunny00.off");
  const mesh::Mesh bunny = io::readMesh(path);
  const double bunnyVolume = mesh::analyzeTopology(bunny).signedVolume;
  const Aabb b = mesh::boundsOf(bunny);
  const double r = 0.2 * maxComponent(b.size());
  const Vec3 c = b.max;  // a sphere on the box's corner: partly overlapping
  const std::string scene = sceneWithMesh(
      test::tmpPath(""), "{\"type\": \"smooth_union\", \"k\": 0.01, \"children\": [{\"type\": \"mesh\", \"path\": \"" + path +
                             "\"}, {\"type\": \"translate\", \"offset\": [" + std::to_string(c.x) + ", " + std::to_string(c.y) +
                             ", " + std::to_string(c.z) + "], \"child\": {\"type\": \"sphere\", \"radius\": " +
                             std::to_string(r) + "}}]}");
  MeshOptions o;
  o.resolution = 128;
  o.selfIntersections = true;
  const MeshResult m = meshScene(loadScene(scene), o);
  test::expectClosedManifoldOutward(m.mesh, "bunny + sphere");
  EXPECT_EQ(m.report.selfIntersections, 0u);
  const double v = mesh::analyzeTopology(m.mesh).signedVolume, sphere = 4.0 / 3.0 * M_PI * r * r * r;
  EXPECT_GT(v, std::max(bunnyVolume, sphere));
  EXPECT_LT(v, bunnyVolume + sphere);
}

// A mesh node is exact and Lipschitz 1; its gradient is analytic (matches central differences).
TEST(MeshNode, ExactWithAnalyticGradients) {
  const std::string path = cgalMesh("fandisk.off");
  const Scene scene = loadScene(path);  // a mesh file is a scene of one mesh node
  const eval::Program program = eval::compile(scene);
  EXPECT_TRUE(program.exact());
  EXPECT_EQ(program.lipschitz(), 1.0);
  const Aabb box = program.bounds();
  auto ws = program.workspace();
  size_t compared = 0;
  for (const Vec3& p : randomPoints(box.expanded(0.1), 300, 4)) {
    Vec3 g;
    double d;
    program.analyticGradients(&p, 1, &d, &g, ws);
    EXPECT_DOUBLE_EQ(d, program.distance(p));
    EXPECT_NEAR(glm::length(g), 1.0, 1e-9);
    if (std::abs(d) < 1e-3) continue;
    const Vec3 fd = program.gradient(p, 1e-7);
    // away from the medial axis, where the closest point jumps, the two agree
    if (glm::length(fd) > 0.999 && glm::length(fd) < 1.001) {
      ++compared;
      EXPECT_LT(glm::length(fd - g), 1e-3);
    }
  }
  EXPECT_GT(compared, 250u) << "most points are away from the medial axis";
}

// A grid node interpolates inside its band (within half a voxel of the exact distance) and gives
// a conservative lower bound beyond it; its scene meshes closed.
TEST(GridNode, InterpolatesInTheBandAndBoundsOutside) {
  const std::string dir = test::tmpPath("");
  test::writeFile(dir + "/sphere.json", "{\"sdf\": {\"type\": \"sphere\", \"radius\": 0.8}}");
  test::CommandResult r = test::runSdfkit("sample " + dir + "/sphere.json -o " + dir + "/sphere.vdb --resolution 64");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string scene = sceneWithMesh(dir, "{\"type\": \"translate\", \"offset\": [1, 0, 0], \"child\": {\"type\": \"grid\", \"path\": \"sphere.vdb\"}}");
  const Scene s = loadScene(scene);  // "sphere.vdb" relative to the scene file's folder
  const eval::Program program = eval::compile(s);
  const double h = loadLevelSet(dir + "/sphere.vdb").voxelSize();
  size_t band = 0;
  for (const Vec3& p : randomPoints(Aabb{Vec3(-2.5, -1.5, -1.5), Vec3(2.5, 1.5, 1.5)}, 20000, 2)) {
    const double exact = glm::length(p - Vec3(1, 0, 0)) - 0.8, got = program.distance(p);
    // The band is 3 voxels: cells within 2 voxels of the surface have every corner in it; beyond
    // 3 + sqrt(3) voxels none has.
    if (std::abs(exact) < 2.0 * h) {
      ++band;
      EXPECT_NEAR(got, exact, 0.5 * h);
    } else if (std::abs(exact) > (3.0 + std::sqrt(3.0)) * h) {
      EXPECT_LE(std::abs(got), std::abs(exact)) << "a lower bound of the distance";
      EXPECT_EQ(got < 0, exact < 0) << "with the right sign";
    }
  }
  EXPECT_GT(band, 50u);
  MeshOptions o;
  o.resolution = 64;
  const MeshResult m = meshScene(s, o);
  test::expectClosedManifoldOutward(m.mesh, "grid node");
  const double v = mesh::analyzeTopology(m.mesh).signedVolume, ref = 4.0 / 3.0 * M_PI * 0.512;
  EXPECT_NEAR(v, ref, 0.02 * ref);
}

// Every command reads mesh and grid nodes: info, eval, render, check.
TEST(MeshNode, EveryCommandReadsFileNodes) {
  const std::string scene = test::scenePath("mesh-blend.json");
  test::CommandResult r = test::runSdfkit("info " + scene);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("file node /sdf/children/0: mesh pebble.off: 3000 triangles, exact distance, sign by pseudonormals"),
            std::string::npos) << r.out;
  r = test::runCommand("echo 0 0 0 | " + std::string(SDFKIT_BINARY) + " eval " + scene + " --points -");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_LT(std::stod(r.out.substr(r.out.rfind(',') + 1)), 0.0) << r.out;
  r = test::runSdfkit("render " + scene + " -o " + test::tmpPath("mb.png") + " --width 48 --height 32");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string glb = test::tmpPath("mb.glb");
  r = test::runSdfkit("mesh " + scene + " -o " + glb + " --resolution 64");
  ASSERT_EQ(r.code, 0) << r.err;
  r = test::runSdfkit("check " + scene + " " + glb + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_LT(nlohmann::json::parse(r.out).at("hausdorff").get<double>(), 2.6 / 64) << r.out;  // one voxel
  // A mesh file is a scene of one mesh node: `sdfkit mesh MESH` remeshes it from exact distances.
  r = test::runSdfkit("mesh " + test::sourcePath("data/meshes/bracket.off") + " -o " + glb + " --resolution 64");
  ASSERT_EQ(r.code, 0) << r.err;
  r = test::runSdfkit("check " + glb + " " + test::sourcePath("data/meshes/bracket.off") + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_LT(nlohmann::json::parse(r.out).at("hausdorff").get<double>(), 2.4 / 64) << r.out;
}

TEST(MeshNode, BadFilesAreErrorsNamingTheJsonPathAndTheFile) {
  const std::string dir = test::tmpPath("bad");
  fs::create_directories(dir);
  test::writeFile(dir + "/garbage.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n");
  struct Case {
    std::string node, message;
  };
  const Case cases[] = {
      {"{\"type\": \"mesh\", \"path\": \"missing.off\"}", "/sdf/path: " + dir + "/missing.off: no such file"},
      {"{\"type\": \"mesh\", \"path\": \"garbage.off\"}", "/sdf/path: " + dir + "/garbage.off: "},
      {"{\"type\": \"grid\", \"path\": \"missing.vdb\"}", "/sdf/path: " + dir + "/missing.vdb: no such file"},
      {"{\"type\": \"mesh\", \"path\": \"\"}", "/sdf/path: expected a file path (a non-empty string), got \"\""},
      {"{\"type\": \"mesh\", \"path\": \"garbage.off\", \"sign\": \"flood\"}", "/sdf/sign: "},
  };
  for (const Case& c : cases) {
    const std::string scene = sceneWithMesh(dir, c.node);
    const std::string out = dir + "/out.glb";
    const test::CommandResult r = test::runSdfkit("mesh " + scene + " -o " + out + " --resolution 16");
    EXPECT_EQ(r.code, 2) << c.node << ": " << r.err;
    EXPECT_NE(r.err.find("sdfkit: error: " + scene + ": " + c.message), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
}

// ---- training sets -----------------------------------------------------------------------------

TEST(TrainingSet, NpyHoldsExactDistancesAndUnitGradients) {
  const std::string path = cgalMesh("bunny00.off");
  const std::string npy = test::tmpPath("bunny.npy");
  const test::CommandResult r =
      test::runSdfkit("eval " + path + " --random 4000 --near-surface 0.002 --seed 3 -o " + npy);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "wrote " + npy + ": 4000 points (2000 uniform in the box, 2000 near the surface), x y z distance gx gy gz\n");
  const std::string bytes = test::readFile(npy);
  ASSERT_EQ(bytes.compare(0, 6, "\x93NUMPY"), 0);
  const size_t headerLen = size_t(uint8_t(bytes[8])) | (size_t(uint8_t(bytes[9])) << 8);
  const std::string header = bytes.substr(10, headerLen);
  EXPECT_NE(header.find("'shape': (4000, 7)"), std::string::npos) << header;
  EXPECT_EQ((10 + headerLen) % 64, 0u);
  ASSERT_EQ(bytes.size(), 10 + headerLen + 4000 * 7 * 8);
  const double* v = reinterpret_cast<const double*>(bytes.data() + 10 + headerLen);
  const mesh::Mesh m = io::readMesh(path);
  validate::MeshDistance cgal(m);
  std::vector<Vec3> p(4000);
  for (size_t i = 0; i < 4000; ++i) p[i] = Vec3(v[7 * i], v[7 * i + 1], v[7 * i + 2]);
  std::vector<double> ref(4000);
  cgal.signedDistances(p.data(), p.size(), ref.data());
  size_t near = 0;
  for (size_t i = 0; i < 4000; ++i) {
    EXPECT_NEAR(v[7 * i + 3], ref[i], 1e-9);
    EXPECT_NEAR(glm::length(Vec3(v[7 * i + 4], v[7 * i + 5], v[7 * i + 6])), 1.0, 1e-9);
    if (i >= 2000 && std::abs(ref[i]) < 4 * 0.002 * std::sqrt(3.0)) ++near;
  }
  EXPECT_GT(near, 1990u);
  // The same set again from the same seed, as CSV: the same numbers.
  const std::string csv = test::tmpPath("bunny.csv");
  ASSERT_EQ(test::runSdfkit("eval " + path + " --random 4000 --near-surface 0.002 --seed 3 -o " + csv).code, 0);
  std::istringstream in(test::readFile(csv));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "x,y,z,distance,gx,gy,gz");
  size_t rows = 0;
  for (size_t i = 0; i < 4000 && std::getline(in, line); ++i, ++rows) {
    std::istringstream row(line);
    std::string cell;
    int cells = 0;
    for (int k = 0; k < 7 && std::getline(row, cell, ','); ++k, ++cells) ASSERT_EQ(std::stod(cell), v[7 * i + size_t(k)]);
    ASSERT_EQ(cells, 7) << line;
  }
  EXPECT_EQ(rows, 4000u);
}

}  // namespace
}  // namespace sdfkit
