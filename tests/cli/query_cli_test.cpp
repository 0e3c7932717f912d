// `sdfkit query` end to end: CSV and JSON of every kind against closed forms, the same bytes for
// any thread count, bad query files exit 2 naming the file and the line, -o written atomically
// and not at all on error.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "test_util.h"

using namespace sdfkit;
namespace fs = std::filesystem;

namespace {
using Result = test::CommandResult;
Result run(const std::string& args) { return test::runSdfkit(args); }

std::string writeTmp(const std::string& name, const std::string& text) {
  const std::string p = test::tmpPath(name);
  test::writeFile(p, text);
  return p;
}

const char* kSphere = R"({"sdf": {"type": "sphere", "radius": 1.0}})";
const char* kBox = R"({"sdf": {"type": "box", "half_extents": [0.5, 0.5, 0.5]}})";

std::vector<std::vector<std::string>> csvRows(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream ls(line);
    while (std::getline(ls, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.push_back("");
    rows.push_back(cells);
  }
  return rows;
}
}  // namespace

TEST(QueryCli, ClosestCsvAndJson) {
  const std::string scene = writeTmp("q_sphere.json", kSphere);
  const std::string pts = writeTmp("q_points.csv", "x,y,z\n# comment\n2,0,0\n\n0,0.5,0\n1,1,1\n");
  Result r = run("query " + scene + " closest --points " + pts);
  ASSERT_EQ(r.code, 0) << r.err;
  auto rows = csvRows(r.out);
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[0][0], "x");
  EXPECT_NEAR(std::stod(rows[1][3]), 1.0, 1e-9);
  EXPECT_NEAR(std::stod(rows[2][3]), -0.5, 1e-9);
  EXPECT_NEAR(std::stod(rows[3][3]), std::sqrt(3.0) - 1.0, 1e-9);
  EXPECT_EQ(rows[3][11], "1");  // certified
  r = run("query " + scene + " closest --points " + pts + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["kind"], "closest");
  ASSERT_EQ(j["results"].size(), 3u);
  EXPECT_NEAR(j["results"][0]["closest"][0].get<double>(), 1.0, 1e-9);
}

TEST(QueryCli, RaycastSweepAndShapeCast) {
  const std::string sphere = writeTmp("q_sphere2.json", kSphere), box = writeTmp("q_box.json", kBox);
  const std::string rays = writeTmp("q_rays.csv", "0,0,-5,0,0,1\n0,3,-5,0,0,1\n0,0,-5,0,0,2,3.5\n");
  Result r = run("query " + sphere + " raycast --rays " + rays + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out)["results"];
  EXPECT_EQ(j[0]["status"], "hit");
  EXPECT_NEAR(j[0]["distance"].get<double>(), 4.0, 1e-9);
  EXPECT_EQ(j[1]["status"], "miss");
  EXPECT_EQ(j[2]["status"], "miss");  // max_distance 3.5 stops short
  // sphere of radius 0.5 moving along x towards the unit sphere: contact at centre x = -1.5
  r = run("query " + sphere + " sweep --sphere 0.5 --from -5,0,0 --to 5,0,0");
  ASSERT_EQ(r.code, 0) << r.err;
  auto rows = csvRows(r.out);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1][0], "hit");
  EXPECT_NEAR(std::stod(rows[1][1]), 0.35, 1e-9);
  // the box (half 0.5) moving along x against the unit sphere: its face touches at x = -1
  r = run("query " + sphere + " shape-cast " + box + " --from -5,0,0 --to 5,0,0 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  j = nlohmann::json::parse(r.out)["results"];
  EXPECT_EQ(j[0]["status"], "hit");
  EXPECT_LE(j[0]["time"].get<double>(), 0.35 + 1e-12);
  EXPECT_NEAR(j[0]["time"].get<double>(), 0.35, 2e-5);
}

TEST(QueryCli, RaycastReportsMaterials) {
  // csg.json: the outer face of the body at x = -0.75, and the walls of the bores from inside
  const std::string rays = writeTmp("q_material_rays.csv", "-3,0.6,0,1,0,0\n0,0,0,1,1,0\n");
  Result r = run("query " + test::scenePath("csg.json") + " raycast --rays " + rays + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out)["results"];
  EXPECT_EQ(j[0]["material"], "body");
  EXPECT_NEAR(j[0]["distance"].get<double>(), 2.25, 1e-9);
  EXPECT_EQ(j[1]["material"], "bore");
  EXPECT_NEAR(j[1]["distance"].get<double>(), std::sqrt(0.5), 1e-9);
}

