// End-to-end tests of `sdfkit check`: exit codes, messages, the --json schema.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>

#include "io/mesh_file.h"
#include "mesh/mesh.h"
#include "mesh_fixtures.h"
#include "test_util.h"

using namespace sdfkit;
namespace fs = std::filesystem;
using Json = nlohmann::json;

namespace {
using Result = test::CommandResult;
Result run(const std::string& args) { return test::runSdfkit(args); }

std::string unitSphere() {
  std::string path = test::tmpPath("cli_unit_sphere.json");
  test::writeFile(path, R"({"sdf": {"type": "sphere", "radius": 1.0}})");
  return path;
}

/// An icosphere of radius r (level-4 subdivision of an icosahedron), written to `path`.
std::string writeIcosphere(double r, const std::string& path) {
  io::writeMesh(test::icosphere(r, 4), path);
  return path;
}
}  // namespace

TEST(CheckCli, SphereMeshedAt128PassesAQuarterVoxelGate) {
  std::string scene = unitSphere(), glb = test::tmpPath("cli_sphere128.glb");
  ASSERT_EQ(run("mesh " + scene + " -o " + glb + " --resolution 128").code, 0);
  Result r = run("check " + scene + " " + glb + " --resolution 128 --samples 20000 --json --max-error 0.25vox");
  ASSERT_EQ(r.code, 0) << r.err;
  Json j = Json::parse(r.out);
  EXPECT_DOUBLE_EQ(j["voxel_size"].get<double>(), 2.0 / 128);
  EXPECT_EQ(j["voxel_size_source"], "resolution");
  EXPECT_LT(j["hausdorff_voxels"].get<double>(), 0.25);
  EXPECT_DOUBLE_EQ(j["hausdorff"].get<double>(),
                   std::max(j["mesh_to_surface"]["max"].get<double>(), j["surface_to_mesh"]["max"].get<double>()));
  EXPECT_TRUE(j["passed"].get<bool>());
  EXPECT_DOUBLE_EQ(j["max_error"]["limit"].get<double>(), 0.25 * 2.0 / 128);
  // The scene is A and the mesh B: mesh_to_surface is B -> A.
  EXPECT_EQ(j["mesh_to_surface"], j["b_to_a"]);
  EXPECT_EQ(j["surface_to_mesh"], j["a_to_b"]);
}

TEST(CheckCli, IcosphereOfRadius1_1FailsA0_05Gate) {
  std::string scene = unitSphere(), ico = writeIcosphere(1.1, test::tmpPath("cli_ico11.off"));
  Result r = run("check " + scene + " " + ico + " --samples 20000 --json --max-error 0.05");
  EXPECT_EQ(r.code, 1) << r.err;
  Json j = Json::parse(r.out);
  EXPECT_NEAR(j["hausdorff"].get<double>(), 0.1, 0.002);
  EXPECT_FALSE(j["passed"].get<bool>());
  EXPECT_FALSE(j["max_error"]["passed"].get<bool>());
  EXPECT_NE(r.err.find("exceeds --max-error 0.05"), std::string::npos) << r.err;
  // A looser gate passes; without a gate the exit code is 0.
  EXPECT_EQ(run("check " + scene + " " + ico + " --samples 2000 --max-error 0.11").code, 0);
  Result plain = run("check " + scene + " " + ico + " --samples 2000");
  EXPECT_EQ(plain.code, 0);
  EXPECT_NE(plain.out.find("Hausdorff distance"), std::string::npos);
  EXPECT_NE(plain.out.find("topology B"), std::string::npos);
}

