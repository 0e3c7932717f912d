// The pipeline as library calls: one call per job, one report type for every mesher, errors
// that name options (never command-line flags), and the same bytes as the command line.
#include <gtest/gtest.h>

#include <functional>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "mesh_expect.h"
#include "pipeline/check_job.h"
#include "pipeline/pipeline.h"
#include "pipeline/render_job.h"
#include "test_util.h"

using namespace sdfkit;
using sdfkit::test::readFile;
using sdfkit::test::runSdfkit;
using sdfkit::test::scenePath;
using sdfkit::test::tmpPath;
using sdfkit::test::writeFile;

namespace {

constexpr double kPi = 3.14159265358979323846;

const char* kSphere = R"({"sdf": {"type": "sphere", "radius": 0.8}})";

/// The option an error is about and its message, from calling f. No library message may quote
/// a command-line flag.
std::pair<std::string, std::string> optionError(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::InvalidInput);
    EXPECT_EQ(std::string(e.what()).find("--"), std::string::npos) << e.what();
    return {e.option(), e.what()};
  }
  ADD_FAILURE() << "no error";
  return {};
}

}  // namespace

TEST(Pipeline, EveryMesherGivesAClosedSphereOfTheRightVolume) {
  Scene scene = parseScene(kSphere);
  const double exact = 4.0 / 3.0 * kPi * 0.8 * 0.8 * 0.8;
  for (MeshMethod method : {MeshMethod::DualContouring, MeshMethod::MarchingCubes, MeshMethod::Vdb}) {
    MeshOptions o;
    o.method = method;
    o.resolution = 64;
    o.topology = true;
    MeshResult r = meshScene(scene, o);
    SCOPED_TRACE(methodName(method));
    sdfkit::test::expectClosedManifoldOutward(r.mesh, methodName(method));
    ASSERT_TRUE(r.report.topology);
    EXPECT_NEAR(r.report.topology->signedVolume, exact, 0.01 * exact);
    EXPECT_EQ(r.report.method, method);
    EXPECT_EQ(r.report.triangles, r.mesh.triangleCount());
    EXPECT_GT(r.report.activeVoxels, 0u);
    EXPECT_GT(r.report.sdfEvaluations, 0u);
    EXPECT_NEAR(r.report.voxelSize, 1.6 / 64.0, 1e-12);  // the nodes' bounds over the resolution
    EXPECT_GT(r.report.boundsWS->size().x, 1.6);          // sampled with a margin around them
    // one report type: the mesher's own statistics are in it
    EXPECT_EQ(r.report.contour.has_value(), method != MeshMethod::Vdb);
    EXPECT_EQ(r.report.vdb.has_value(), method == MeshMethod::Vdb);
    EXPECT_TRUE(r.report.warnings.empty());
  }
}

TEST(Pipeline, SampledLevelSetMeshesAndSavesAsVdb) {
  Scene scene = parseScene(kSphere);
  SampleOptions so;
  so.voxelSize = 0.05;
  Sampled s = sample(scene, so);
  EXPECT_DOUBLE_EQ(s.levelSet.voxelSize(), 0.05);
  EXPECT_EQ(s.report.voxelSize, 0.05);
  const std::string vdb = tmpPath("pipeline_sphere.vdb");
  saveLevelSet(s.levelSet, vdb);
  MeshResult fromFile = meshFile(vdb, MeshOptions{});
  MeshResult fromGrid = meshLevelSet(s.levelSet, MeshOptions{});
  sdfkit::test::expectClosedManifoldOutward(fromFile.mesh, "from .vdb");
  EXPECT_EQ(fromFile.mesh.positions, fromGrid.mesh.positions);
  EXPECT_EQ(fromFile.mesh.indices, fromGrid.mesh.indices);
  EXPECT_DOUBLE_EQ(fromFile.report.voxelSize, 0.05);
  std::filesystem::remove(vdb);
}

TEST(Pipeline, ConvertWritesTheSameBytesAsTheCommandLine) {
  const std::string lib = tmpPath("pipeline_csg_lib.glb"), cli = tmpPath("pipeline_csg_cli.glb");
  MeshOptions o;
  o.resolution = 48;
  ConvertReport r = convert(scenePath("csg.json"), lib, o);
  EXPECT_EQ(r.output, lib);
  EXPECT_EQ(r.format, io::MeshFormat::Glb);
  auto c = runSdfkit("mesh " + scenePath("csg.json") + " -o " + cli + " --resolution 48 --json");
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_EQ(readFile(lib), readFile(cli));
  // the --json report is the library's report
  auto cj = nlohmann::json::parse(c.out), lj = nlohmann::json::parse(toJson(r));
  for (const char* k : {"method", "triangles", "vertices", "active_voxels", "leaf_nodes", "sdf_evaluations", "voxel_size",
                        "materials", "bounds", "thin_features", "post"})
    EXPECT_EQ(cj[k], lj[k]) << k;
  std::filesystem::remove(lib);
  std::filesystem::remove(cli);
}

