// End-to-end tests of the sdfkit executable: exit codes, messages, outputs.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <sstream>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "io/mesh_file.h"
#include "mesh/mesh.h"
#include "test_util.h"

using namespace sdfkit;
namespace fs = std::filesystem;

namespace {
using Result = test::CommandResult;
Result run(const std::string& args) { return test::runSdfkit(args); }
}  // namespace

TEST(Cli, VersionAndHelp) {
  const std::string v = run("--version").out;  // the library lines: Version.* in delivery_cli_test.cpp
  EXPECT_EQ(v.substr(0, v.find('\n') + 1), std::string("sdfkit ") + SDFKIT_VERSION + "\n");
  Result h = run("--help");
  EXPECT_EQ(h.code, 0);
  EXPECT_NE(h.out.find("mesh"), std::string::npos);
  EXPECT_NE(h.out.find("sample"), std::string::npos);
}

TEST(Cli, BadSceneExitsTwoAndWritesNothing) {
  std::string scene = test::tmpPath("bad_scene.json");
  test::writeFile(scene, R"({"sdf": {"type": "union", "children": [{"type": "sphere", "radius": -2}]}})");
  std::string out = test::tmpPath("bad_out.glb");
  fs::remove(out);
  Result r = run("mesh " + scene + " -o " + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "sdfkit: error: " + scene + ": /sdf/children/0/radius: expected a positive number, got -2\n");
  EXPECT_FALSE(fs::exists(out));
  // An existing output is left untouched.
  test::writeFile(out, "keep me");
  EXPECT_EQ(run("mesh " + scene + " -o " + out).code, 2);
  EXPECT_EQ(test::readFile(out), "keep me");
}

TEST(Cli, BadOptionsExitTwo) {
  Result r = run("mesh " + test::scenePath("csg.json") + " -o " + test::tmpPath("x.glb") + " --voxel-size 0.1 --resolution 64");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("excludes"), std::string::npos) << r.err;
  r = run("mesh " + test::scenePath("csg.json") + " -o " + test::tmpPath("x.abc"));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "sdfkit: error: " + test::tmpPath("x.abc") +
                       ": unknown mesh extension '.abc'; expected one of .glb, .gltf, .obj, .ply, .stl, .off\n");
  r = run("mesh " + test::scenePath("csg.json") + " -o /nonexistent-dir/x.glb");
  EXPECT_EQ(r.code, 2);
  r = run("frobnicate");
  EXPECT_EQ(r.code, 2);
  std::string plane = test::tmpPath("plane.json");
  test::writeFile(plane, R"({"type": "plane"})");
  r = run("mesh " + plane + " -o " + test::tmpPath("plane.glb"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("the scene is unbounded"), std::string::npos);
}

