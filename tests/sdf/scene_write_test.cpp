// The JSON writer: reading, writing and reading again gives the same scene and the same program,
// for every example scene and a catalogue of every node type and form.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <set>

#include "core/error.h"
#include "same_program.h"
#include "sdf/scene.h"
#include "sdf/scene_write.h"
#include "test_util.h"

using namespace sdfkit;
using namespace sdfkit::sdf;

namespace {

/// The custom function of the catalogue row (a unit sphere as code).
struct UnitSphere final : CustomFunction {
  void evaluate(const double* x, const double* y, const double* z, size_t n, double* out) const override {
    for (size_t i = 0; i < n; ++i) out[i] = std::sqrt(x[i] * x[i] + y[i] * y[i] + z[i] * z[i]) - 1.0;
  }
};
const CustomResolver kFunctions = [](const std::string& name) -> std::shared_ptr<const CustomFunction> {
  static const auto sphere = std::make_shared<const UnitSphere>();
  return name == "unit_sphere" ? sphere : nullptr;
};
Scene readScene(const std::string& text, const std::string& source) { return sdf::parseScene(text, source, kFunctions); }

void expectRoundTrip(const Scene& a) {
  std::string text = writeScene(a);
  Scene b = readScene(text, a.sourceName);
  test::expectSameScene(a, b);
  EXPECT_EQ(writeScene(b), text) << "writing is not idempotent";
}

/// Every node type, and the forms of those with several (rotate, scale, repeat, displace).
const std::vector<std::string>& catalogue() {
  static const std::vector<std::string> c = {
      R"({"type": "sphere", "radius": 0.8})",
      R"({"type": "custom", "function": "unit_sphere", "min": [-1, -1, -1], "max": [1, 1, 1.5], "lipschitz": 1.5})",
      R"({"type": "box", "half_extents": [0.8, 0.5, 0.3]})",
      R"({"type": "round_box", "half_extents": [0.8, 0.5, 0.3], "radius": 0.1})",
      R"({"type": "torus", "major_radius": 0.8, "minor_radius": 0.2})",
      R"({"type": "capsule", "a": [-0.5, 0, 0], "b": [0.6, 0.3, 0.1], "radius": 0.3})",
      R"({"type": "cylinder", "radius": 0.6, "half_height": 0.8})",
      R"({"type": "plane", "normal": [1, 2, 0.5], "offset": 0.3})",
      R"({"type": "gyroid", "period": 1.0, "thickness": 0.08})",
      R"({"type": "schwarz_p", "period": 1.3, "thickness": 0.08})",
      R"({"type": "box_frame", "half_extents": [0.8, 0.6, 0.5], "thickness": 0.1})",
      R"({"type": "capped_torus", "major_radius": 0.8, "minor_radius": 0.2, "angle": 120})",
      R"({"type": "link", "half_length": 0.3, "major_radius": 0.5, "minor_radius": 0.12})",
      R"({"type": "infinite_cylinder", "radius": 0.6})",
      R"({"type": "rounded_cylinder", "radius": 0.6, "rounding": 0.15, "half_height": 0.8})",
      R"({"type": "cone", "half_height": 0.6, "radius1": 0.7, "radius2": 0.2})",
      R"({"type": "cone"})",
      R"({"type": "round_cone", "radius1": 0.5, "radius2": 0.2, "height": 1.0})",
      R"({"type": "hex_prism", "radius": 0.5, "half_height": 0.7})",
      R"({"type": "tri_prism", "radius": 0.8, "half_height": 0.5})",
      R"({"type": "pyramid", "height": 1.2})",
      R"({"type": "octahedron", "radius": 0.9})",
      R"({"type": "rhombus", "la": 0.8, "lb": 0.4, "half_height": 0.1, "rounding": 0.05})",
      R"({"type": "ellipsoid", "radii": [1.0, 0.6, 0.4]})",
      R"({"type": "mandelbulb", "power": 7.5, "iterations": 6, "bailout": 2.5})",
      R"({"type": "menger", "iterations": 2, "half_size": 1.1})",
      R"({"type": "extrude", "half_height": 0.4, "child": {"type": "circle", "radius": 0.3}})",
      R"({"type": "extrude", "half_height": 0.4, "child": {"type": "rect", "half_extents": [0.6, 0.3]}})",
      R"({"type": "extrude", "child": {"type": "polygon", "vertices": [[-0.8, -0.5], [0.7, -0.6], [0.2, 0.1], [0.6, 0.7], [-0.5, 0.5]]}})",
      R"({"type": "revolve", "offset": 0.8, "child": {"type": "circle", "radius": 0.25}})",
      R"({"type": "union", "children": [{"type": "sphere"}, {"type": "box"}, {"type": "torus"}]})",
      R"({"type": "intersection", "children": [{"type": "sphere"}, {"type": "box"}]})",
      R"({"type": "difference", "children": [{"type": "sphere"}, {"type": "box"}]})",
      R"({"type": "xor", "children": [{"type": "sphere"}, {"type": "box"}]})",
      R"({"type": "smooth_union", "k": 0.3, "children": [{"type": "sphere"}, {"type": "box"}]})",
      R"({"type": "smooth_intersection", "k": 0.2, "blend": "exponential", "children": [{"type": "sphere"}, {"type": "box"}]})",
      R"({"type": "smooth_difference", "children": [{"type": "sphere"}, {"type": "box"}]})",
      R"({"type": "chamfer_union", "radius": 0.2, "children": [{"type": "sphere"}, {"type": "box"}]})",
      R"({"type": "chamfer_intersection", "radius": 0.1, "children": [{"type": "sphere"}, {"type": "box"}]})",
      R"({"type": "chamfer_difference", "children": [{"type": "sphere"}, {"type": "box"}]})",
      R"({"type": "translate", "offset": [0.3, -0.2, 0.1], "child": {"type": "box"}})",
      R"({"type": "rotate", "axis": [1, 1, 0], "degrees": 40, "child": {"type": "box"}})",
      R"({"type": "rotate", "euler": [30, 45, 60], "child": {"type": "box"}})",
      R"({"type": "rotate", "quaternion": [0.2, 0.4, 0.1, 0.9], "child": {"type": "box"}})",
      R"({"type": "rotate", "child": {"type": "box"}})",
      R"({"type": "scale", "factor": 1.7, "child": {"type": "box"}})",
      R"({"type": "scale", "factor": [2, 0.5, 1], "child": {"type": "sphere"}})",
      R"({"type": "scale", "factor": [2, 2, 2], "child": {"type": "sphere"}})",
      R"({"type": "mirror", "axes": "zx", "child": {"type": "translate", "offset": [0.5, 0, 0.4], "child": {"type": "sphere", "radius": 0.3}}})",
      R"({"type": "repeat", "spacing": [1, 1, 1], "child": {"type": "sphere", "radius": 0.3}})",
      R"({"type": "repeat", "spacing": [0.8, 1, 0.8], "limit": [1, 0, 2], "child": {"type": "sphere", "radius": 0.3}})",
      R"({"type": "repeat", "mirrored": true, "child": {"type": "box", "half_extents": [0.2, 0.3, 0.25]}})",
      R"({"type": "polar_repeat", "count": 5, "child": {"type": "translate", "offset": [0.8, 0, 0], "child": {"type": "sphere", "radius": 0.25}}})",
      R"({"type": "elongate", "elongation": [0.4, 0, 0.2], "child": {"type": "torus", "major_radius": 0.5, "minor_radius": 0.15}})",
      R"({"type": "twist", "k": 2.0, "child": {"type": "box"}})",
      R"({"type": "bend", "k": -0.8, "child": {"type": "box", "half_extents": [0.9, 0.15, 0.3]}})",
      R"({"type": "round", "radius": 0.1, "child": {"type": "box"}})",
      R"({"type": "onion", "thickness": 0.05, "child": {"type": "sphere"}})",
      R"({"type": "displace", "amplitude": 0.05, "frequency": 6, "child": {"type": "sphere"}})",
      R"({"type": "displace", "kind": "noise", "amplitude": 0.05, "frequency": 3, "octaves": 3, "lacunarity": 2.5, "gain": 0.4, "seed": 7, "child": {"type": "sphere"}})",
      R"({"type": "warp", "amplitude": 0.1, "frequency": 1.5, "octaves": 2, "seed": 3, "child": {"type": "box"}})",
  };
  return c;
}

}  // namespace

