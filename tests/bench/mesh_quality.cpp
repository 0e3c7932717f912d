// Prints the meshing quality figures of docs/meshing.md: sharpness on an axis-aligned and a
// rotated box (distance from each true corner to the nearest vertex, area-weighted mean angle
// between triangle normals and the true face normals) and accuracy on smooth scenes (largest
// |SDF| at mesh vertices), for every mesher. Run: build/tests/bench/sdfkit_mesh_quality
#include <glm/gtc/constants.hpp>
#include <glm/gtc/quaternion.hpp>

#include <cstdio>

#include "eval/program.h"
#include "grid/level_set.h"
#include "mesh/contour.h"
#include "mesh/vdb_mesher.h"
#include "mesh_fixtures.h"
#include "sdf/scene.h"

using namespace sdfkit;

static mesh::Mesh run(const char* method, const sdf::Scene& scene, const eval::Program& p, int res, double* h) {
  grid::SampleOptions opt = grid::sampleOptionsFor(p, scene.bounds, std::nullopt, res);
  *h = opt.voxelSize;
  grid::LevelSet ls = grid::sample(p, opt);
  std::string m = method;
  if (m == "vdb") return mesh::meshVdb(ls, &p, {});
  return mesh::contourLevelSet(ls, &p, m == "mc" ? mesh::ContourMethod::MarchingCubes : mesh::ContourMethod::DualContouring, {});
}

int main() {
  const Vec3 he(0.53, 0.41, 0.29), off(0.013, -0.021, 0.007);
  const glm::dquat q = glm::angleAxis(glm::radians(30.0), glm::normalize(Vec3(1, 2, 3)));
  const char* boxes[2] = {
      R"({"type": "translate", "offset": [0.013, -0.021, 0.007], "child": {"type": "box", "half_extents": [0.53, 0.41, 0.29]}})",
      R"({"type": "translate", "offset": [0.013, -0.021, 0.007], "child": {"type": "rotate", "axis": [1, 2, 3], "degrees": 30, "child": {"type": "box", "half_extents": [0.53, 0.41, 0.29]}}})"};
  std::printf("| mesher | box | worst corner distance (voxels) | mean normal error (degrees) | triangles |\n|---|---|---|---|---|\n");
  for (const char* method : {"dc", "mc", "vdb"})
    for (int b = 0; b < 2; ++b) {
      sdf::Scene scene = sdf::parseScene(boxes[b], "box");
      auto p = eval::compile(scene);
      double h = 0;
      mesh::Mesh m = run(method, scene, p, 64, &h);
      std::vector<Vec3> corners;
      for (int c = 0; c < 8; ++c) {
        Vec3 local(c & 1 ? he.x : -he.x, c & 2 ? he.y : -he.y, c & 4 ? he.z : -he.z);
        corners.push_back((b ? q * local : local) + off);
      }
      const double worst = test::worstCornerVoxels(m, corners, h), meanAngle = test::meanNormalErrorDegrees(m, p);
      std::printf("| %s | %s | %.4f | %.3f | %zu |\n", method, b ? "rotated" : "axis-aligned", worst, meanAngle, m.triangleCount());
    }
  std::printf("\n| mesher | scene | resolution | max abs SDF at vertices (voxels) | mean (voxels) |\n|---|---|---|---|---|\n");
  for (const char* method : {"dc", "mc", "vdb"})
    for (const char* name : {"sphere", "blob.json", "showcase.json"}) {
      sdf::Scene scene = std::string(name) == "sphere"
                             ? sdf::parseScene(R"({"type": "sphere", "radius": 1})", "sphere")
                             : sdf::loadSceneFile(std::string(SDFKIT_SOURCE_DIR) + "/data/scenes/" + name);
      auto p = eval::compile(scene);
      double h = 0;
      mesh::Mesh m = run(method, scene, p, 128, &h);
      double worst = 0, sum = 0;
      for (const Vec3f& v : m.positions) {
        double d = std::abs(p.distance(Vec3(v)));
        worst = std::max(worst, d);
        sum += d;
      }
      std::printf("| %s | %s | 128 | %.4f | %.5f |\n", method, name, worst / h, sum / double(m.positions.size()) / h);
    }
  return 0;
}
