// End-to-end tests of docs/reliability.md: options checked before any work (exact messages),
// errors that name their file, resource limits (exit code 3), zero-area triangles in a binary STL.
// The bad-input corpus has its own test (tests/bad-inputs/run.sh, ctest: bad_inputs).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <vector>

#include "test_util.h"

using namespace sdfkit;
namespace fs = std::filesystem;
using Json = nlohmann::json;

namespace {
using Result = test::CommandResult;
Result run(const std::string& args) { return test::runSdfkit(args); }

std::string sphereScene(const std::string& name) {
  const std::string path = test::tmpPath(name);
  test::writeFile(path, R"({"sdf": {"type": "sphere", "radius": 1}})");
  return path;
}

/// Runs `args`, expects exit code 2 and exactly `message` after "sdfkit: error: ", and that the
/// output `out` was not written.
void expectRefused(const std::string& args, const std::string& message, const std::string& out) {
  fs::remove(out);
  Result r = run(args);
  EXPECT_EQ(r.code, 2) << args;
  EXPECT_EQ(r.err, "sdfkit: error: " + message + "\n") << args;
  EXPECT_FALSE(fs::exists(out)) << args;
}

/// A binary STL of the given triangles (three corners each), normals zero.
void writeBinaryStl(const std::string& path, const std::vector<std::array<float, 9>>& triangles) {
  std::string bytes(80, '\0');
  const uint32_t n = uint32_t(triangles.size());
  bytes.append(reinterpret_cast<const char*>(&n), 4);
  for (const auto& t : triangles) {
    const float normal[3] = {0, 0, 0};
    bytes.append(reinterpret_cast<const char*>(normal), 12);
    bytes.append(reinterpret_cast<const char*>(t.data()), 36);
    bytes.append(2, '\0');
  }
  test::writeFile(path, bytes);
}
}  // namespace

TEST(ReliabilityCli, OptionValuesAreCheckedBeforeAnyWork) {
  const std::string scene = sphereScene("opt_sphere.json"), out = test::tmpPath("opt_out.glb");
  const std::string mesh = "mesh " + scene + " -o " + out;
  expectRefused(mesh + " --decimate foo",
                "--decimate: expected a length such as 0.01 (world units) or 0.5vox (voxels), got 'foo'", out);
  expectRefused(mesh + " --max-triangles 0",
                "--max-triangles: expected a positive number of triangles, got 0 (omit it for no limit)", out);
  expectRefused(mesh + " --adaptivity 0.5",
                "--adaptivity: applies to method vdb only; method dc does not simplify (use decimate)", out);
  expectRefused(mesh + " --adaptivity 0.5 --method mc",
                "--adaptivity: applies to method vdb only; method mc does not simplify (use decimate)", out);
  expectRefused(mesh + " --adaptivity 2 --method vdb", "--adaptivity: expected a number in [0, 1]", out);
  expectRefused(mesh + " --weld --no-clean",
                "--weld: merges vertices as part of cleaning; it does nothing without clean", out);
  expectRefused(mesh + " --ascii", "--ascii: applies to .ply and .stl outputs only, not to " + out, out);
  expectRefused(mesh + " --max-memory 4Q", "--max-memory: expected a memory size such as 4G, 512M or 1.5G, got '4Q'",
                out);
  expectRefused(mesh + " --max-memory 0", "--max-memory: expected a memory size such as 4G, 512M or 1.5G, got '0'",
                out);
  expectRefused(mesh + " --half-width 0", "--half-width: expected a number of voxels in [1, 64]", out);
  expectRefused(mesh + " --resolution 1", "--resolution: expected an integer in [2, 16384]", out);
  expectRefused(mesh + " --voxel-size -1", "--voxel-size: expected a positive number", out);
  expectRefused(mesh + " --threads -2", "--threads: expected a number >= 0 (0 = all cores)", out);
}

TEST(ReliabilityCli, OptionsAreCheckedBeforeTheInputIsRead) {
  // A bad option wins over a missing input and over a job that would take minutes: nothing ran.
  const std::string out = test::tmpPath("early_out.glb");
  expectRefused("mesh " + test::tmpPath("does_not_exist.json") + " -o " + out + " --half-width 100",
                "--half-width: expected a number of voxels in [1, 64]", out);
  const auto start = std::chrono::steady_clock::now();
  expectRefused("mesh " + test::scenePath("city.json") + " -o " + out + " --resolution 16384 --max-triangles 0",
                "--max-triangles: expected a positive number of triangles, got 0 (omit it for no limit)", out);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 5.0);
}

