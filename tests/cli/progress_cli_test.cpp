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