TEST(Pipeline, BadOptionsNameTheOptionNotAFlagAndWriteNothing) {
  Scene scene = parseScene(kSphere);
  const std::string out = tmpPath("pipeline_never.glb");
  std::filesystem::remove(out);
  MeshOptions o;
  o.voxelSize = -1.0;
  auto e = optionError([&] { convert(scenePath("csg.json"), out, o); });
  EXPECT_EQ(e.first, "voxel_size");
  EXPECT_EQ(e.second, "voxel_size: expected a positive number");
  EXPECT_FALSE(std::filesystem::exists(out));

  o = MeshOptions{};
  o.resolution = 1;
  e = optionError([&] { meshScene(scene, o); });
  EXPECT_EQ(e.second, "resolution: expected an integer in [2, 16384]");
  o = MeshOptions{};
  o.method = MeshMethod::Vdb;
  o.adaptivity = 2.0;
  o.resolution = 16;
  e = optionError([&] { meshScene(scene, o); });
  EXPECT_EQ(e.second, "adaptivity: expected a number in [0, 1]");
  o = MeshOptions{};
  o.threads = -1;
  e = optionError([&] { meshScene(scene, o); });
  EXPECT_EQ(e.first, "threads");
  e = optionError([] { parseMeshMethod("marching"); });
  EXPECT_EQ(e.second, "method: expected vdb, mc or dc, got 'marching'");

  RenderSettings rs;
  rs.options.width = 0;
  e = optionError([&] { renderScene(scene, rs); });
  EXPECT_EQ(e.second, "width: expected an integer in [1, 16384]");
  rs = RenderSettings{};
  rs.camera = "eye=1,2";
  e = optionError([&] { renderScene(scene, rs); });
  EXPECT_EQ(e.first, "camera");
  e = optionError([] { render::parseTracer("spheer"); });
  EXPECT_EQ(e.second, "tracer: unknown tracer 'spheer'; expected one of sphere, enhanced, segment, vdb (did you mean 'sphere'?)");

  CheckOptions co;
  co.samples = 0;
  e = optionError([&] { check(scenePath("csg.json"), scenePath("csg.json"), co); });
  EXPECT_EQ(e.second, "samples: expected a number of points in [1, 100000000]");
}

TEST(Pipeline, RenderAndCheckInOneCallEach) {
  Scene scene = parseScene(kSphere);
  RenderSettings rs;
  rs.options.width = 64;
  rs.options.height = 48;
  RenderReport rr;
  render::RenderResult img = renderScene(scene, rs, &rr);
  EXPECT_EQ(img.image.width, 64);
  EXPECT_EQ(rr.stats.rays, 64u * 48u);
  EXPECT_GT(rr.stats.hits, 0u);
  EXPECT_LT(rr.stats.hits, rr.stats.rays);

  // a dc mesh of the sphere against the sphere's SDF: within a small fraction of a voxel
  const std::string scenePathText = tmpPath("pipeline_sphere.json"), glb = tmpPath("pipeline_sphere.glb");
  writeFile(scenePathText, kSphere);
  MeshOptions mo;
  mo.resolution = 64;
  ConvertReport conv = convert(scenePathText, glb, mo);
  CheckOptions co;
  co.samples = 20000;
  co.maxError = Length::inVoxels(0.5);
  co.voxelSize = conv.mesh.voxelSize;
  CheckReport cr = check(glb, scenePathText, co);
  ASSERT_TRUE(cr.comparison);
  EXPECT_TRUE(cr.passed);
  EXPECT_LT(cr.comparison->hausdorffWS, 0.5 * conv.mesh.voxelSize);
  ASSERT_TRUE(cr.topologyA);
  EXPECT_TRUE(cr.topologyA->closed);
  EXPECT_EQ(cr.topologyA->selfIntersections, 0u);
  auto j = nlohmann::json::parse(toJson(cr, "0.5vox"));
  EXPECT_EQ(j["comparison"], "mesh_vs_scene");
  EXPECT_EQ(j["max_error"]["given"], "0.5vox");
  std::filesystem::remove(scenePathText);
  std::filesystem::remove(glb);
}

TEST(Pipeline, DescribeReportsBoundsAndExactness) {
  SceneInfo info = describe(parseScene(kSphere));
  EXPECT_EQ(info.nodes, 1u);
  EXPECT_TRUE(info.exact);
  EXPECT_DOUBLE_EQ(info.lipschitz, 1.0);
  ASSERT_TRUE(info.boundsWS);
  EXPECT_NEAR(info.boundsWS->max.x, 0.8, 1e-9);
  SceneInfo plane = describe(parseScene(R"({"sdf": {"type": "plane"}})"));
  EXPECT_FALSE(plane.boundsWS);
}
