// Uses one module of the installed sdfkit: parse a scene and evaluate its SDF at points.
// Prints the distances at the origin and at (2, 0, 0) of a unit sphere: -1 and 1.
#include <sdfkit/eval/program.h>
#include <sdfkit/sdf/scene.h>

#include <cstdio>

int main() {
  sdfkit::sdf::Scene scene = sdfkit::sdf::parseScene(R"({"sdf": {"type": "sphere", "radius": 1}})", "eval_only");
  sdfkit::eval::Program program = sdfkit::eval::compile(scene);
  std::printf("%g %g\n", program.distance({0, 0, 0}), program.distance({2, 0, 0}));
  return 0;
}