TEST(ReliabilityCli, OptionsThatDoNotApplyAreErrors) {
  const std::string scene = sphereScene("na_sphere.json"), vdb = test::tmpPath("na_sphere.vdb");
  ASSERT_EQ(run("sample " + scene + " -o " + vdb + " --resolution 32").code, 0);
  const std::string out = test::tmpPath("na_out.glb");
  const std::string own = "does not apply to a level set input (the level set has its own voxel size and band)";
  expectRefused("mesh " + vdb + " -o " + out + " --resolution 64", "--resolution: " + own, out);
  expectRefused("mesh " + vdb + " -o " + out + " --voxel-size 0.1", "--voxel-size: " + own, out);
  expectRefused("mesh " + vdb + " -o " + out + " --half-width 2", "--half-width: " + own, out);
  const std::string png = test::tmpPath("na_out.png");
  expectRefused("render " + scene + " -o " + png + " --resolution 64 --width 8 --height 8",
                "--resolution: applies to tracer vdb only (it samples the scene into a level set); the other tracers "
                "evaluate the SDF itself",
                png);
  expectRefused("render " + vdb + " -o " + png + " --resolution 64 --width 8 --height 8",
                "--resolution: does not apply to a level set input (the level set has its own voxel size)", png);
  const std::string vdbOut = test::tmpPath("na_out.vdb");
  expectRefused("sample " + vdb + " -o " + vdbOut, vdb + ": this is a level set; sample reads a scene (.json) or a mesh", vdbOut);
  // The same options apply where they belong.
  EXPECT_EQ(run("mesh " + scene + " -o " + out + " --resolution 24 --method vdb --adaptivity 0.5").code, 0);
  EXPECT_EQ(run("render " + scene + " -o " + png + " --resolution 32 --tracer vdb --width 8 --height 8").code, 0);
}

TEST(ReliabilityCli, SceneAndLevelSetSwappedAreNamed) {
  const std::string scene = sphereScene("swap_sphere.json"), vdb = test::tmpPath("swap_sphere.vdb");
  ASSERT_EQ(run("sample " + scene + " -o " + vdb + " --resolution 32").code, 0);
  const std::string asJson = test::tmpPath("swap_levelset.json"), asVdb = test::tmpPath("swap_scene.vdb");
  fs::copy_file(vdb, asJson, fs::copy_options::overwrite_existing);
  fs::copy_file(scene, asVdb, fs::copy_options::overwrite_existing);
  const std::string out = test::tmpPath("swap_out.glb");
  expectRefused("mesh " + asJson + " -o " + out,
                asJson + ": this is an OpenVDB level set, not a scene; a level set file needs the extension .vdb", out);
  expectRefused("mesh " + asVdb + " -o " + out,
                asVdb + ": this is JSON text (a scene?), not an OpenVDB level set; a scene file needs the extension .json",
                out);
}

TEST(ReliabilityCli, ErrorsFoundWhileCompilingNameTheFile) {
  const std::string twist = test::tmpPath("twist_plane.json"), plane = test::tmpPath("bare_plane.json");
  test::writeFile(twist, R"({"sdf": {"type": "twist", "child": {"type": "plane"}}})");
  test::writeFile(plane, R"({"sdf": {"type": "plane"}})");
  const std::string out = test::tmpPath("compile_out.glb");
  expectRefused("mesh " + twist + " -o " + out, twist + ": /sdf: twist needs a bounded child", out);
  expectRefused("mesh " + plane + " -o " + out,
                plane + ": the scene is unbounded (it contains a plane, a 2D shape outside extrude and revolve, or "
                        "another infinite node): add \"bounds\": {\"min\": [x,y,z], \"max\": [x,y,z]} to the scene file",
                out);
  Result r = run("info " + twist);
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "sdfkit: error: " + twist + ": /sdf: twist needs a bounded child\n");
  r = run("check " + plane + " " + plane);
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "sdfkit: error: " + plane + " vs " + plane + ": both surfaces are unbounded: add \"bounds\" to a scene\n");
}

TEST(ReliabilityCli, AJobAboveTheMemoryLimitIsRefusedBeforeAllocating) {
  const std::string scene = sphereScene("huge_sphere.json"), out = test::tmpPath("huge_sphere.glb");
  fs::remove(out);
  const auto start = std::chrono::steady_clock::now();
  Result r = run("mesh " + scene + " -o " + out + " --resolution 8192 --json");
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_LT(seconds, 10.0);
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(r.out.empty());
  // "<file>: the job would need about 41.3 GB (estimated N active voxels, T triangles at voxel
  // size H), above --max-memory L; a voxel size of H' or larger would fit (resolution N')"
  const std::regex shape("sdfkit: error: " + std::regex_replace(scene, std::regex(R"([.^$|()\[\]{}*+?\\])"), R"(\$&)") +
                         R"(: the job would need about [0-9.]+ GB \(estimated [0-9,]+ active voxels, [0-9,]+ triangles at )"
                         R"(voxel size [0-9.e-]+\), above --max-memory [0-9.]+ [GM]B; a voxel size of [0-9.e-]+ or larger )"
                         R"(would fit \(resolution ([0-9]+)\)\n)");
  std::smatch m;
  ASSERT_TRUE(std::regex_match(r.err, m, shape)) << r.err;
  EXPECT_LT(std::stoi(m[1]), 8192);
}

