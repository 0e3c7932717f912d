// `sdfkit render` end to end: outputs, --json report, bad input exits 2 and writes nothing.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "test_util.h"

using namespace sdfkit;
namespace fs = std::filesystem;

namespace {
using Result = test::CommandResult;
Result run(const std::string& args) { return test::runSdfkit(args); }

bool isPng(const std::string& path) { return fs::exists(path) && test::readFile(path).substr(1, 3) == "PNG"; }
}  // namespace

TEST(RenderCli, WritesImageHeatmapAndJson) {
  std::string out = test::tmpPath("cli_blob.png"), heat = test::tmpPath("cli_blob_steps.png");
  fs::remove(out);
  fs::remove(heat);
  Result r = run("render " + test::scenePath("blob.json") + " -o " + out + " --width 96 --height 64 --tracer enhanced" +
                 " --shadows --ao --heatmap " + heat + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(r.out);
  for (const char* key : {"width", "height", "rays", "hits", "mean_steps", "max_steps", "sdf_evaluations", "seconds",
                          "mrays_per_s"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["width"], 96);
  EXPECT_EQ(j["rays"], 96 * 64);
  EXPECT_GT(j["hits"].get<int>(), 0);
  EXPECT_LE(j["hits"].get<int>(), 96 * 64);
  EXPECT_GT(j["sdf_evaluations"].get<long long>(), j["rays"].get<long long>());
  EXPECT_EQ(j["tracer"], "enhanced");
  EXPECT_TRUE(isPng(out));
  EXPECT_TRUE(isPng(heat));
}

// The cone pre-pass is the enhanced tracer's by default; --cones and --no-cones override it for
// the SDF tracers, and the report says which ran and what it cost.
TEST(RenderCli, ConesFollowTheTracerUnlessAsked) {
  const std::string out = test::tmpPath("cli_cones.png");
  struct Case {
    std::string flags;
    bool cones;
  } cases[] = {{"--tracer enhanced", true}, {"--tracer enhanced --no-cones", false}, {"--tracer sphere", false},
               {"--tracer sphere --cones", true}, {"--tracer segment --cones", true}, {"--tracer vdb --cones --resolution 64", false}};
  long long enhanced = 0, enhancedWithout = 0;
  for (const Case& c : cases) {
    Result r = run("render " + test::scenePath("showcase.json") + " -o " + out + " --width 96 --height 64 --json " + c.flags);
    ASSERT_EQ(r.code, 0) << c.flags << ": " << r.err;
    nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["cones"], c.cones) << c.flags;
    const long long cone = j["cone_evaluations"], trace = j["trace_evaluations"];
    EXPECT_EQ(cone > 0, c.cones) << c.flags;
    if (c.flags == "--tracer enhanced") enhanced = trace;
    if (c.flags == "--tracer enhanced --no-cones") enhancedWithout = trace;
  }
  EXPECT_LT(enhanced, enhancedWithout);
}

TEST(RenderCli, RendersLevelSetsAndScenesSampledFirst) {
  std::string vdb = test::tmpPath("cli_csg.vdb"), a = test::tmpPath("cli_csg_vdb.png"), b = test::tmpPath("cli_csg_scene_vdb.png");
  ASSERT_EQ(run("sample " + test::scenePath("csg.json") + " -o " + vdb + " --resolution 96").code, 0);
  Result r = run("render " + vdb + " -o " + a + " --width 64 --height 48 --transparent --json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["tracer"], "vdb");
  EXPECT_TRUE(isPng(a));
  r = run("render " + test::scenePath("csg.json") + " -o " + b + " --width 64 --height 48 --tracer vdb --resolution 96 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_GT(nlohmann::json::parse(r.out)["hits"].get<int>(), 0);
}

TEST(RenderCli, BadInputExitsTwoAndWritesNothing) {
  std::string out = test::tmpPath("cli_bad.png");
  const std::string scene = test::scenePath("blob.json");
  struct Case {
    std::string args, message;
  } cases[] = {
      {"--camera eye=1,2", "--camera: eye: expected three numbers x,y,z, got '1,2'"},
      {"--camera pos=1,2,3", "--camera: unknown key 'pos'"},
      {"--camera eye=0,1,0:target=0,0,0", "--camera: up is parallel to the view direction"},
      {"--tracer spheer", "--tracer: unknown tracer 'spheer'; expected one of sphere, enhanced, segment, vdb (did you mean 'sphere'?)"},
      {"--omega 2.5", "--omega: expected a number in [1, 2)"},
      {"--width 0", "--width: expected an integer in [1, 16384]"},
      {"--epsilon -1", "--epsilon: expected a positive number"},
      {"--heatmap " + test::tmpPath("x.jpg"), "expected a heatmap path ending in .png"},
  };
  for (const Case& c : cases) {
    fs::remove(out);
    Result r = run("render " + scene + " -o " + out + " " + c.args);
    EXPECT_EQ(r.code, 2) << c.args;
    EXPECT_EQ(r.err.rfind("sdfkit: error: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.args;
  }
  Result r = run("render " + scene + " -o " + test::tmpPath("x.jpg"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("expected an output path ending in .png"), std::string::npos) << r.err;
  test::writeFile(out, "keep me");
  EXPECT_EQ(run("render " + test::tmpPath("missing.json") + " -o " + out).code, 2);
  EXPECT_EQ(test::readFile(out), "keep me");
}

TEST(RenderCli, SameBytesWithOneOrTwoThreads) {
  std::string a = test::tmpPath("cli_t1.png"), b = test::tmpPath("cli_t2.png");
  std::string common = " --width 80 --height 60 --tracer segment --shadows --ao --samples 2";
  ASSERT_EQ(run("render " + test::scenePath("materials.json") + " -o " + a + common + " --threads 1").code, 0);
  ASSERT_EQ(run("render " + test::scenePath("materials.json") + " -o " + b + common + " --threads 2").code, 0);
  EXPECT_EQ(test::readFile(a), test::readFile(b));
}

TEST(RenderCli, SequencesWriteEveryFrameAndReportReuse) {
  const std::string dir = test::tmpPath("cli_frames");
  fs::create_directories(dir);
  Result r = run("render " + test::scenePath("csg.json") + " -o " + dir + "/%03d.png --frames 4 --orbit 10 --width 48" +
                 " --height 48 --compare --json");
  ASSERT_EQ(r.code, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["frames"], 4);
  EXPECT_EQ(j["reuse"], true);
  ASSERT_EQ(j["per_frame"].size(), 4u);
  for (int i = 0; i < 4; ++i) {
    char name[16];
    std::snprintf(name, sizeof name, "/%03d.png", i);
    EXPECT_TRUE(isPng(dir + name)) << name;
    EXPECT_EQ(j["per_frame"][size_t(i)]["output"], dir + name);
    EXPECT_TRUE(j["per_frame"][size_t(i)].contains("no_reuse"));
  }
  EXPECT_EQ(j["hit_mismatches"], 0);
  EXPECT_LT(j["trace_evaluations"].get<long long>(), j["no_reuse_trace_evaluations"].get<long long>());
  // a camera path file, linear between its keys, every tracer (vdb samples the scene once)
  const std::string path = test::tmpPath("cli_path.json");
  test::writeFile(path, R"([{"eye": [2.2, 1.8, 2.6], "target": [0, 0, 0]}, {"eye": [-2.2, 1.8, 2.6], "target": [0, 0, 0]}])");
  r = run("render " + test::scenePath("csg.json") + " -o " + dir + "/path_%d.png --frames 3 --path " + path +
          " --width 32 --height 32 --tracer vdb --resolution 48 --no-reuse --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json pj = nlohmann::json::parse(r.out);
  EXPECT_EQ(pj["reuse"], false);
  EXPECT_TRUE(isPng(dir + "/path_2.png"));
  // the frames' eyes: the keys, and half way between them
  const double want[3][3] = {{2.2, 1.8, 2.6}, {0.0, 1.8, 2.6}, {-2.2, 1.8, 2.6}};
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(pj["per_frame"][size_t(i)]["eye"][size_t(k)].get<double>(), want[i][k], 1e-12) << i;
}

TEST(RenderCli, BadSequencesExitTwoAndWriteNothing) {
  const std::string dir = test::tmpPath("cli_bad_frames");
  fs::create_directories(dir);
  const std::string scene = test::scenePath("csg.json");
  const std::string badPath = test::tmpPath("cli_bad_path.json");
  test::writeFile(badPath, R"([{"eye": [1, 2], "target": [0, 0, 0]}])");
  struct Case {
    std::string args, message;
  } cases[] = {
      {"-o " + dir + "/frame.png --frames 3 --orbit 10", "expected a frame pattern with %d (e.g. frames/%04d.png) for 3 frames"},
      {"-o " + dir + "/%s.png --frames 3 --orbit 10", "expected one frame number conversion"},
      {"-o " + dir + "/%d.png --frames 3", "3 frames need a camera path"},
      {"-o " + dir + "/%d.png --frames 0 --orbit 5", "--frames: expected an integer in [1, 100000]"},
      {"-o " + dir + "/%d.png --frames 2 --path " + badPath, "[0].eye: expected three numbers"},
      {"-o " + dir + "/%d.png --frames 2 --orbit 5 --heatmap " + dir + "/h.png", "is written for single frames only"},
  };
  for (const Case& c : cases) {
    Result r = run("render " + scene + " " + c.args + " --width 16 --height 16");
    EXPECT_EQ(r.code, 2) << c.args;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
    EXPECT_TRUE(fs::is_empty(dir)) << c.args;
  }
  EXPECT_NE(run("render " + scene + " -o " + dir + "/%d.png --frames 2 --orbit 5 --path " + badPath).code, 0);
}
