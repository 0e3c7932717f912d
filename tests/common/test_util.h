#pragma once
// Shared fixtures for the test suites: paths and small helpers.
#include <algorithm>
#include <filesystem>
#include <vector>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

namespace sdfkit::test {

inline std::string sourcePath(const std::string& rel) { return std::string(SDFKIT_SOURCE_DIR) + "/" + rel; }
inline std::string scenePath(const std::string& name) { return sourcePath("data/scenes/" + name); }
inline std::string tmpPath(const std::string& name) {
  std::filesystem::create_directories(SDFKIT_TEST_TMP);
  return std::string(SDFKIT_TEST_TMP) + "/" + name;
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
/// Every scene shipped in data/scenes (file names, sorted), so new examples are tested too.
inline std::vector<std::string> exampleScenes() {
  std::vector<std::string> names;
  for (auto& e : std::filesystem::directory_iterator(sourcePath("data/scenes")))
    if (e.path().extension() == ".json") names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace sdfkit::test
