#include <gtest/gtest.h>

#include <atomic>
#include <bitset>
#include <filesystem>
#include <memory>
#include <random>
#include <thread>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/math.h"
#include "core/progress.h"
#include "test_util.h"

using namespace sdfkit;
namespace fs = std::filesystem;

// Each test works in its own folder: ctest runs other suites in parallel in the shared tmp.
static std::string ownDir(const std::string& name) {
  std::string d = test::tmpPath("core_" + name);
  fs::create_directories(d);
  return d;
}

static size_t tempFilesIn(const std::string& dir) {
  size_t n = 0;
  for (auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find(".sdfkit-tmp-") != std::string::npos) ++n;
  return n;
}

TEST(AtomicFile, WritesAndReplaces) {
  std::string dir = ownDir("ok");
  std::string path = dir + "/atomic_ok.txt";
  writeBytesAtomically(path, "first");
  EXPECT_EQ(test::readFile(path), "first");
  writeBytesAtomically(path, "second");
  EXPECT_EQ(test::readFile(path), "second");
  EXPECT_EQ(tempFilesIn(dir), 0u);
}

TEST(AtomicFile, FailedWriteKeepsExistingFileAndLeavesNoTemp) {
  std::string dir = ownDir("fail");
  std::string path = dir + "/atomic_fail.txt";
  writeBytesAtomically(path, "precious");
  EXPECT_THROW(writeFileAtomically(path,
                                   [](const std::string& tmp) {
                                     test::writeFile(tmp, "partial");
                                     throw Error(ErrorKind::Io, "disk full");
                                   }),
               Error);
  EXPECT_EQ(test::readFile(path), "precious");
  EXPECT_EQ(tempFilesIn(dir), 0u);
}

TEST(AtomicFile, FailedFirstWriteCreatesNothing) {
  std::string path = test::tmpPath("atomic_never.txt");
  fs::remove(path);
  EXPECT_THROW(writeFileAtomically(path, [](const std::string&) { throw Error(ErrorKind::Io, "boom"); }), Error);
  EXPECT_FALSE(fs::exists(path));
}

TEST(AtomicFile, MissingFolderIsAClearError) {
  try {
    writeBytesAtomically("/nonexistent-sdfkit-dir/out.glb", "x");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "/nonexistent-sdfkit-dir/out.glb: cannot write: folder '/nonexistent-sdfkit-dir' does not exist");
    EXPECT_EQ(exitCodeFor(e.kind()), 2);
  }
}

TEST(NearestName, SuggestsCloseNamesOnly) {
  const char* names[] = {"sphere", "box", "round_box", "smooth_union"};
  EXPECT_EQ(nearestName("sphre", names, 4), "sphere");
  EXPECT_EQ(nearestName("smoth_union", names, 4), "smooth_union");
  EXPECT_EQ(nearestName("teapot", names, 4), "");
}

TEST(Popcount, CountsTheSetBitsOfEveryWidth) {
  // The inline bit-parallel sum (baseline x86-64) against std::bitset, on edge cases and on
  // random words of every density.
  for (uint64_t x : {uint64_t(0), ~uint64_t(0), uint64_t(1), uint64_t(1) << 63, uint64_t(0x8000000080000001ull)})
    EXPECT_EQ(popcount64(x), std::bitset<64>(x).count()) << x;
  std::mt19937_64 rng(7);
  for (int i = 0; i < 20000; ++i) {
    uint64_t x = rng();
    for (int k = i % 4; k > 0; --k) x &= rng();  // sparser words
    if (i % 5 == 0) x = ~x;                       // denser ones
    ASSERT_EQ(popcount64(x), std::bitset<64>(x).count()) << x;
  }
}

// progressAdvance (core/progress.h) from one job's thread while another job's stages begin and
// end: the advance must never reach a stage that is being destroyed (a library user with a sink
// running two jobs at once). The race is what this test is for, and only a TSan build sees it
// (CI's TSan subset runs test_core): there it reported the stage's free racing with the advance
// in 3 runs of 3 before the fix. In other builds it checks that every stage begins and ends.
TEST(Progress, AdvanceFromAnotherThreadWhileStagesEnd) {
  struct Sink final : sdfkit::ProgressSink {
    std::atomic<int> begun{0}, ended{0};
    void begin(const std::string&, uint64_t) override { begun++; }
    void update(uint64_t) override {}
    void end() override { ended++; }
  } sink;
  sdfkit::setProgressSink(&sink);
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> advances{0};
  std::thread other([&] {
    while (!stop.load()) sdfkit::progressAdvance(1), advances++;
  });
  for (int i = 0; i < 200000; ++i) {
    auto stage = std::make_unique<sdfkit::ProgressStage>("stage", 1000);
    stage->add(1);
  }
  stop = true;
  other.join();
  sdfkit::setProgressSink(nullptr);
  EXPECT_EQ(sink.begun.load(), 200000);
  EXPECT_EQ(sink.ended.load(), 200000);
  EXPECT_GT(advances.load(), 0u);
}
