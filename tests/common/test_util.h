#pragma once
// Shared fixtures for the test suites: paths and small helpers.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <vector>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

namespace sdfkit::test {

inline std::string sourcePath(const std::string& rel) { return std::string(SDFKIT_SOURCE_DIR) + "/" + rel; }
inline std::string scenePath(const std::string& name) { return sourcePath("data/scenes/" + name); }
/// A path in this test process's own folder (SDFKIT_TEST_TMP/p<pid>): ctest runs every test in
/// its own process, in parallel, so two tests never share a file even when they use one name.
/// The folder is removed when the process ends with every test passed (kept after a failure,
/// or always with SDFKIT_KEEP_TEST_TMP=1), so repeated runs do not fill the disk.
inline std::string tmpPath(const std::string& name) {
  struct Folder {
    std::string path;
    Folder() : path(std::string(SDFKIT_TEST_TMP) + "/p" + std::to_string(::getpid())) {
      std::filesystem::remove_all(path);  // a folder left by an earlier process with the same pid
      std::filesystem::create_directories(path);
    }
    ~Folder() {
      std::error_code ec;
      if (!std::getenv("SDFKIT_KEEP_TEST_TMP") && ::testing::UnitTest::GetInstance()->Passed())
        std::filesystem::remove_all(path, ec);
    }
  };
  static const Folder folder;
  return folder.path + "/" + name;
}
inline std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
inline void writeFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}
/// What a command printed and its exit code (-1 when it did not exit normally).
struct CommandResult {
  int code = -1;
  std::string out, err;
};

/// Runs a shell command; stderr goes to a per-process file so parallel suites do not mix.
inline CommandResult runCommand(const std::string& command) {
  const std::string errPath = tmpPath("stderr_" + std::to_string(::getpid()) + ".txt");
  const std::string cmd = command + " 2>" + errPath;
  CommandResult r;
  FILE* pipe = popen(cmd.c_str(), "r");
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = readFile(errPath);
  return r;
}

/// Runs the sdfkit executable with the given arguments.
inline CommandResult runSdfkit(const std::string& args) { return runCommand(std::string(SDFKIT_BINARY) + " " + args); }

/// Every scene shipped in data/scenes (file names, sorted), so new examples are tested too.
inline std::vector<std::string> exampleScenes() {
  std::vector<std::string> names;
  for (auto& e : std::filesystem::directory_iterator(sourcePath("data/scenes")))
    if (e.path().extension() == ".json") names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

/// True when the example scene has mesh or grid nodes: those read files, which only the
/// pipeline's loader does (sdfkit::loadScene); tests of the lower modules skip them.
inline bool hasFileNodes(const std::string& name) {
  const std::string text = readFile(scenePath(name));
  for (const char* t : {"\"type\": \"mesh\"", "\"type\": \"grid\"", "\"type\":\"mesh\"", "\"type\":\"grid\""})
    if (text.find(t) != std::string::npos) return true;
  return false;
}

/// The example scenes made of catalogue nodes only (every one a module below the pipeline reads).
inline std::vector<std::string> catalogueScenes() {
  std::vector<std::string> names;
  for (const std::string& n : exampleScenes())
    if (!hasFileNodes(n)) names.push_back(n);
  return names;
}

}  // namespace sdfkit::test
