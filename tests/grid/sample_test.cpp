#include <gtest/gtest.h>
#include <openvdb/openvdb.h>
#include <tbb/global_control.h>

#include "core/error.h"
#include "eval/program.h"
#include "grid/level_set.h"
#include "grid/vdb_access.h"
#include "sdf/scene.h"
#include "test_util.h"

using namespace sdfkit;

namespace {

struct Sampled {
  grid::LevelSet ls;
  grid::SampleStats stats;
  Aabb bounds;
  double h = 0;
};

Sampled sampleScene(const sdf::Scene& scene, const eval::Program& p, int resolution, bool dense = false) {
  Sampled s;
  grid::SampleOptions opt = grid::sampleOptionsFor(p, scene.bounds, std::nullopt, resolution);
  s.h = opt.voxelSize;
  s.bounds = opt.boundsWS;
  opt.dense = dense;
  s.ls = grid::sample(p, opt, &s.stats);
  return s;
}

double clippedDistance(const eval::Program& p, const Aabb& b, const Vec3& q) {
  Vec3 c = b.center(), e = 0.5 * b.size();
  Vec3 d = glm::abs(q - c) - e;
  double box = glm::length(glm::max(d, Vec3(0.0))) + std::min(std::max(d.x, std::max(d.y, d.z)), 0.0);
  return std::max(p.distance(q), box);
}

}  // namespace

// Every voxel of the index box: active with the SDF value inside the band, inactive with
// +-background of the right sign outside it. This is the dense ground truth.
TEST(Sampling, SparseAgreesWithDenseEvaluationEverywhere) {
  for (const char* name : {"csg.json", "blob.json"}) {
    sdf::Scene scene = sdf::loadSceneFile(test::scenePath(name));
    auto p = eval::compile(scene);
    Sampled s = sampleScene(scene, p, 64);
    auto grid = grid::vdbGrid(s.ls);
    auto acc = grid->getConstAccessor();
    const float bg = grid->background();
    EXPECT_FLOAT_EQ(bg, float(3 * s.h));
    EXPECT_EQ(grid->getGridClass(), openvdb::GRID_LEVEL_SET);
    openvdb::Coord lo(int(std::floor(s.bounds.min.x / s.h)), int(std::floor(s.bounds.min.y / s.h)), int(std::floor(s.bounds.min.z / s.h)));
    openvdb::Coord hi(int(std::ceil(s.bounds.max.x / s.h)), int(std::ceil(s.bounds.max.y / s.h)), int(std::ceil(s.bounds.max.z / s.h)));
    size_t active = 0, mismatches = 0, maybe = 0;
    for (int x = lo.x() - 8; x <= hi.x() + 8; ++x)
      for (int y = lo.y() - 8; y <= hi.y() + 8; ++y)
        for (int z = lo.z() - 8; z <= hi.z() + 8; ++z) {
          openvdb::Coord ijk(x, y, z);
          double d = clippedDistance(p, s.bounds, Vec3(x * s.h, y * s.h, z * s.h));
          float v = acc.getValue(ijk);
          bool on = acc.isValueOn(ijk);
          if (std::abs(d) < bg * 0.999) {
            ++active;
            if (!on || std::abs(v - d) > 1e-5 * std::max(1.0, std::abs(d))) ++mismatches;
          } else if (std::abs(d) <= bg * 1.001) {
            ++maybe;  // at the band's edge float rounding decides
          } else {
            if (on || v != (d < 0 ? -bg : bg)) ++mismatches;
          }
        }
    EXPECT_EQ(mismatches, 0u) << name;
    EXPECT_GT(active, 1000u) << name;
    size_t gridActiveInBox = 0, border = 0, outsideBand = 0;
    for (auto it = grid->cbeginValueOn(); it; ++it) {
      openvdb::Coord c = it.getCoord();
      bool inBox = c.x() >= lo.x() - 8 && c.x() <= hi.x() + 8 && c.y() >= lo.y() - 8 && c.y() <= hi.y() + 8 &&
                   c.z() >= lo.z() - 8 && c.z() <= hi.z() + 8;
      gridActiveInBox += inBox;
      double d = clippedDistance(p, s.bounds, Vec3(c.x() * s.h, c.y() * s.h, c.z() * s.h));
      border += std::abs(d) >= bg * 0.999;
      outsideBand += std::abs(d) > bg * (1 + 1e-5);
    }
    EXPECT_EQ(gridActiveInBox, s.stats.activeVoxels) << name;  // nothing active outside the checked box
    EXPECT_EQ(outsideBand, 0u) << name;  // active only inside the band, up to float ties at its edge
    EXPECT_GE(s.stats.activeVoxels, active) << name;
    EXPECT_LE(s.stats.activeVoxels, active + maybe) << name;
    EXPECT_LE(border, maybe) << name;
  }
}

