#include "harness.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/error.h"
#include "eval/program.h"
#include "grid/level_set.h"
#include "io/mesh_file.h"
#include "sdf/scene.h"

namespace sdfkit::fuzz {
namespace {

[[noreturn]] void finding(const std::string& target, const std::string& what) {
  std::fprintf(stderr, "fuzz %s: finding: %s\n", target.c_str(), what.substr(0, 4000).c_str());
  std::abort();
}

void checkMessage(const std::string& target, const Error& e) {
  const std::string msg = e.what();
  if (msg.size() > kMaxMessage) finding(target, "error message of " + std::to_string(msg.size()) + " bytes: " + msg.substr(0, 300));
  if (msg.find('\n') != std::string::npos) finding(target, "error message of several lines: " + msg.substr(0, 300));
  if (msg.empty()) finding(target, "empty error message");
}

/// The readers take a path (OpenMesh, tinygltf and OpenVDB choose the format by extension),
/// so the input is written to a file of this process (TMPDIR, named by the pid), reused for
/// every input and removed at exit.
struct InputFiles {
  std::vector<std::string> paths;
  ~InputFiles() {
    for (const std::string& p : paths) std::remove(p.c_str());
  }
};
InputFiles g_inputFiles;

std::string inputFile(const std::string& ext) {
  const char* dir = std::getenv("TMPDIR");
  std::string path = std::string(dir && *dir ? dir : "/tmp") + "/sdfkit-fuzz-" + std::to_string(::getpid()) + "." + ext;
  if (std::find(g_inputFiles.paths.begin(), g_inputFiles.paths.end(), path) == g_inputFiles.paths.end())
    g_inputFiles.paths.push_back(path);
  return path;
}

void writeInput(const std::string& path, const uint8_t* data, size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
  out.close();
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write %s\n", path.c_str());
    std::abort();
  }
}

/// A result the reader returned must be self-consistent (indices in range, one normal and
/// material per element where present).
void checkMesh(const std::string& target, const mesh::Mesh& m) {
  if (m.indices.size() % 3 != 0) finding(target, "index count not a multiple of 3");
  for (uint32_t i : m.indices)
    if (i >= m.positions.size()) finding(target, "index out of range");
  if (!m.normals.empty() && m.normals.size() != m.positions.size()) finding(target, "normals do not match positions");
  if (!m.triangleMaterial.empty() && m.triangleMaterial.size() != m.triangleCount())
    finding(target, "materials do not match triangles");
  for (int32_t mat : m.triangleMaterial)
    if (mat < 0 || size_t(mat) >= m.materials.size()) finding(target, "material index out of range");
}

}  // namespace

int runTarget(const std::string& target, const uint8_t* data, size_t size) {
  try {
    if (target == "scene") {
      sdf::Scene scene = sdf::parseScene(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json");
      eval::Program program = eval::compile(scene);
      (void)program;
    } else if (target == "vdb") {
      const std::string path = inputFile("vdb");
      writeInput(path, data, size);
      grid::LevelSet ls = grid::readVdb(path);
      (void)ls;
    } else if (target == "glb" || target == "gltf" || target == "obj" || target == "ply" || target == "stl" ||
               target == "off") {
      const std::string path = inputFile(target);
      writeInput(path, data, size);
      checkMesh(target, io::readMesh(path));
    } else {
      throw std::invalid_argument("unknown fuzz target '" + target + "'");
    }
  } catch (const Error& e) {
    checkMessage(target, e);
  } catch (const std::invalid_argument&) {
    throw;
  } catch (const std::exception& e) {
    finding(target, std::string("exception that is not sdfkit::Error: ") + e.what());
  } catch (...) {
    finding(target, "unknown exception");
  }
  return 0;
}

}  // namespace sdfkit::fuzz
