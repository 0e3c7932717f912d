#pragma once
// Shared fixtures for the test suites: paths and small helpers.
#include <filesystem>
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
inline const char* kExampleScenes[] = {"showcase.json", "csg.json", "blob.json", "materials.json"};

}  // namespace sdfkit::test