TEST(SceneWrite, ExampleScenesRoundTrip) {
  for (const std::string& name : test::catalogueScenes()) {
    SCOPED_TRACE(name);
    expectRoundTrip(loadSceneFile(test::scenePath(name)));
  }
}

TEST(SceneWrite, CatalogueCoversEveryNodeType) {
  std::set<std::string> seen;
  std::function<void(const Node&)> visit = [&](const Node& n) {
    seen.insert(typeName(n.type()));
    for (const Node& c : n.children) visit(c);
  };
  for (const std::string& json : catalogue()) visit(readScene(json, "c.json").root);
  int count = 0;
  const char* const* names = allTypeNames(&count);
  for (int i = 0; i < count; ++i) {
    // mesh and grid nodes read files (through the pipeline's resolver): tests/fields covers them
    if (std::string(names[i]) == "mesh" || std::string(names[i]) == "grid") continue;
    EXPECT_TRUE(seen.count(names[i])) << names[i];
  }
}

TEST(SceneWrite, CatalogueRoundTrips) {
  for (const std::string& json : catalogue()) {
    SCOPED_TRACE(json);
    expectRoundTrip(readScene(json, "c.json"));
    // with a material on the node and a scene around it
    std::string scene = R"({"materials": {"m": {"base_color": [0.1, 0.2, 0.3], "metallic": 0.25, "roughness": 0.75}},
      "bounds": {"min": [-2, -2, -2], "max": [2, 2, 2.5]}, "camera": {"eye": [1, 2, 3], "fov": 33},
      "sdf": )" + json.substr(0, json.size() - 1) + R"(, "material": "m"}})";
    expectRoundTrip(readScene(scene, "s.json"));
  }
}