TEST(Sampling, SparseEvaluatesFarFewerPointsThanDense) {
  sdf::Scene scene = sdf::parseScene(R"({"type": "sphere", "radius": 1})", "sphere");
  auto p = eval::compile(scene);
  Sampled s = sampleScene(scene, p, 256);
  double ratio = double(s.stats.sdfEvaluations) / double(s.stats.denseVoxels);
  // Surface voxels ~ 4 pi (128)^2 ~ 206k; dense ~ 16.8M. Sparse work is a narrow shell.
  EXPECT_LT(ratio, 0.25) << s.stats.sdfEvaluations << " of " << s.stats.denseVoxels;
  EXPECT_GT(s.stats.insideTiles, 0u);
  // Work grows with the surface: doubling the resolution multiplies evaluations by ~4, not 8.
  Sampled s2 = sampleScene(scene, p, 512);
  double growth = double(s2.stats.sdfEvaluations) / double(s.stats.sdfEvaluations);
  EXPECT_LT(growth, 5.0);
  EXPECT_GT(growth, 3.0);
}

TEST(Sampling, DenseModeGivesTheSameGrid) {
  sdf::Scene scene = sdf::loadSceneFile(test::scenePath("csg.json"));
  auto p = eval::compile(scene);
  Sampled sparse = sampleScene(scene, p, 48), dense = sampleScene(scene, p, 48, true);
  EXPECT_EQ(sparse.stats.activeVoxels, dense.stats.activeVoxels);
  EXPECT_GE(dense.stats.sdfEvaluations, dense.stats.denseVoxels);
  auto a = grid::vdbGrid(sparse.ls), b = grid::vdbGrid(dense.ls);
  auto bacc = b->getConstAccessor();
  for (auto it = a->cbeginValueOn(); it; ++it) EXPECT_EQ(*it, bacc.getValue(it.getCoord()));
}

TEST(Sampling, ResultDoesNotDependOnThreadCount) {
  sdf::Scene scene = sdf::loadSceneFile(test::scenePath("showcase.json"));
  auto p = eval::compile(scene);
  Sampled one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = sampleScene(scene, p, 96);
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    two = sampleScene(scene, p, 96);
  }
  auto a = grid::vdbGrid(one.ls), b = grid::vdbGrid(two.ls);
  ASSERT_EQ(a->activeVoxelCount(), b->activeVoxelCount());
  ASSERT_EQ(a->tree().leafCount(), b->tree().leafCount());
  auto bacc = b->getConstAccessor();
  for (auto it = a->cbeginValueAll(); it; ++it) ASSERT_EQ(*it, bacc.getValue(it.getCoord()));
}

TEST(Sampling, UnboundedSceneNeedsBounds) {
  sdf::Scene scene = sdf::parseScene(R"({"type": "plane"})", "plane");
  auto p = eval::compile(scene);
  double h = 0;
  try {
    grid::samplingBounds(p, scene.bounds, std::nullopt, 64, 3.0, &h);
    FAIL();
  } catch (const sdfkit::Error& e) {
    EXPECT_NE(std::string(e.what()).find("the scene is unbounded"), std::string::npos);
  }
  // With bounds, the half-space is clipped to a closed slab.
  sdf::Scene bounded = sdf::parseScene(R"({"bounds": {"min": [-1, -1, -1], "max": [1, 1, 1]}, "sdf": {"type": "plane"}})", "p");
  auto bp = eval::compile(bounded);
  Sampled s = sampleScene(bounded, bp, 32);
  EXPECT_LT(s.ls.sampleWS(Vec3(0, -0.5, 0)), 0.0);
  EXPECT_GT(s.ls.sampleWS(Vec3(0, 0.5, 0)), 0.0);
  EXPECT_GT(s.ls.sampleWS(Vec3(0, -1.05, 0)), 0.0);  // outside the bounds
}

TEST(VdbFile, RoundTrip) {
  sdf::Scene scene = sdf::loadSceneFile(test::scenePath("blob.json"));
  auto p = eval::compile(scene);
  Sampled s = sampleScene(scene, p, 64);
  std::string path = test::tmpPath("blob.vdb");
  grid::writeVdb(s.ls, path);
  grid::LevelSet back = grid::readVdb(path);
  EXPECT_EQ(back.activeVoxelCount(), s.ls.activeVoxelCount());
  EXPECT_DOUBLE_EQ(back.voxelSize(), s.h);
  EXPECT_NEAR(back.sampleWS(Vec3(0.1, 0.2, 0.3)), s.ls.sampleWS(Vec3(0.1, 0.2, 0.3)), 1e-7);
  test::writeFile(test::tmpPath("garbage.vdb"), "not a vdb");
  EXPECT_THROW(grid::readVdb(test::tmpPath("garbage.vdb")), sdfkit::Error);
}
