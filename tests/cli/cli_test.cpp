// End-to-end tests of the sdfkit executable: exit codes, messages, outputs.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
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
struct Result {
  int code = -1;
  std::string out, err;
};

Result run(const std::string& args) {
  std::string errPath = test::tmpPath("stderr.txt");
  std::string cmd = std::string(SDFKIT_BINARY) + " " + args + " 2>" + errPath;
  Result r;
  FILE* pipe = popen(cmd.c_str(), "r");
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) r.out.append(buf.data(), n);
  int status = pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = test::readFile(errPath);
  return r;
}
}  // namespace

TEST(Cli, VersionAndHelp) {
  EXPECT_EQ(run("--version").out, std::string("sdfkit ") + SDFKIT_VERSION + "\n");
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

TEST(Cli, KilledRunLeavesNoPartialFile) {
  std::string dir = test::tmpPath("killed");
  fs::create_directories(dir);
  std::string out = dir + "/killed.glb";
  test::writeFile(out, "old contents");
  pid_t pid = fork();
  if (pid == 0) {
    std::string scene = test::scenePath("csg.json");
    execl(SDFKIT_BINARY, SDFKIT_BINARY, "mesh", scene.c_str(), "-o", out.c_str(), "--resolution", "768", (char*)nullptr);
    _exit(127);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_EQ(test::readFile(out), "old contents");
  for (auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".sdfkit-tmp-"), std::string::npos) << e.path();
}

TEST(Cli, CsgAt256PassesTheKhronosValidator) {
  std::string out = test::tmpPath("csg256.glb");
  Result r = run("mesh " + test::scenePath("csg.json") + " -o " + out + " --resolution 256 --topology --json");
  ASSERT_EQ(r.code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["topology"]["closed"].get<bool>());
  EXPECT_TRUE(j["topology"]["manifold"].get<bool>());
  EXPECT_GT(j["topology"]["volume"].get<double>(), 0.0);
  std::string cmd = "node " + test::sourcePath("scripts/validate-gltf.js") + " " + out;
  FILE* pipe = popen(cmd.c_str(), "r");
  std::string report;
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) report.append(buf.data(), n);
  int status = pclose(pipe);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << report;
  auto v = nlohmann::json::parse(report);
  EXPECT_EQ(v["errors"].get<int>(), 0);
}
