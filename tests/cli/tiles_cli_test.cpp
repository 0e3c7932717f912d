// `sdfkit mesh --tiles/--tile-size/--tile` and `sdfkit merge` (docs/scale-out.md): parts folders
// with an index that passes the Khronos glTF-Validator, job arrays merged into the bytes of one
// run, missing and damaged parts named, a killed run that leaves no index, bad options refused.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "test_util.h"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace sdfkit;

namespace {

std::string scene(const std::string& name) { return test::scenePath(name); }

uint64_t fnv1a(const std::string& bytes) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : bytes) h = (h ^ c) * 1099511628211ull;
  return h;
}

std::string hex(uint64_t v) {
  char b[24];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}

}  // namespace

// A folder output: one .gltf + .bin + .json per non-empty tile, index.gltf valid (0 errors, 0
// warnings), the manifest's counts and checksums match the files.
TEST(TilesCli, FolderHasPartsAValidIndexAndAManifestThatMatchesTheFiles) {
  const std::string dir = test::tmpPath("csg-parts");
  test::CommandResult r = test::runSdfkit("mesh " + scene("csg.json") + " -o " + dir + "/ --tiles 2,1,2 --resolution 80 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json report = json::parse(r.out);
  EXPECT_EQ(report["tile_count"], 4);
  EXPECT_TRUE(report["index_written"].get<bool>());
  const json manifest = json::parse(test::readFile(dir + "/manifest.json"));
  ASSERT_EQ(manifest["tiles"].size(), 4u);
  size_t triangles = 0;
  for (const json& t : manifest["tiles"]) {
    triangles += t["triangles"].get<size_t>();
    ASSERT_FALSE(t["bin"].get<std::string>().empty());
    EXPECT_EQ(t["checksum_fnv1a64"], hex(fnv1a(test::readFile(dir + "/" + t["bin"].get<std::string>()))));
  }
  EXPECT_EQ(triangles, report["triangles"].get<size_t>());
  EXPECT_EQ(manifest["triangles"].get<size_t>(), triangles);
  test::CommandResult v = test::runCommand("node " + test::sourcePath("scripts/validate-gltf.js") + " " + dir + "/index.gltf");
  ASSERT_EQ(v.code, 0) << v.out << v.err;
  const json vr = json::parse(v.out);
  EXPECT_EQ(vr["errors"], 0) << v.out;
  EXPECT_EQ(vr["warnings"], 0) << v.out;
  // The index as one model: the check command reads it with its node transforms, and its
  // triangles are the parts' triangles.
  test::CommandResult c = test::runSdfkit("check " + dir + "/index.gltf --json");
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_NE(c.out.find("\"triangles\": " + std::to_string(triangles)), std::string::npos) << c.out;
}

// A job array: every tile alone (--tile I), then `sdfkit merge`, gives the bytes of one run with
// a single output file; before the last part, merge names the missing tile.
TEST(TilesCli, TilesRunAloneThenMergedEqualOneRun) {
  const std::string dir = test::tmpPath("array-parts"), one = test::tmpPath("one.glb"), merged = test::tmpPath("merged.glb");
  const std::string job = "mesh " + scene("showcase.json") + " --tiles 3,1,2 --resolution 72";
  ASSERT_EQ(test::runSdfkit(job + " -o " + one).code, 0);
  for (int i = 0; i < 5; ++i) {
    test::CommandResult r = test::runSdfkit(job + " -o " + dir + "/ --tile " + std::to_string(i));
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("parts only (no index yet"), std::string::npos) << r.out;
  }
  EXPECT_FALSE(fs::exists(dir + "/index.gltf"));
  test::CommandResult early = test::runSdfkit("merge " + dir + " -o " + merged);
  EXPECT_EQ(early.code, 2);
  EXPECT_EQ(early.err, "sdfkit: error: " + dir + ": 1 of 6 tiles have no part yet (5); run them with --tile I, then merge again\n");
  EXPECT_FALSE(fs::exists(merged));
  ASSERT_EQ(test::runSdfkit(job + " -o " + dir + "/ --tile 5").code, 0);
  test::CommandResult m = test::runSdfkit("merge " + dir + " -o " + merged);
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_TRUE(fs::exists(dir + "/index.gltf"));
  EXPECT_TRUE(test::readFile(merged) == test::readFile(one)) << "merged parts differ from the single run";
}

