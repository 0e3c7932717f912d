// No data loss (docs/testing.md): a run killed with SIGKILL at a named point of the atomic
// writer (SDFKIT_TEST_KILL_AT, lib/core/atomic_file.h) leaves an existing output intact, and the
// next run leaves no temporary behind; an output that names an input is refused.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "test_util.h"

using namespace sdfkit;
namespace fs = std::filesystem;

namespace {

/// How a child process ended.
struct Ended {
  bool killed = false;  ///< by SIGKILL
  int code = -1;        ///< exit code when it exited
};

/// Runs sdfkit with the arguments and, when killAt is not empty, SDFKIT_TEST_KILL_AT=killAt.
/// stdout and stderr go to /dev/null (the assertions are on files and on how it ended).
Ended runWithKillPoint(const std::vector<std::string>& args, const std::string& killAt) {
  pid_t pid = fork();
  if (pid == 0) {
    if (killAt.empty()) unsetenv("SDFKIT_TEST_KILL_AT");
    else setenv("SDFKIT_TEST_KILL_AT", killAt.c_str(), 1);
    if (!freopen("/dev/null", "w", stdout) || !freopen("/dev/null", "w", stderr)) _exit(126);
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(SDFKIT_BINARY));
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(SDFKIT_BINARY, argv.data());
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  Ended e;
  e.killed = WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
  if (WIFEXITED(status)) e.code = WEXITSTATUS(status);
  return e;
}

std::vector<std::string> tempsIn(const std::string& dir) {
  std::vector<std::string> found;
  for (auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find(".sdfkit-tmp-") != std::string::npos) found.push_back(e.path().string());
  return found;
}

struct Job {
  const char* name;
  std::vector<std::string> args;  ///< with OUT for the output path
  const char* extension;
};

std::vector<std::string> withOutput(std::vector<std::string> args, const std::string& out) {
  for (std::string& a : args)
    if (a == "OUT") a = out;
  return args;
}

const std::vector<Job>& jobs() {
  static const std::vector<Job> j = {
      {"mesh_glb", {"mesh", test::scenePath("csg.json"), "-o", "OUT", "--resolution", "32"}, ".glb"},
      {"mesh_ply", {"mesh", test::scenePath("csg.json"), "-o", "OUT", "--resolution", "32"}, ".ply"},
      {"sample_vdb", {"sample", test::scenePath("blob.json"), "-o", "OUT", "--resolution", "32"}, ".vdb"},
      {"render_png", {"render", test::scenePath("blob.json"), "-o", "OUT", "--width", "32", "--height", "24"}, ".png"},
  };
  return j;
}

const char* const kKillPoints[] = {"after-temp-open", "mid-write", "before-rename"};

}  // namespace

// Every job killed at every point before the rename: the old output is untouched, the killed
// run's temporary is there (the kill happened inside the writer, not before it), and the next
// run replaces the output and removes that temporary.
TEST(NoDataLoss, KilledBeforeTheRenameLeavesTheOldOutputAndTheNextRunNoTemporary) {
  for (const Job& job : jobs()) {
    for (const char* point : kKillPoints) {
      SCOPED_TRACE(std::string(job.name) + " killed at " + point);
      const std::string dir = test::tmpPath(std::string("kill_") + job.name + "_" + point);
      fs::create_directories(dir);
      const std::string out = dir + "/out" + job.extension;
      test::writeFile(out, "old contents");
      Ended killed = runWithKillPoint(withOutput(job.args, out), point);
      ASSERT_TRUE(killed.killed) << "exit code " << killed.code;
      EXPECT_EQ(test::readFile(out), "old contents");
      EXPECT_EQ(tempsIn(dir).size(), 1u) << "the killed run's temporary";
      Ended next = runWithKillPoint(withOutput(job.args, out), "");
      ASSERT_FALSE(next.killed);
      EXPECT_EQ(next.code, 0);
      EXPECT_NE(test::readFile(out), "old contents");
      EXPECT_GT(fs::file_size(out), 12u);
      EXPECT_TRUE(tempsIn(dir).empty());
    }
  }
}

// Killed right after the rename: the output is the complete new file, the same bytes as an
// uninterrupted run writes.
TEST(NoDataLoss, KilledAfterTheRenameLeavesTheCompleteNewOutput) {
  for (const Job& job : jobs()) {
    SCOPED_TRACE(job.name);
    const std::string dir = test::tmpPath(std::string("kill_after_") + job.name);
    fs::create_directories(dir);
    const std::string out = dir + "/out" + job.extension, reference = dir + "/reference" + job.extension;
    test::writeFile(out, "old contents");
    ASSERT_TRUE(runWithKillPoint(withOutput(job.args, out), "after-rename").killed);
    ASSERT_EQ(runWithKillPoint(withOutput(job.args, reference), "").code, 0);
    EXPECT_EQ(test::readFile(out), test::readFile(reference));
    EXPECT_TRUE(tempsIn(dir).empty());
  }
}

