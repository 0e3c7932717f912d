// Compact glTF through the command line, checked by two independent readers: the Khronos
// glTF-Validator (scripts/validate-gltf.js) and three.js's GLTFLoader with its MeshoptDecoder
// (scripts/load-gltf-three.mjs), both from npm in .tools/ (scripts/install-deps.sh).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <functional>
#include <string>

#include "test_util.h"

namespace test = sdfkit::test;

namespace {

nlohmann::json validate(const std::string& file) {
  test::CommandResult v = test::runCommand("node " + test::sourcePath("scripts/validate-gltf.js") + " " + file);
  EXPECT_EQ(v.code, 0) << v.out << v.err;
  return nlohmann::json::parse(v.out);
}

nlohmann::json loadInThree(const std::string& file) {
  test::CommandResult r = test::runCommand("node " + test::sourcePath("scripts/load-gltf-three.mjs") + " " + file);
  EXPECT_EQ(r.code, 0) << r.err;
  return nlohmann::json::parse(r.out);
}

void checkVariants(const std::string& scene) {
  const std::string stem = test::tmpPath(scene.substr(0, scene.find('.')));
  const std::string base = " --resolution 96 ";
  const std::string plain = stem + ".glb";
  ASSERT_EQ(test::runSdfkit("mesh " + test::scenePath(scene) + " -o " + plain + base).code, 0);
  const nlohmann::json ref = loadInThree(plain);
  const double diag = std::sqrt(std::pow(ref["max"][0].get<double>() - ref["min"][0].get<double>(), 2) +
                                std::pow(ref["max"][1].get<double>() - ref["min"][1].get<double>(), 2) +
                                std::pow(ref["max"][2].get<double>() - ref["min"][2].get<double>(), 2));
  const uintmax_t plainSize = std::filesystem::file_size(plain);
  for (const std::string flags : {"--quantize", "--compress", "--quantize --compress", "--quantize --compress --vertex-colors"}) {
    SCOPED_TRACE(scene + " " + flags);
    std::string out = stem + "-" + std::to_string(std::hash<std::string>()(flags)) + ".glb";
    test::CommandResult r = test::runSdfkit("mesh " + test::scenePath(scene) + " -o " + out + base + flags);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_LT(std::filesystem::file_size(out), plainSize);
    const nlohmann::json v = validate(out);
    EXPECT_EQ(v["errors"].get<int>(), 0) << v.dump();
    EXPECT_EQ(v["warnings"].get<int>(), 0) << v.dump();
    const nlohmann::json t = loadInThree(out);
    EXPECT_EQ(t["triangles"], ref["triangles"]);
    EXPECT_EQ(t["vertices"], ref["vertices"]);
    EXPECT_TRUE(t["normals_unit"].get<bool>());
    // Quantized positions: the box moves by at most half a step of 1/32767 of the half extent.
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(t["min"][k].get<double>(), ref["min"][k].get<double>(), diag * 2e-5);
      EXPECT_NEAR(t["max"][k].get<double>(), ref["max"][k].get<double>(), diag * 2e-5);
    }
    if (flags.find("vertex-colors") != std::string::npos) {
      EXPECT_EQ(t["colors"], ref["vertices"]);
    } else {
      EXPECT_EQ(t["colors"].get<int>(), 0);
    }
  }
}

}  // namespace

TEST(WebCli, CompactGltfOfCsgPassesTheValidatorAndLoadsInThreeJs) { checkVariants("csg.json"); }
TEST(WebCli, CompactGltfOfShowcasePassesTheValidatorAndLoadsInThreeJs) { checkVariants("showcase.json"); }

TEST(WebCli, QuantizeOfANonGltfOutputIsABadInputAndWritesNothing) {
  const std::string out = test::tmpPath("q.stl");
  test::CommandResult r = test::runSdfkit("mesh " + test::scenePath("csg.json") + " -o " + out + " --resolution 32 --quantize");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--quantize"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(".glb"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
  r = test::runSdfkit("mesh " + test::scenePath("csg.json") + " -o " + out + " --resolution 32 --compress");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--compress"), std::string::npos) << r.err;
}

TEST(WebCli, VertexColoursOfALevelSetInputAreABadInput) {
  const std::string vdb = test::tmpPath("blob.vdb"), out = test::tmpPath("blob.glb");
  ASSERT_EQ(test::runSdfkit("sample " + test::scenePath("blob.json") + " -o " + vdb + " --resolution 32").code, 0);
  test::CommandResult r = test::runSdfkit("mesh " + vdb + " -o " + out + " --vertex-colors");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--vertex-colors"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}