// A damaged part is named by merge and nothing is written.
TEST(TilesCli, MergeNamesADamagedPart) {
  const std::string dir = test::tmpPath("damaged-parts"), merged = test::tmpPath("damaged.glb");
  ASSERT_EQ(test::runSdfkit("mesh " + scene("csg.json") + " -o " + dir + "/ --tiles 2,1,1 --resolution 64").code, 0);
  std::string bin = test::readFile(dir + "/tile_000001.bin");
  ASSERT_GT(bin.size(), 100u);
  bin[bin.size() / 2] ^= 0x55;
  test::writeFile(dir + "/tile_000001.bin", bin);
  fs::remove(dir + "/index.gltf");
  test::CommandResult m = test::runSdfkit("merge " + dir + " -o " + merged);
  EXPECT_EQ(m.code, 2);
  EXPECT_EQ(m.err, "sdfkit: error: " + dir + "/tile_000001.bin: damaged (its checksum differs from tile_000001.json)\n");
  EXPECT_FALSE(fs::exists(merged));
  EXPECT_FALSE(fs::exists(dir + "/index.gltf"));
}

// A run killed in the middle leaves complete parts and no index (and the old index is gone
// before the first part is written, so an index never lists parts of two runs).
TEST(TilesCli, AKilledRunLeavesNoIndex) {
  const std::string dir = test::tmpPath("killed-parts");
  ASSERT_EQ(test::runSdfkit("mesh " + scene("csg.json") + " -o " + dir + "/ --tiles 2,2,1 --resolution 64").code, 0);
  ASSERT_TRUE(fs::exists(dir + "/index.gltf"));
  test::CommandResult r = test::runCommand("SDFKIT_TEST_KILL_TILE=2 " + std::string(SDFKIT_BINARY) + " mesh " + scene("csg.json") +
                                           " -o " + dir + "/ --tiles 2,2,1 --resolution 64");
  EXPECT_NE(r.code, 0);
  EXPECT_FALSE(fs::exists(dir + "/index.gltf"));
  EXPECT_FALSE(fs::exists(dir + "/manifest.json"));
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".sdfkit-tmp"), std::string::npos) << e.path();
}

TEST(TilesCli, BadTileOptionsGetExitCode2AndAMessage) {
  const std::string out = test::tmpPath("bad-tiles.glb");
  struct Case {
    std::string args, message;
  };
  const std::vector<Case> cases = {
      {"--tiles 2,2", "sdfkit: error: --tiles: expected three tile counts NX,NY,NZ such as 2,2,2, got '2,2'\n"},
      {"--tiles 2,x,2", "sdfkit: error: --tiles: expected three tile counts NX,NY,NZ such as 2,2,2, got '2,x,2'\n"},
      {"--tiles 0,1,1", "sdfkit: error: --tiles: expected three tile counts in [1, 1024], got 0\n"},
      {"--tiles 2,2,2 --tile-size 64", "sdfkit: error: --tiles: give either tiles or --tile-size, not both\n"},
      {"--tile-size 8", "sdfkit: error: --tile-size: expected at least 16 cells per tile side\n"},
      {"--tile 3", "sdfkit: error: --tile: needs --tiles or --tile-size (the plan it is a tile of)\n"},
      {"--tiles 2,2,2 --tile 1", "sdfkit: error: --tile: one tile writes a part: give a folder as the output, not the mesh file " + out + "\n"},
      {"--tiles 2,2,2 --margin 2", "sdfkit: error: --margin: expected a margin of 4 to 256 voxels\n"},
      {"--tiles 2,2,2 --preview " + out + ".html",
       "sdfkit: error: --preview: is not written by tiled jobs: run `sdfkit view` on the merged mesh\n"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.args);
    test::CommandResult r = test::runSdfkit("mesh " + scene("csg.json") + " -o " + out + " " + c.args);
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(r.err, c.message);
    EXPECT_FALSE(fs::exists(out));
  }
  test::CommandResult few = test::runSdfkit("mesh " + scene("csg.json") + " -o " + out + " --tiles 1000,1,1 --resolution 64");
  EXPECT_EQ(few.code, 2);
  EXPECT_EQ(few.err.rfind("sdfkit: error: --tiles: axis x has ", 0), 0u) << few.err;
  EXPECT_NE(few.err.find(" cells, fewer than the 1000 tiles asked for\n"), std::string::npos) << few.err;
  test::CommandResult r = test::runSdfkit("mesh " + scene("csg.json") + " -o " + test::tmpPath("p") + "/ --tiles 2,2,2 --tile 8");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "sdfkit: error: --tile: expected a tile index in [0, 7], got 8\n");
}

