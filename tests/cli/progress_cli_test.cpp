// The progress bar (apps/sdfkit/progress_bar.cpp) on a pseudo-terminal (util-linux `script`),
// its absence without one, and -q.
#include <gtest/gtest.h>

#include <string>

#include "test_util.h"

namespace test = sdfkit::test;

namespace {

/// Runs sdfkit ARGS with stdin, stdout and stderr on a pseudo-terminal, except stdout, which goes
/// to `stdoutFile`; returns what the terminal showed (stderr, then script's own echo of nothing).
test::CommandResult onTerminal(const std::string& args, const std::string& stdoutFile) {
  // SDFKIT_PROGRESS_AFTER=0: the bar draws from the first update (no dependence on speed).
  return test::runCommand("SDFKIT_PROGRESS_AFTER=0 script -qfec \"" + std::string(SDFKIT_BINARY) + " " + args + " > " + stdoutFile + "\" /dev/null");
}

}  // namespace

TEST(Progress, ABarWithStageAndEstimateIsDrawnOnATerminalOnStderrOnly) {
  const std::string out = test::tmpPath("bar.glb"), stdoutFile = test::tmpPath("bar.stdout");
  test::CommandResult r = onTerminal("mesh " + test::scenePath("csg.json") + " -o " + out + " --resolution 384", stdoutFile);
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("meshing ["), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("% "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" s left"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\r\033[K"), std::string::npos);  // redrawn in place, erased at the end
  const std::string printed = test::readFile(stdoutFile);
  EXPECT_NE(printed.find("wrote "), std::string::npos) << printed;
  EXPECT_EQ(printed.find("meshing ["), std::string::npos) << printed;  // not on stdout
  EXPECT_EQ(printed.find('\r'), std::string::npos);
}

TEST(Progress, NothingIsDrawnWhenStderrIsNotATerminal) {
  const std::string out = test::tmpPath("nobar.glb");
  test::CommandResult r =
      test::runCommand("SDFKIT_PROGRESS_AFTER=0 " + std::string(SDFKIT_BINARY) + " mesh " + test::scenePath("csg.json") + " -o " + out + " --resolution 384");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("meshing"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\r'), std::string::npos);
  EXPECT_EQ(r.err.find('\033'), std::string::npos);
}

TEST(Progress, QuietSilencesWarningsAndTheBar) {
  // showcase.json at the default resolution warns about sign changes the grid missed.
  const std::string out = test::tmpPath("q.glb"), stdoutFile = test::tmpPath("q.stdout");
  test::CommandResult loud = test::runSdfkit("mesh " + test::scenePath("showcase.json") + " -o " + out);
  ASSERT_EQ(loud.code, 0) << loud.err;
  ASSERT_NE(loud.err.find("warning:"), std::string::npos) << "the scene no longer warns; pick another";
  for (const std::string& args : {"-q mesh " + test::scenePath("showcase.json") + " -o " + out,
                                  "mesh " + test::scenePath("showcase.json") + " -o " + out + " --quiet"}) {
    test::CommandResult r = test::runSdfkit(args);
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(r.err, "") << args;
  }
  test::CommandResult t = onTerminal("mesh " + test::scenePath("csg.json") + " -o " + out + " --resolution 384 -q", stdoutFile);
  EXPECT_EQ(t.code, 0) << t.out;
  EXPECT_EQ(t.out.find("meshing"), std::string::npos) << t.out;
  EXPECT_EQ(t.out.find("warning"), std::string::npos) << t.out;
}

// The stages after meshing draw bars with an estimate too: writing (the writers count their
// items), decimation to a triangle budget (the decimater's collapses), checking (its steps by
// their measured shares). Steps of 1 % or more always reach the bar, so what it shows does not
// depend on the machine's speed.
TEST(Progress, WritingDecimatingAndCheckingDrawBarsWithAnEstimate) {
  const std::string stl = test::tmpPath("bar_write.stl"), glb = test::tmpPath("bar_dec.glb");
  const std::string stdoutFile = test::tmpPath("bar_more.stdout");
  struct Case {
    std::string args, stage;
  };
  const Case cases[] = {
      {"mesh " + test::scenePath("csg.json") + " -o " + stl + " --resolution 256", "writing ["},
      {"mesh " + test::scenePath("csg.json") + " -o " + glb + " --resolution 48 --max-triangles 2000", "decimating ["},
      {"check " + glb + " " + test::scenePath("csg.json"), "checking ["},
  };
  for (const Case& c : cases) {
    test::CommandResult r = onTerminal(c.args, stdoutFile);
    ASSERT_EQ(r.code, 0) << c.args << "\n" << r.out;
    const size_t at = r.out.find(c.stage);
    ASSERT_NE(at, std::string::npos) << r.out;
    EXPECT_NE(r.out.find(" s left", at), std::string::npos) << c.stage << "\n" << r.out;
  }
  // An error bound only: how many collapses there will be is not known; the stage is named.
  test::CommandResult r = onTerminal("mesh " + test::scenePath("csg.json") + " -o " + glb + " --resolution 32 --decimate 0.5vox", stdoutFile);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("decimating ..."), std::string::npos) << r.out;
}