TEST(QueryCli, ShapeCastWithRotation) {
  // a ball on an arm of length 1 swinging about y meets a ball at (0, 0, -1): the flag and the
  // 10-column paths file give the same contact
  const std::string arm = writeTmp("q_arm.json", R"({"sdf": {"type": "translate", "offset": [1, 0, 0], "child": {"type": "sphere", "radius": 0.2}}})");
  const std::string target = writeTmp("q_target.json", R"({"sdf": {"type": "translate", "offset": [0, 0, -1], "child": {"type": "sphere", "radius": 0.3}}})");
  const std::string paths = writeTmp("q_paths.csv", "x0,y0,z0,x1,y1,z1,ax,ay,az,degrees\n0,0,0,0,0,0,0,1,0,180\n0,0,0,0,0,0\n");
  const double t = std::asin(1.0 - 0.25 / 2.0) / M_PI;
  Result r = run("query " + target + " shape-cast " + arm + " --from 0,0,0 --to 0,0,0 --rotation 0,1,0,180 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out)["results"];
  EXPECT_EQ(j[0]["status"], "hit");
  EXPECT_NEAR(j[0]["time"].get<double>(), t, 2e-5);
  r = run("query " + target + " shape-cast " + arm + " --paths " + paths + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  auto k = nlohmann::json::parse(r.out)["results"];
  EXPECT_EQ(k[0]["time"], j[0]["time"]);
  EXPECT_EQ(k[1]["status"], "miss");
  const std::string bad = writeTmp("q_bad_paths.csv", "0,0,0,1,1,1,0,1\n");
  r = run("query " + target + " shape-cast " + arm + " --paths " + bad);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("q_bad_paths.csv: path 1: expected 6 or 10 numbers"), std::string::npos) << r.err;
  r = run("query " + target + " shape-cast " + arm + " --from 0,0,0 --to 0,0,0 --rotation 0,0,0,90");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--rotation"), std::string::npos) << r.err;
}

TEST(QueryCli, SameBytesForAnyThreadCountAndAtomicOutput) {
  const std::string rays = writeTmp("q_rays_many.csv", [] {
    std::string s = "ox,oy,oz,dx,dy,dz\n";
    for (int i = 0; i < 500; ++i) {
      const double a = i * 0.0125;
      s += std::to_string(3 * std::cos(a)) + ",0.1," + std::to_string(3 * std::sin(a)) + "," + std::to_string(-std::cos(a)) +
           "," + std::to_string(0.001 * (i % 17)) + "," + std::to_string(-std::sin(a)) + "\n";
    }
    return s;
  }());
  const std::string o1 = test::tmpPath("q_out1.csv"), o2 = test::tmpPath("q_out2.csv");
  ASSERT_EQ(run("query " + test::scenePath("showcase.json") + " raycast --rays " + rays + " --threads 1 -o " + o1).code, 0);
  ASSERT_EQ(run("query " + test::scenePath("showcase.json") + " raycast --rays " + rays + " -o " + o2).code, 0);
  EXPECT_EQ(test::readFile(o1), test::readFile(o2));
  EXPECT_GT(test::readFile(o1).size(), 1000u);
}

TEST(QueryCli, BadFilesExitTwoNamingFileAndLine) {
  const std::string scene = writeTmp("q_sphere3.json", kSphere);
  const std::string out = test::tmpPath("q_never.csv");
  fs::remove(out);
  struct Case {
    std::string args, expect;
  };
  const std::string badPts = writeTmp("q_bad_points.csv", "x,y,z\n1,2,3\n1,2\n");
  const std::string nanPts = writeTmp("q_nan_points.csv", "1,2,3\n4,nan,6\n");
  const std::string badRays = writeTmp("q_bad_rays.csv", "0,0,0,0,0,0\n");
  const std::string textRays = writeTmp("q_text_rays.csv", "0,0,-5,0,0,1\n0,0,-5,zero,0,1\n");
  const std::string badSweeps = writeTmp("q_bad_sweeps.csv", "-1,0,0,0,1,1,1\n");
  const std::vector<Case> cases = {
      {"closest --points " + badPts, "q_bad_points.csv: line 3: expected 3 numbers"},
      {"closest --points " + nanPts, "q_nan_points.csv: line 2:"},
      {"raycast --rays " + badRays, "q_bad_rays.csv: ray 1: the direction must be nonzero"},
      {"raycast --rays " + textRays, "q_text_rays.csv: line 2:"},
      {"sweep --sweeps " + badSweeps, "q_bad_sweeps.csv: sweep 1: the radius must be >= 0"},
      {"closest --points " + test::tmpPath("q_missing.csv"), "cannot open"},
      {"raycast", "raycast needs --rays"},
      {"sweep --sphere 1 --from 0,0 --to 1,1,1", "--from: expected"},
      {"shape-cast --from 0,0,0 --to 1,1,1", "shape-cast needs the moving shape"},
      // An input another kind reads is refused, not ignored.
      {"raycast --rays " + textRays + " --points " + badPts, "query: --points is only read by closest (raycast reads --rays)"},
      {"closest --points " + badPts + " --rays " + textRays, "query: --rays is only read by raycast (closest reads --points)"},
      {"closest --points " + badPts + " --sphere 1", "query: --sweeps and --sphere are only read by sweep"},
      {"raycast --rays " + textRays + " --paths " + badPts, "query: --paths is only read by shape-cast"},
      {"closest --points " + badPts + " --from 0,0,0", "query: --from and --to are only read by sweep and shape-cast"},
  };
  for (const Case& c : cases) {
    Result r = run("query " + scene + " " + c.args + " -o " + out);
    EXPECT_EQ(r.code, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.args;
  }
  // a moving shape without finite bounds
  const std::string plane = writeTmp("q_plane.json", R"({"sdf": {"type": "plane", "normal": [0, 1, 0], "offset": 0}})");
  Result r = run("query " + scene + " shape-cast " + plane + " --from 0,0,0 --to 1,1,1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("q_plane.json"), std::string::npos) << r.err;
}
