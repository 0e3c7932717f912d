// The thin-feature warning (pipeline/thin_features.cpp): a plate thinner than a voxel next to a
// sphere; the warning must name the plate (its JSON path and type), not the sphere, give a box
// inside the plate's extent, and the voxel size to use.
#include <gtest/gtest.h>

#include "pipeline/pipeline.h"
#include "test_util.h"

using namespace sdfkit;

TEST(ThinFeatures, TheWarningNamesThePlateAndItsBoxAndAVoxelSize) {
  const std::string path = test::tmpPath("plate.json");
  // Plate: half thickness 0.004 (a voxel is 3 / 96 = 0.03125), in x in [-0.6, 0.6], y = 0.3;
  // the sphere is far from it.
  test::writeFile(path, R"({"bounds": {"min": [-1.5, -1.5, -1.5], "max": [1.5, 1.5, 1.5]},
    "sdf": {"type": "union", "children": [
      {"type": "translate", "offset": [-0.9, -0.9, 0], "child": {"type": "sphere", "radius": 0.4}},
      {"type": "translate", "offset": [0.2, 0.3, 0.1], "child": {"type": "box", "half_extents": [0.6, 0.004, 0.5]}}]}})");
  MeshOptions o;
  o.resolution = 96;
  MeshResult r = meshScene(loadScene(path), o);
  ASSERT_TRUE(r.report.contour);
  const mesh::ContourStats& cs = *r.report.contour;
  ASSERT_GT(cs.thinDetected, 0u);
  ASSERT_TRUE(cs.thinBoxWS);
  const double h = r.report.voxelSize;
  // Every detected edge midpoint is within a voxel of the plate.
  EXPECT_GE(cs.thinBoxWS->min.x, 0.2 - 0.6 - h);
  EXPECT_LE(cs.thinBoxWS->max.x, 0.2 + 0.6 + h);
  EXPECT_GE(cs.thinBoxWS->min.y, 0.3 - 0.004 - h);
  EXPECT_LE(cs.thinBoxWS->max.y, 0.3 + 0.004 + h);
  EXPECT_GE(cs.thinBoxWS->min.z, 0.1 - 0.5 - h);
  EXPECT_LE(cs.thinBoxWS->max.z, 0.1 + 0.5 + h);
  ASSERT_FALSE(r.report.warnings.empty());
  std::string w;
  for (const std::string& s : r.report.warnings)
    if (s.find("grid missed") != std::string::npos) w = s;
  ASSERT_FALSE(w.empty());
  EXPECT_NE(w.find("/sdf/children/1/child (box)"), std::string::npos) << w;
  EXPECT_EQ(w.find("sphere"), std::string::npos) << w;
  EXPECT_NE(w.find("within ["), std::string::npos) << w;
  char half[32];
  std::snprintf(half, sizeof half, "voxel_size %.4g", h / 2);
  EXPECT_NE(w.find(half), std::string::npos) << w;
}

// Warnings only where something is missed (issue 18): a half-space clipped to its bounds (the
// grid holds max(f, box) on the bounds' faces, and so must the midpoints checked), and the
// README's blob example at 128, whose torus grazes one cell edge by 0.01 voxel.
TEST(ThinFeatures, NoWarningForAClippedPlaneOrTheBlobExample) {
  const std::string path = test::tmpPath("clipped_plane.json");
  test::writeFile(path, R"({"bounds": {"min": [-1, -1, -1], "max": [1, 1, 1]}, "sdf": {"type": "plane"}})");
  for (const std::string& scene : {path, std::string(SDFKIT_SOURCE_DIR) + "/data/scenes/blob.json"}) {
    MeshOptions o;
    o.resolution = scene == path ? 64 : 128;
    MeshResult r = meshScene(loadScene(scene), o);
    ASSERT_TRUE(r.report.contour);
    EXPECT_GT(r.report.contour->thinPossible, 0u) << scene;  // candidates were checked
    EXPECT_EQ(r.report.contour->thinDetected, 0u) << scene;
    for (const std::string& w : r.report.warnings) ADD_FAILURE() << scene << ": " << w;
  }
}