TEST(CheckCli, JsonHasTheDocumentedSchema) {
  std::string scene = unitSphere(), ico = writeIcosphere(1.0, test::tmpPath("cli_ico10.glb"));
  Result r = run("check " + scene + " " + ico + " --samples 3000 --voxel-size 0.02 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  Json j = Json::parse(r.out);
  for (const char* k : {"a", "b", "comparison", "samples", "seed", "voxel_size", "voxel_size_source", "hausdorff",
                        "hausdorff_voxels", "hausdorff_method", "hausdorff_error_bound", "a_to_b", "b_to_a",
                        "mesh_to_surface", "surface_to_mesh", "signed", "signed_unavailable", "topology", "max_error",
                        "passed", "seconds", "peak_rss_mb"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["comparison"], "scene_vs_mesh");
  EXPECT_EQ(j["a"]["kind"], "scene");
  EXPECT_EQ(j["b"]["kind"], "mesh");
  for (const char* d : {"mesh_to_surface", "surface_to_mesh"}) {
    for (const char* k : {"samples", "max", "mean", "rms", "p50", "p95", "p99", "max_at", "saturated", "voxels"})
      EXPECT_TRUE(j[d].contains(k)) << d << "." << k;
    EXPECT_EQ(j[d]["samples"].get<int>(), 3000);
    EXPECT_NEAR(j[d]["voxels"]["max"].get<double>(), j[d]["max"].get<double>() / 0.02, 1e-12);
  }
  for (const char* k : {"band", "band_voxels", "abs_difference", "mean_difference", "sign_mismatches",
                        "sign_mismatch_fraction", "sign_mismatches_far", "far_threshold"})
    EXPECT_TRUE(j["signed"].contains(k)) << k;
  EXPECT_NEAR(j["signed"]["band_voxels"].get<double>(), 3.0, 1e-12);  // default band: 3 voxels
  EXPECT_TRUE(j["topology"]["a"].is_null());
  for (const char* k : {"closed", "manifold", "oriented", "outward_oriented", "components", "boundary_edges",
                        "boundary_loops", "euler", "genus", "self_intersections", "volume", "area"})
    EXPECT_TRUE(j["topology"]["b"].contains(k)) << k;
  EXPECT_EQ(j["topology"]["b"]["euler"].get<int>(), 2);
  EXPECT_TRUE(j["max_error"].is_null());
  // Same seed, same numbers, whatever the thread count.
  Result one = run("check " + scene + " " + ico + " --samples 3000 --voxel-size 0.02 --json --threads 1 --seed 5");
  Result two = run("check " + scene + " " + ico + " --samples 3000 --voxel-size 0.02 --json --threads 2 --seed 5");
  Json j1 = Json::parse(one.out), j2 = Json::parse(two.out);
  EXPECT_EQ(j1["hausdorff"], j2["hausdorff"]);
  EXPECT_EQ(j1["a_to_b"], j2["a_to_b"]);
  EXPECT_EQ(j1["b_to_a"], j2["b_to_a"]);
  EXPECT_EQ(j1["signed"], j2["signed"]);
}

TEST(CheckCli, SingleMeshTopologyAndMeshAgainstItself) {
  std::string ico = writeIcosphere(1.0, test::tmpPath("cli_ico_self.ply"));
  Result t = run("check " + ico + " --json");
  ASSERT_EQ(t.code, 0) << t.err;
  Json j = Json::parse(t.out);
  EXPECT_TRUE(j["hausdorff"].is_null());
  EXPECT_TRUE(j["topology"]["a"]["closed"].get<bool>());
  EXPECT_EQ(j["topology"]["a"]["genus"].get<int>(), 0);
  Result s = run("check " + ico + " " + ico + " --json --max-error 0");
  ASSERT_EQ(s.code, 0) << s.err;
  EXPECT_EQ(Json::parse(s.out)["hausdorff"].get<double>(), 0.0);
  EXPECT_EQ(Json::parse(s.out)["hausdorff_method"], "cgal_bounded_error");
}

TEST(CheckCli, GridAgainstMeshReportsVoxelsFromTheGrid) {
  std::string scene = unitSphere(), vdb = test::tmpPath("cli_sphere64.vdb"), glb = test::tmpPath("cli_sphere64.glb");
  ASSERT_EQ(run("sample " + scene + " -o " + vdb + " --resolution 64").code, 0);
  ASSERT_EQ(run("mesh " + vdb + " -o " + glb).code, 0);
  Result r = run("check " + vdb + " " + glb + " --samples 5000 --json --max-error 0.25vox");
  ASSERT_EQ(r.code, 0) << r.err;
  Json j = Json::parse(r.out);
  EXPECT_EQ(j["voxel_size_source"], "level_set");
  EXPECT_DOUBLE_EQ(j["voxel_size"].get<double>(), 2.0 / 64);
  EXPECT_EQ(j["comparison"], "level_set_vs_mesh");
  Result g = run("check " + scene + " " + vdb + " --samples 5000 --json");
  ASSERT_EQ(g.code, 0) << g.err;
  EXPECT_EQ(Json::parse(g.out)["comparison"], "scene_vs_level_set");
  EXPECT_TRUE(Json::parse(g.out)["mesh_to_surface"].is_null());
}

TEST(CheckCli, BadInputExitsTwoWithAMessageNamingTheFile) {
  std::string scene = unitSphere();
  Result r = run("check " + scene + " " + test::tmpPath("nothing.xyz"));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "sdfkit: error: " + test::tmpPath("nothing.xyz") +
                       ": unknown input extension '.xyz'; expected a scene (.json), a level set (.vdb) or a mesh "
                       "(.glb, .gltf, .obj, .ply, .stl, .off)\n");
  r = run("check " + scene + " " + test::tmpPath("missing.obj"));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "sdfkit: error: " + test::tmpPath("missing.obj") + ": no such file\n");
  std::string broken = test::tmpPath("cli_broken.off");
  test::writeFile(broken, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n");
  r = run("check " + scene + " " + broken);
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "sdfkit: error: " + broken + ": line 6: expected a vertex index from 0 to 2, got '5'\n");
  std::string ico = writeIcosphere(1.0, test::tmpPath("cli_ico_bad.obj"));
  r = run("check " + scene + " " + ico + " --max-error 0.5vox");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--max-error: a length in voxels needs a voxel size: give a --voxel-size or a resolution"), std::string::npos) << r.err;
  r = run("check " + scene + " " + ico + " --max-error abc");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--max-error abc: expected a length"), std::string::npos) << r.err;
  r = run("check " + scene);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("a single input must be a mesh"), std::string::npos) << r.err;
  // A scene whose surface lies outside its bounds has nothing to measure: an error, not a 0.
  std::string empty = test::tmpPath("cli_empty_in_bounds.json");
  test::writeFile(empty, R"({"bounds": {"min": [5, 5, 5], "max": [6, 6, 6]}, "sdf": {"type": "sphere", "radius": 1}})");
  r = run("check " + empty + " " + ico + " --samples 100 --max-error 1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("the implicit surface is empty inside its bounds"), std::string::npos) << r.err;
  r = run("check " + ico + " " + ico + " --resolution 64");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--resolution: needs a scene (.json) input"), std::string::npos) << r.err;
}