TEST(ReliabilityCli, TheSuggestedResolutionFitsAndRunsUnderTheLimit) {
  const std::string scene = test::scenePath("csg.json"), out = test::tmpPath("limit_csg.glb");
  fs::remove(out);
  Result r = run("mesh " + scene + " -o " + out + " --resolution 1024 --max-memory 200M");
  ASSERT_EQ(r.code, 3) << r.err;
  EXPECT_FALSE(fs::exists(out));
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.err, m, std::regex(R"(would fit \(resolution ([0-9]+)\))"))) << r.err;
  const int fits = std::stoi(m[1]);
  EXPECT_GE(fits, 64);
  EXPECT_LT(fits, 1024);
  r = run("mesh " + scene + " -o " + out + " --resolution " + std::to_string(fits) + " --max-memory 200M --json");
  ASSERT_EQ(r.code, 0) << r.err;
  // The estimate is meant to overestimate: the job it lets through stays under the limit.
  // (Not under a sanitizer: ASan's shadow memory and quarantine are outside any estimate.)
#ifndef SDFKIT_SANITIZED
  EXPECT_LT(Json::parse(r.out)["peak_rss_mb"].get<double>(), 200.0);
#endif
  // sample has the same limit.
  const std::string vdb = test::tmpPath("limit_csg.vdb");
  r = run("sample " + scene + " -o " + vdb + " --resolution 2048 --max-memory 100M");
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_FALSE(fs::exists(vdb));
  EXPECT_NE(r.err.find("above --max-memory 100 MB"), std::string::npos) << r.err;
}

TEST(ReliabilityCli, HelpListsTheExitCodes) {
  Result r = run("--help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("Exit codes: 0 ok, 1 check failed (check --max-error), 2 bad input (file, option; nothing "
                       "written), 3 refused for resources (the job's estimated memory exceeds --max-memory), 4 internal "
                       "error."),
            std::string::npos)
      << r.out;
}

TEST(ReliabilityCli, BinaryStlWithZeroAreaTrianglesIsReadWhole) {
  // A unit cube (12 triangles, outward) and three zero-area triangles: two whose corners
  // coincide, one whose corners lie on an edge. The file is complete; every triangle is read.
  const float c[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  const int faces[12][3] = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                            {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
  std::vector<std::array<float, 9>> tris;
  for (const auto& f : faces) {
    std::array<float, 9> t{};
    for (int k = 0; k < 3; ++k) std::memcpy(&t[size_t(3 * k)], c[f[k]], 12);
    tris.push_back(t);
  }
  tris.push_back({0, 0, 0, 0, 0, 0, 1, 0, 0});
  tris.push_back({1, 1, 1, 1, 1, 1, 1, 1, 1});
  tris.push_back({0, 0, 0, 0.5f, 0, 0, 1, 0, 0});
  const std::string stl = test::tmpPath("zero_area.stl");
  writeBinaryStl(stl, tris);
  ASSERT_EQ(fs::file_size(stl), 84u + 50u * 15u);
  Result r = run("check " + stl + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  Json j = Json::parse(r.out);
  EXPECT_EQ(j["a"]["triangles"].get<int>(), 15);
  EXPECT_EQ(j["a"]["vertices"].get<int>(), 9);  // the cube's corners and the edge's midpoint
  EXPECT_EQ(j["topology"]["a"]["degenerate_triangles"].get<int>(), 3);
  EXPECT_NEAR(j["topology"]["a"]["volume"].get<double>(), 1.0, 1e-9);
  EXPECT_NEAR(j["topology"]["a"]["area"].get<double>(), 6.0, 1e-9);
  // Compared with the cube itself, the zero-area triangles add no distance.
  const std::string scene = test::tmpPath("zero_area_cube.json");
  test::writeFile(scene, R"({"sdf": {"type": "translate", "offset": [0.5, 0.5, 0.5], "child": {"type": "box"}}})");
  r = run("check " + scene + " " + stl + " --samples 2000 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_LT(Json::parse(r.out)["hausdorff"].get<double>(), 1e-5);
}
