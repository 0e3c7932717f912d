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

// ---- the browser preview, in headless Chromium (scripts/check-preview.mjs) -----------------

namespace {

nlohmann::json openInChromium(const std::string& page) {
  test::CommandResult r = test::runCommand("node " + test::sourcePath("scripts/check-preview.mjs") + " " + page);
  EXPECT_EQ(r.code, 0) << r.err;
  return nlohmann::json::parse(r.out);
}

void expectDrawn(const nlohmann::json& p, size_t triangles) {
  EXPECT_TRUE(p["ready"].get<bool>()) << p.dump();
  EXPECT_TRUE(p["error"].is_null()) << p.dump();
  EXPECT_TRUE(p["console_errors"].empty()) << p.dump();
  EXPECT_TRUE(p["page_errors"].empty()) << p.dump();
  EXPECT_TRUE(p["network"].empty()) << "the page asked the network for " << p["network"].dump();
  // The model covers a visible share of the canvas (pixels unlike the background colour).
  EXPECT_GT(p["foreground_fraction"].get<double>(), 0.02) << p.dump();
  EXPECT_TRUE(p["wireframe_changed"].get<bool>()) << p.dump();
  EXPECT_EQ(p["report"]["triangles"], std::to_string(triangles)) << p.dump();
}

}  // namespace

TEST(Preview, MeshPreviewDrawsTheModelInChromiumWithItsReport) {
  const std::string glb = test::tmpPath("materials.glb"), page = test::tmpPath("materials.html");
  test::CommandResult r = test::runSdfkit("mesh " + test::scenePath("materials.json") + " -o " + glb +
                                          " --resolution 64 --vertex-colors --preview " + page + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const size_t triangles = nlohmann::json::parse(r.out)["triangles"].get<size_t>();
  const std::string html = test::readFile(page);
  EXPECT_EQ(html.find("<script src"), std::string::npos);  // everything inline
  expectDrawn(openInChromium(page), triangles);
}

TEST(Preview, ViewOfAPlainGlbDrawsItInChromium) {
  const std::string glb = test::tmpPath("csg.glb"), page = test::tmpPath("csg.html");
  ASSERT_EQ(test::runSdfkit("mesh " + test::scenePath("csg.json") + " -o " + glb + " --resolution 64").code, 0);
  test::CommandResult r = test::runSdfkit("view " + glb + " -o " + page + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json v = nlohmann::json::parse(r.out);
  EXPECT_LT(v["model_bytes"].get<size_t>(), std::filesystem::file_size(glb));  // re-encoded compact
  expectDrawn(openInChromium(page), v["triangles"].get<size_t>());
}

TEST(Preview, BadPathsAreBadInputsAndWriteNothing) {
  const std::string glb = test::tmpPath("b.glb"), png = test::tmpPath("b.png"), txt = test::tmpPath("b.txt");
  ASSERT_EQ(test::runSdfkit("mesh " + test::scenePath("blob.json") + " -o " + glb + " --resolution 32").code, 0);
  test::CommandResult r = test::runSdfkit("view " + glb + " -o " + png);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(".html"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(png));
  const std::string out = test::tmpPath("c.glb");
  r = test::runSdfkit("mesh " + test::scenePath("blob.json") + " -o " + out + " --resolution 32 --preview " + txt);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--preview"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_FALSE(std::filesystem::exists(txt));
  r = test::runSdfkit("view " + test::scenePath("blob.json") + " -o " + test::tmpPath("d.html"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("expected a mesh file"), std::string::npos) << r.err;
}

TEST(WebCli, CompactOutputIsTheSameWhateverTheThreadCount) {
  const std::string a = test::tmpPath("t1.glb"), b = test::tmpPath("t2.glb");
  const std::string args = "mesh " + test::scenePath("materials.json") + " --resolution 64 --quantize --compress --vertex-colors";
  ASSERT_EQ(test::runSdfkit(args + " -o " + a + " --threads 1").code, 0);
  ASSERT_EQ(test::runSdfkit(args + " -o " + b + " --threads 2").code, 0);
  EXPECT_EQ(test::readFile(a), test::readFile(b));
}