TEST(Cli, MeshJsonReportHasTheDocumentedKeys) {
  std::string out = test::tmpPath("csg64.glb");
  Result r = run("mesh " + test::scenePath("csg.json") + " -o " + out + " --resolution 64 --json --topology");
  ASSERT_EQ(r.code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  for (const char* k : {"triangles", "vertices", "active_voxels", "sdf_evaluations", "voxel_size", "seconds", "peak_rss_mb"})
    EXPECT_TRUE(j.contains(k)) << k;
  for (const char* k : {"sample", "mesh", "write", "total"}) EXPECT_TRUE(j["seconds"].contains(k)) << k;
  EXPECT_DOUBLE_EQ(j["voxel_size"].get<double>(), 1.6 / 64);
  EXPECT_TRUE(j["topology"]["closed"].get<bool>());
  EXPECT_EQ(j["topology"]["euler"].get<int>(), -8);
  mesh::Mesh m = io::readMesh(out);
  EXPECT_EQ(m.triangleCount(), j["triangles"].get<size_t>());
}

TEST(Cli, InfoJson) {
  Result r = run("info " + test::scenePath("showcase.json") + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  for (const char* k : {"nodes", "bounds", "lipschitz", "materials"}) EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["materials"].size(), 6u);  // default + 5
  EXPECT_DOUBLE_EQ(j["lipschitz"].get<double>(), 1.0);
}

TEST(Cli, SameInputSameBytesWhateverTheThreadCount) {
  std::string a = test::tmpPath("t1.glb"), b = test::tmpPath("t2.glb");
  ASSERT_EQ(run("mesh " + test::scenePath("showcase.json") + " -o " + a + " --resolution 96 --threads 1").code, 0);
  ASSERT_EQ(run("mesh " + test::scenePath("showcase.json") + " -o " + b + " --resolution 96 --threads 2").code, 0);
  EXPECT_EQ(test::readFile(a), test::readFile(b));
  std::string va = test::tmpPath("t1.vdb"), vb = test::tmpPath("t2.vdb");
  ASSERT_EQ(run("sample " + test::scenePath("blob.json") + " -o " + va + " --resolution 96 --threads 1").code, 0);
  ASSERT_EQ(run("sample " + test::scenePath("blob.json") + " -o " + vb + " --resolution 96 --threads 2").code, 0);
  EXPECT_EQ(test::readFile(va), test::readFile(vb));
}

// Killed runs: tests/cli/reliability_cli_test.cpp (deterministic kill points, not a sleep).

TEST(Cli, CsgAt256PassesTheKhronosValidator) {
  std::string out = test::tmpPath("csg256.glb");
  Result r = run("mesh " + test::scenePath("csg.json") + " -o " + out + " --resolution 256 --topology --json");
  ASSERT_EQ(r.code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["topology"]["closed"].get<bool>());
  EXPECT_TRUE(j["topology"]["manifold"].get<bool>());
  EXPECT_GT(j["topology"]["volume"].get<double>(), 0.0);
  test::CommandResult v8 = test::runCommand("node " + test::sourcePath("scripts/validate-gltf.js") + " " + out);
  ASSERT_EQ(v8.code, 0) << v8.out << v8.err;
  auto v = nlohmann::json::parse(v8.out);
  EXPECT_EQ(v["errors"].get<int>(), 0);
}

TEST(Cli, EvalPrintsDistancesGradientsAndMaterials) {
  std::string pts = test::tmpPath("eval_points.txt");
  test::writeFile(pts, "# comment\n0 0 0\n1.5,0,0\n\n  0.0 , 2 , 0 \n");
  Result r = run("eval " + test::scenePath("materials.json") + " --points " + pts + " --gradient --material");
  ASSERT_EQ(r.code, 0) << r.err;
  std::istringstream lines(r.out);
  std::string header, line;
  std::getline(lines, header);
  EXPECT_EQ(header, "x,y,z,distance,gx,gy,gz,material");
  int n = 0;
  while (std::getline(lines, line)) ++n;
  EXPECT_EQ(n, 3);
  // deterministic, and json has one object per line with the same numbers
  Result again = run("eval " + test::scenePath("materials.json") + " --points " + pts + " --gradient --material");
  EXPECT_EQ(again.out, r.out);
  Result j = run("eval " + test::scenePath("materials.json") + " --points " + pts + " --gradient --format json");
  ASSERT_EQ(j.code, 0) << j.err;
  std::istringstream jl(j.out);
  std::getline(jl, line);
  auto o = nlohmann::json::parse(line);
  EXPECT_EQ(o["point"].size(), 3u);
  EXPECT_EQ(o["gradient"].size(), 3u);
  EXPECT_TRUE(o["distance"].is_number());
}

TEST(Cli, EvalRandomIsSeededAndBadLinesAreNamed) {
  Result a = run("eval " + test::scenePath("csg.json") + " --random 50 --seed 3");
  Result b = run("eval " + test::scenePath("csg.json") + " --random 50 --seed 3");
  Result c = run("eval " + test::scenePath("csg.json") + " --random 50 --seed 4");
  ASSERT_EQ(a.code, 0) << a.err;
  EXPECT_EQ(a.out, b.out);
  EXPECT_NE(a.out, c.out);
  EXPECT_EQ(std::count(a.out.begin(), a.out.end(), '\n'), 51);
  std::string pts = test::tmpPath("eval_bad.txt");
  test::writeFile(pts, "0 0 0\n1 2\n");
  Result bad = run("eval " + test::scenePath("csg.json") + " --points " + pts);
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("line 2"), std::string::npos) << bad.err;
  test::writeFile(pts, "0 0 x\n");
  bad = run("eval " + test::scenePath("csg.json") + " --points " + pts);
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("line 1: expected a finite number, got \"x\""), std::string::npos) << bad.err;
  Result stdinRun = run("eval " + test::scenePath("csg.json") + " --points - < " + pts);
  EXPECT_EQ(stdinRun.code, 2);
  EXPECT_NE(stdinRun.err.find("<stdin>: line 1"), std::string::npos) << stdinRun.err;
}