// --resume after a killed run keeps the complete parts (same plan, checksums verified), makes the
// rest, and gives the bytes of an uninterrupted run; a damaged part is made again.
TEST(TilesCli, ResumeAfterAKilledRunKeepsTheGoodPartsAndEqualsOneRun) {
  const std::string dir = test::tmpPath("resume-parts"), clean = test::tmpPath("clean-parts");
  const std::string job = "mesh " + scene("gyroid.json") + " --tiles 2,2,1 --resolution 64";
  ASSERT_EQ(test::runSdfkit(job + " -o " + clean + "/").code, 0);
  test::CommandResult killed = test::runCommand("SDFKIT_TEST_KILL_TILE=2 " + std::string(SDFKIT_BINARY) + " " + job + " -o " + dir + "/");
  EXPECT_NE(killed.code, 0);
  ASSERT_TRUE(fs::exists(dir + "/tile_000001.bin"));
  std::string bin = test::readFile(dir + "/tile_000000.bin");
  bin[10] ^= 1;  // damaged: made again
  test::writeFile(dir + "/tile_000000.bin", bin);
  test::CommandResult r = test::runSdfkit(job + " -o " + dir + "/ --resume --json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["resumed_tiles"], 1);  // tile 1 kept; 0 damaged, 2 and 3 never written
  for (int i = 0; i < 4; ++i) {
    const std::string b = "/tile_00000" + std::to_string(i) + ".bin";
    EXPECT_TRUE(test::readFile(dir + b) == test::readFile(clean + b)) << b;
  }
  EXPECT_TRUE(test::readFile(dir + "/index.gltf") == test::readFile(clean + "/index.gltf"));
}

// A folder reused for another job: the run of every tile removes the other plan's parts, so merge
// sees one plan.
TEST(TilesCli, AFullRunRemovesPartsOfAnotherPlan) {
  const std::string dir = test::tmpPath("reused-parts");
  ASSERT_EQ(test::runSdfkit("mesh " + scene("csg.json") + " -o " + dir + "/ --tiles 3,3,1 --resolution 64").code, 0);
  ASSERT_TRUE(fs::exists(dir + "/tile_000008.json"));
  ASSERT_EQ(test::runSdfkit("mesh " + scene("csg.json") + " -o " + dir + "/ --tiles 2,1,1 --resolution 64").code, 0);
  EXPECT_FALSE(fs::exists(dir + "/tile_000008.json"));
  EXPECT_FALSE(fs::exists(dir + "/tile_000008.bin"));
  test::CommandResult m = test::runSdfkit("merge " + dir + " --json");
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_EQ(json::parse(m.out)["parts"].size(), 2u);
}

// A job with no surface: every tile empty, the index still valid glTF, the warning given.
TEST(TilesCli, AnEmptySurfaceGivesAValidEmptyIndexAndAWarning) {
  const std::string dir = test::tmpPath("empty-parts"), sc = test::tmpPath("far.json");
  test::writeFile(sc, R"({"sdf": {"type": "sphere", "radius": 0.5}, "bounds": {"min": [1, 1, 1], "max": [2, 2, 2]}})");
  test::CommandResult r = test::runSdfkit("mesh " + sc + " -o " + dir + "/ --tiles 2,2,2 --resolution 32");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("the surface is empty inside the bounds"), std::string::npos) << r.err;
  test::CommandResult v = test::runCommand("node " + test::sourcePath("scripts/validate-gltf.js") + " " + dir + "/index.gltf");
  ASSERT_EQ(v.code, 0) << v.out << v.err;
  EXPECT_EQ(json::parse(v.out)["errors"], 0) << v.out;
  EXPECT_EQ(json::parse(v.out)["warnings"], 0) << v.out;
}

// The compact glTF forms apply to a merged file (and pass through to it), not to parts.
TEST(TilesCli, CompactGltfAppliesToTheMergedFileOnly) {
  const std::string dir = test::tmpPath("compact-parts"), out = test::tmpPath("compact.glb");
  test::CommandResult r = test::runSdfkit("mesh " + scene("csg.json") + " -o " + dir + "/ --tiles 2,1,1 --resolution 48 --quantize");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "sdfkit: error: --quantize: applies to a merged mesh file, not to a folder of parts (sdfkit merge -o writes one)\n");
  EXPECT_FALSE(fs::exists(dir + "/tile_000000.json"));
  ASSERT_EQ(test::runSdfkit("mesh " + scene("csg.json") + " -o " + out + " --tiles 2,1,1 --resolution 48 --quantize").code, 0);
  test::CommandResult v = test::runCommand("node " + test::sourcePath("scripts/validate-gltf.js") + " " + out);
  ASSERT_EQ(v.code, 0) << v.out << v.err;
  EXPECT_NE(test::readFile(out).find("KHR_mesh_quantization"), std::string::npos);
}
