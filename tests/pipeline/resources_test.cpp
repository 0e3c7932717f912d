// The memory estimate and limit as library calls (pipeline/resources.h): the estimate against the
// real counts of a job, the refusal before allocating (ErrorKind::Resources), the options it reads.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "core/error.h"
#include "pipeline/pipeline.h"
#include "pipeline/resources.h"

using namespace sdfkit;

namespace {
Scene sphere() { return parseScene(R"({"sdf": {"type": "sphere", "radius": 1}})", "sphere.json"); }
}  // namespace

TEST(Resources, EstimateOfASphereIsCloseToTheRealBand) {
  // A unit sphere at 384: the band of a resolved surface; the coarse passes (64, 128) extrapolate.
  const Scene s = sphere();
  const eval::Program program = eval::compile(s);
  MeshOptions o;
  o.resolution = 384;
  const ResourceEstimate e = estimateMesh(s, program, o);
  EXPECT_EQ(program.evaluationCount(), 0u);  // the passes ran on a copy
  MeshResult m = meshScene(s, program, o);
  EXPECT_TRUE(e.coarsePasses);
  EXPECT_DOUBLE_EQ(e.voxelSize, m.report.voxelSize);
  const double voxels = double(e.activeVoxels) / double(m.report.activeVoxels);
  const double triangles = double(e.triangles) / double(m.report.triangles);
  EXPECT_GT(voxels, 0.8);
  EXPECT_LT(voxels, 1.25);
  EXPECT_GT(triangles, 0.8);
  EXPECT_LT(triangles, 1.6);
}

TEST(Resources, AJobAboveTheLimitIsRefusedWithTheFileAndAFittingVoxelSize) {
  const Scene s = sphere();
  MeshOptions o;
  o.resolution = 8192;
  o.maxMemory = uint64_t(1) << 30;
  std::string what;
  try {
    meshScene(s, o);
    FAIL() << "expected a refusal";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Resources);
    EXPECT_EQ(exitCodeFor(e.kind()), 3);
    EXPECT_EQ(e.option(), "");
    what = e.what();
  }
  EXPECT_EQ(what.rfind("sphere.json: the job would need about ", 0), 0u) << what;
  const std::string marker = "above max_memory 1.0 GB; a voxel size of ";
  const size_t at = what.find(marker);
  ASSERT_NE(at, std::string::npos) << what;
  // The voxel size it suggests fits the same limit, and is not needlessly coarse.
  const double fits = std::stod(what.substr(at + marker.size()));
  const eval::Program program = eval::compile(s);
  o.resolution.reset();
  o.voxelSize = fits;
  const ResourceEstimate e = estimateMesh(s, program, o);
  EXPECT_LT(e.peakBytes, double(*o.maxMemory));
  EXPECT_GT(e.peakBytes, 0.5 * double(*o.maxMemory));
  EXPECT_NO_THROW(refuseAbove(e, *o.maxMemory, "sphere.json"));
}

TEST(Resources, SamplingHasTheSameLimitAndAnOrdinaryJobPasses) {
  const Scene s = sphere();
  SampleOptions o;
  o.resolution = 4096;
  o.maxMemory = uint64_t(256) << 20;
  try {
    sample(s, o);
    FAIL() << "expected a refusal";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Resources);
  }
  o.resolution = 64;
  EXPECT_GT(sample(s, o).report.stats.activeVoxels, 0u);
  o.maxMemory = 0;
  try {
    sample(s, o);
    FAIL() << "expected an option error";
  } catch (const Error& e) {
    EXPECT_EQ(e.option(), "max_memory");
    EXPECT_EQ(std::string(e.what()), "max_memory: expected a positive size such as 4G or 512M");
  }
  EXPECT_GT(defaultMaxMemory(), uint64_t(0));
}