// --no-repair skips dc's self-intersection repair: the raw gyroid mesh at 64 self-intersects,
// the repaired one does not; vdb refuses the option (it has no repair), before any work.
TEST(Cli, NoRepairSkipsTheSelfIntersectionRepair) {
  const std::string scene = test::scenePath("gyroid.json");
  const std::string a = test::tmpPath("norepair_raw.glb"), b = test::tmpPath("norepair_fixed.glb");
  Result raw = run("mesh " + scene + " --resolution 64 --no-repair --self-intersections --json -o " + a);
  ASSERT_EQ(raw.code, 0) << raw.err;
  Result fixed = run("mesh " + scene + " --resolution 64 --self-intersections --json -o " + b);
  ASSERT_EQ(fixed.code, 0) << fixed.err;
  auto jr = nlohmann::json::parse(raw.out), jf = nlohmann::json::parse(fixed.out);
  EXPECT_GT(jr.at("self_intersections").get<int>(), 0);
  EXPECT_EQ(jr.at("mesh_detail").at("intersecting_pairs_repaired").get<int>(), 0);
  EXPECT_EQ(jf.at("self_intersections").get<int>(), 0);
  EXPECT_GT(jf.at("mesh_detail").at("intersecting_pairs_repaired").get<int>(), 0);
  // Counted only when asked: --topology asks (the text report and --json), --json alone does not.
  Result plain = run("mesh " + scene + " --resolution 48 --json -o " + b);
  ASSERT_EQ(plain.code, 0) << plain.err;
  EXPECT_FALSE(nlohmann::json::parse(plain.out).contains("self_intersections")) << plain.out;
  Result topo = run("mesh " + scene + " --resolution 48 --topology --json -o " + b);
  ASSERT_EQ(topo.code, 0) << topo.err;
  EXPECT_EQ(nlohmann::json::parse(topo.out).at("self_intersections").get<int>(), 0) << topo.out;
  Result text = run("mesh " + scene + " --resolution 48 --topology -o " + b);
  ASSERT_EQ(text.code, 0) << text.err;
  EXPECT_NE(text.out.find("self-intersecting triangle pairs: 0"), std::string::npos) << text.out;
  const std::string c = test::tmpPath("norepair_vdb.glb");
  Result vdb = run("mesh " + scene + " --resolution 64 --method vdb --no-repair -o " + c);
  EXPECT_EQ(vdb.code, 2);
  EXPECT_NE(vdb.err.find("--no-repair: applies to methods dc and mc; method vdb's output is not repaired"), std::string::npos)
      << vdb.err;
  EXPECT_FALSE(fs::exists(c));
}

// An intersection of shapes that do not overlap has empty bounds: info says so (it used to call
// the scene unbounded and suggest adding bounds), and mesh stops with the same diagnosis.
TEST(Cli, InfoTellsAnEmptySceneFromAnUnboundedOne) {
  const std::string empty = test::tmpPath("empty-scene.json"), open = test::tmpPath("open-scene.json");
  test::writeFile(empty, R"({"sdf": {"type": "intersection", "children": [
    {"type": "sphere", "radius": 0.5}, {"type": "translate", "offset": [3, 0, 0], "child": {"type": "sphere", "radius": 0.5}}]}})");
  test::writeFile(open, R"({"sdf": {"type": "plane"}})");
  Result e = run("info " + empty);
  ASSERT_EQ(e.code, 0) << e.err;
  EXPECT_NE(e.out.find("bounds: none\nempty: the nodes' bounds do not overlap (the SDF has no interior anywhere)"), std::string::npos) << e.out;
  auto j = nlohmann::json::parse(run("info " + empty + " --json").out);
  EXPECT_TRUE(j["bounds"].is_null());
  EXPECT_TRUE(j["empty"].get<bool>());
  Result o = run("info " + open);
  EXPECT_NE(o.out.find("bounds: unbounded (add \"bounds\" to the scene to mesh it)"), std::string::npos) << o.out;
  EXPECT_FALSE(nlohmann::json::parse(run("info " + open + " --json").out)["empty"].get<bool>());
  // With "bounds" the box is the scene's, and info still says the nodes have no interior.
  const std::string boxed = test::tmpPath("empty-boxed-scene.json");
  test::writeFile(boxed, R"({"bounds": {"min": [-1, -1, -1], "max": [1, 1, 1]}, "sdf": {"type": "intersection", "children": [
    {"type": "sphere", "radius": 0.5}, {"type": "translate", "offset": [3, 0, 0], "child": {"type": "sphere", "radius": 0.5}}]}})");
  Result b = run("info " + boxed);
  EXPECT_NE(b.out.find("bounds: [-1, -1, -1] .. [1, 1, 1] (from the scene file)\nempty: the nodes' bounds do not overlap (the SDF has no interior anywhere)"),
            std::string::npos) << b.out;
  Result m = run("mesh " + empty + " -o " + test::tmpPath("empty-scene.glb"));
  EXPECT_EQ(m.code, 2);
  EXPECT_NE(m.err.find("the scene is empty: its SDF has no interior anywhere"), std::string::npos) << m.err;
}

// The launcher without its core is a broken installation, not bad input: exit 4 (it said exit 2).
TEST(Cli, LauncherWithoutItsCoreIsAnInternalError) {
  const std::string dir = test::tmpPath("lonely-launcher");
  std::filesystem::create_directories(dir);
  std::filesystem::copy_file(SDFKIT_BINARY, dir + "/sdfkit", std::filesystem::copy_options::overwrite_existing);
  test::CommandResult r = test::runCommand(dir + "/sdfkit --version");
  EXPECT_EQ(r.code, 4);
  EXPECT_NE(r.err.find("sdfkit: internal error: cannot run " + dir + "/sdfkit-core: No such file or directory"),
            std::string::npos) << r.err;
}