// Two files that belong together (.gltf and its .bin; .obj and its .mtl): killed before the
// renames, both old files stay; killed after them, both are the new files, the same bytes as an
// uninterrupted run (never a new companion next to an old main file).
TEST(NoDataLoss, KilledGltfOrObjKeepsItsTwoFilesTogether) {
  struct Pair {
    const char* main;
    const char* companion;
    const char* scene;
  };
  for (const Pair& pr : {Pair{"m.gltf", "m.bin", "csg.json"}, Pair{"m.obj", "m.mtl", "materials.json"}}) {
    for (const char* point : {"after-temp-open", "mid-write", "before-rename", "after-rename"}) {
      SCOPED_TRACE(std::string(pr.main) + " killed at " + point);
      const std::string dir = test::tmpPath(std::string("kill_pair_") + pr.main + "_" + point);
      const std::string refDir = dir + "/reference";
      fs::create_directories(refDir);
      const std::string out = dir + "/" + pr.main, companion = dir + "/" + pr.companion;
      test::writeFile(out, "old main");
      test::writeFile(companion, "old companion");
      auto args = [&](const std::string& o) {
        return std::vector<std::string>{"mesh", test::scenePath(pr.scene), "-o", o, "--resolution", "32"};
      };
      ASSERT_TRUE(runWithKillPoint(args(out), point).killed);
      if (std::string(point) != "after-rename") {
        EXPECT_EQ(test::readFile(out), "old main");
        EXPECT_EQ(test::readFile(companion), "old companion");
        EXPECT_EQ(tempsIn(dir).size(), 2u) << "the killed run's two temporaries";
        ASSERT_EQ(runWithKillPoint(args(out), "").code, 0);
      }
      ASSERT_EQ(runWithKillPoint(args(refDir + "/" + pr.main), "").code, 0);
      EXPECT_EQ(test::readFile(out), test::readFile(refDir + "/" + pr.main));
      EXPECT_EQ(test::readFile(companion), test::readFile(refDir + "/" + pr.companion));
      EXPECT_TRUE(tempsIn(dir).empty());
    }
  }
}

// A temporary whose process is alive (another run writing the same target now) is kept;
// one of a process that is gone is removed; other files are not touched.
TEST(NoDataLoss, OnlyTemporariesOfFinishedProcessesAreRemoved) {
  const std::string dir = test::tmpPath("stale_temps");
  fs::create_directories(dir);
  const std::string out = dir + "/out.glb";
  // A pid that is surely gone: a child that has exited and been reaped.
  pid_t gone = fork();
  if (gone == 0) _exit(0);
  waitpid(gone, nullptr, 0);
  const std::string stale = dir + "/.out.sdfkit-tmp-" + std::to_string(gone) + ".glb";
  const std::string live = dir + "/.out.sdfkit-tmp-" + std::to_string(getpid()) + ".glb";
  const std::string otherTarget = dir + "/.other.sdfkit-tmp-" + std::to_string(gone) + ".glb";
  const std::string notATemp = dir + "/.out.sdfkit-tmp-12x.glb";
  for (const std::string& f : {stale, live, otherTarget, notATemp}) test::writeFile(f, "partial");
  ASSERT_EQ(runWithKillPoint({"mesh", test::scenePath("csg.json"), "-o", out, "--resolution", "32"}, "").code, 0);
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(live));
  EXPECT_TRUE(fs::exists(otherTarget));
  EXPECT_TRUE(fs::exists(notATemp));
}

// An output that is an input (the same name, another spelling of it, a link to it) is refused
// before any work, with exit code 2, and the input is unchanged.
TEST(OutputPath, AnOutputThatIsAnInputIsRefused) {
  const std::string dir = test::tmpPath("out_is_in");
  fs::create_directories(dir);
  const std::string vdb = dir + "/blob.vdb";
  ASSERT_EQ(test::runSdfkit("sample " + test::scenePath("blob.json") + " -o " + vdb + " --resolution 24").code, 0);
  const std::string vdbBytes = test::readFile(vdb);
  const std::string scene = dir + "/scene.json";
  fs::copy_file(test::scenePath("blob.json"), scene);
  const std::string sceneBytes = test::readFile(scene);
  fs::create_symlink(scene, dir + "/link.png");
  fs::create_hard_link(vdb, dir + "/hard.glb");

  struct Case {
    std::string args, input;
  };
  const std::vector<Case> cases = {
      {"mesh " + scene + " -o " + dir + "/../out_is_in/scene.json", scene},
      {"mesh " + vdb + " -o " + dir + "/hard.glb", vdb},
      {"sample " + scene + " -o " + scene + " --resolution 24", scene},
      {"render " + scene + " -o " + dir + "/link.png --width 8 --height 8", scene},
      {"render " + vdb + " -o " + dir + "/x.png --heatmap " + vdb + " --width 8 --height 8", vdb},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.args);
    test::CommandResult r = test::runSdfkit(c.args);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find("would overwrite the input " + c.input), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
  }
  test::CommandResult twice =
      test::runSdfkit("render " + scene + " -o " + dir + "/a.png --heatmap " + dir + "/./a.png --width 8 --height 8");
  EXPECT_EQ(twice.code, 2) << twice.err;
  EXPECT_NE(twice.err.find("given twice as an output"), std::string::npos) << twice.err;
  EXPECT_FALSE(fs::exists(dir + "/a.png"));
  EXPECT_EQ(test::readFile(vdb), vdbBytes);
  EXPECT_EQ(test::readFile(scene), sceneBytes);
}
