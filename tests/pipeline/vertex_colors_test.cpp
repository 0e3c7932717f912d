// MeshOptions::vertexColors against the closed form of the smooth union's material blend
// (materials.json: red and green spheres, k = 0.25; h = clamp(1/2 + (dGreen - dRed) / (2k), 0, 1),
// colour = green + (red - green) h), and a plain union/difference (one material's colour exactly).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "pipeline/pipeline.h"
#include "test_util.h"

using namespace sdfkit;

TEST(VertexColors, SmoothUnionColoursFollowTheBlendWeightOfTheDistance) {
  MeshOptions o;
  o.resolution = 96;
  o.vertexColors = true;
  MeshResult r = meshScene(loadScene(test::scenePath("materials.json")), o);
  const mesh::Mesh& m = r.mesh;
  ASSERT_EQ(m.colors.size(), m.positions.size());
  const Vec3 red(0.9, 0.15, 0.1), green(0.15, 0.8, 0.2), blue(0.1, 0.25, 0.9);
  size_t blended = 0, left = 0, right = 0;
  double worst = 0;
  for (size_t i = 0; i < m.positions.size(); ++i) {
    const Vec3 p(m.positions[i]);
    const Vec3 c(m.colors[i]);
    if (p.x < 0.2) {  // the smooth union (the box starts at x = 0.45)
      const double dRed = glm::length(p - Vec3(-1.1, 0, 0)) - 0.5, dGreen = glm::length(p - Vec3(-0.4, 0, 0)) - 0.4;
      const double h = std::clamp(0.5 + 0.5 * (dGreen - dRed) / 0.25, 0.0, 1.0);
      const Vec3 expected = green + (red - green) * h;
      worst = std::max(worst, glm::length(c - expected));
      blended += h > 0.05 && h < 0.95;
      ++left;
    } else {
      const double toBlue = glm::length(c - blue), toRed = glm::length(c - red);
      EXPECT_LT(std::min(toBlue, toRed), 1e-6) << "vertex " << i;
      ++right;
    }
  }
  EXPECT_LT(worst, 1e-5);  // float colours of double evaluations
  EXPECT_GT(blended, 50u);
  EXPECT_GT(left, 1000u);
  EXPECT_GT(right, 1000u);
}

TEST(VertexColors, OffByDefault) {
  MeshOptions o;
  o.resolution = 32;
  EXPECT_TRUE(meshScene(loadScene(test::scenePath("materials.json")), o).mesh.colors.empty());
}
