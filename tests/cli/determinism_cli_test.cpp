// Output bytes do not depend on the thread count (--threads 1, 2, 8) for every mesher, the
// sampler and every tracer, through the command line. TBB never runs more threads than the
// machine has cores: on a machine with fewer than 8 cores, --threads 8 runs as many as it has.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "test_util.h"

using namespace sdfkit;

namespace {

/// Runs `args -o <out> --threads n` for n = 1, 2, 8 and expects identical, non-empty bytes.
void expectSameBytesForEveryThreadCount(const std::string& name, const std::string& args, const std::string& ext) {
  std::string first;
  for (int threads : {1, 2, 8}) {
    SCOPED_TRACE(name + " --threads " + std::to_string(threads));
    const std::string out = test::tmpPath(name + "_t" + std::to_string(threads) + ext);
    test::CommandResult r = test::runSdfkit(args + " -o " + out + " --threads " + std::to_string(threads));
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string bytes = test::readFile(out);
    ASSERT_GT(bytes.size(), 100u);
    if (threads == 1) first = bytes;
    else EXPECT_TRUE(bytes == first) << "bytes differ from --threads 1";
  }
}

}  // namespace

TEST(Determinism, EveryMesherGivesTheSameBytesForOneTwoAndEightThreads) {
  for (const char* method : {"dc", "mc", "vdb"}) {
    expectSameBytesForEveryThreadCount(std::string("mesh_") + method,
                                       "mesh " + test::scenePath("showcase.json") + " --resolution 80 --method " + method,
                                       ".glb");
  }
}

TEST(Determinism, MeshingALevelSetGivesTheSameBytesForOneTwoAndEightThreads) {
  const std::string vdb = test::tmpPath("det_input.vdb");
  ASSERT_EQ(test::runSdfkit("sample " + test::scenePath("materials.json") + " -o " + vdb + " --resolution 64").code, 0);
  for (const char* method : {"dc", "mc", "vdb"})
    expectSameBytesForEveryThreadCount(std::string("mesh_vdb_") + method, "mesh " + vdb + " --method " + method, ".glb");
}

TEST(Determinism, SampleGivesTheSameBytesForOneTwoAndEightThreads) {
  expectSameBytesForEveryThreadCount("sample", "sample " + test::scenePath("twisted.json") + " --resolution 96", ".vdb");
}

TEST(Determinism, EveryTracerGivesTheSameBytesForOneTwoAndEightThreads) {
  for (const char* tracer : {"sphere", "enhanced", "segment", "vdb"}) {
    expectSameBytesForEveryThreadCount(std::string("render_") + tracer,
                                       "render " + test::scenePath("showcase.json") + " --width 96 --height 64 --shadows --ao " +
                                           (std::string(tracer) == "vdb" ? "--resolution 64 " : "") + "--tracer " + tracer,
                                       ".png");
  }
}