TEST(SceneWrite, WritesEveryParameterAndTheGivenForm) {
  std::string cone = writeScene(readScene(R"({"type": "cone"})", "c"));
  EXPECT_EQ(cone, "{\n  \"sdf\": {\"type\": \"cone\", \"half_height\": 0.5, \"radius1\": 0.5, \"radius2\": 0.0}\n}\n");
  std::string rot = writeScene(readScene(R"({"type": "rotate", "axis": [1, 0, 0], "degrees": 90, "child": {"type": "sphere"}})", "r"));
  EXPECT_EQ(rot, "{\n  \"sdf\": {\n    \"type\": \"rotate\",\n    \"axis\": [1.0, 0.0, 0.0],\n    \"degrees\": 90.0,\n"
                 "    \"child\": {\"type\": \"sphere\", \"radius\": 1.0}\n  }\n}\n");
  std::string sine = writeScene(readScene(R"({"type": "displace", "child": {"type": "sphere"}})", "d"));
  EXPECT_EQ(sine.find("octaves"), std::string::npos) << sine;  // a sine displacement has no octaves
  std::string mirror = writeScene(readScene(R"({"type": "mirror", "axes": "zx", "child": {"type": "sphere"}})", "m"));
  EXPECT_NE(mirror.find("\"axes\": \"xz\""), std::string::npos) << mirror;
}

TEST(SceneWrite, NodeAloneNeedsItsMaterialTable) {
  Scene s = readScene(R"({"materials": {"m": {}}, "sdf": {"type": "sphere", "material": "m"}})", "s");
  EXPECT_EQ(toJson(s.root, s.materials), "{\"type\": \"sphere\", \"material\": \"m\", \"radius\": 1.0}\n");
  EXPECT_THROW(toJson(s.root), Error);
}
