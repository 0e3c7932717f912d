// The C++ builder: the same trees, materials and programs as the equivalent JSON, every node
// type reachable, and real distances.
#include <gtest/gtest.h>

#include <cmath>

#include <functional>
#include <set>

#include "core/error.h"
#include "eval/program.h"
#include "same_program.h"
#include "sdf/builder.h"
#include "sdf/scene.h"
#include "test_util.h"

using namespace sdfkit;
using namespace sdfkit::sdf;

namespace {

void expectPaths(const Node& a, const Node& b) {
  EXPECT_EQ(a.jsonPath, b.jsonPath);
  ASSERT_EQ(a.children.size(), b.children.size());
  for (size_t i = 0; i < a.children.size(); ++i) expectPaths(a.children[i], b.children[i]);
}

/// The same scene, and the same JSON paths (for messages).
void expectSameScene(const Scene& built, const Scene& read) {
  test::expectSameScene(built, read);
  expectPaths(built.root, read.root);
}

Camera camera(Vec3 eye, double fov) {
  Camera c;
  c.eye = eye;
  c.fovDegrees = fov;
  return c;
}

}  // namespace

TEST(Builder, ReadmeExampleEqualsItsJson) {
  Shape s = (sphere(1.0) & box({0.75, 0.75, 0.75})) - cylinder(0.5, 2.0).rotate({1, 0, 0}, 90);
  Scene read = parseScene(R"({"sdf": {"type": "difference", "children": [
      {"type": "intersection", "children": [{"type": "sphere", "radius": 1.0}, {"type": "box", "half_extents": [0.75, 0.75, 0.75]}]},
      {"type": "rotate", "axis": [1, 0, 0], "degrees": 90, "child": {"type": "cylinder", "radius": 0.5, "half_height": 2.0}}]}})",
                          "readme.json");
  expectSameScene(makeScene(s), read);
}

TEST(Builder, CsgSceneEqualsDataFile) {
  Material body{"body", {0.85, 0.25, 0.2}, 0.0, 0.45};
  Material bore{"bore", {0.2, 0.35, 0.85}, 0.3, 0.35};
  Shape bar = cylinder(0.5, 2.0).material(bore);
  Shape s = (sphere(1.0) & box(Vec3(0.75))).material(body) - bar - bar.rotate({1, 0, 0}, 90) - bar.rotate({0, 0, 1}, 90);
  SceneOptions o;
  o.bounds = Aabb{Vec3(-0.8), Vec3(0.8)};
  o.camera = camera({2.2, 1.8, 2.6}, 40);
  expectSameScene(makeScene(s, o), loadSceneFile(test::scenePath("csg.json")));
}

TEST(Builder, TwistedSceneEqualsDataFile) {
  Shape s = chamferUnion(box({0.3, 0.9, 0.3}).twist(1.8).material("steel"),
                         box({0.9, 0.1, 0.35}).bend(0.5).translate({0, -0.95, 0}).material("brass"), 0.08);
  SceneOptions o;
  o.materials = {{"steel", {0.7, 0.72, 0.75}, 1.0, 0.3}, {"brass", {0.85, 0.65, 0.3}, 1.0, 0.35}};
  o.camera = camera({2.2, 1.2, 3.0}, 45);
  expectSameScene(makeScene(s, o), loadSceneFile(test::scenePath("twisted.json")));
}

TEST(Builder, MaterialsSceneEqualsDataFile) {
  Material red{"red", {0.9, 0.15, 0.1}, 0.0, 0.4};
  Material green{"green", {0.15, 0.8, 0.2}, 0.0, 0.4};
  Material blue{"blue", {0.1, 0.25, 0.9}, 0.5, 0.3};
  Shape s = smoothUnion(sphere(0.5).material(red).translate({-1.1, 0, 0}),
                        sphere(0.4).material(green).translate({-0.4, 0, 0}), 0.25) |
            (box(Vec3(0.45)).material(blue).translate({0.9, 0, 0}) - sphere(0.35).material(red).translate({0.9, 0.45, 0.45}));
  SceneOptions o;
  o.camera = camera({0, 1.6, 4.5}, 40);
  expectSameScene(makeScene(s, o), loadSceneFile(test::scenePath("materials.json")));
}

TEST(Builder, OperatorsFlattenTheLeftOperand) {
  Shape u = sphere() | box() | torus();
  EXPECT_EQ(u.node().type(), NodeType::Union);
  EXPECT_EQ(u.node().children.size(), 3u);
  Shape nested = sphere() | (box() | torus());
  EXPECT_EQ(nested.node().children.size(), 2u);
  // operands are values: building from u leaves u unchanged
  Shape v = u | octahedron();
  EXPECT_EQ(u.node().children.size(), 3u);
  EXPECT_EQ(v.node().children.size(), 4u);
}

TEST(Builder, MaterialErrors) {
  try {
    makeScene(sphere().material("gold"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::InvalidInput);
    EXPECT_EQ(std::string(e.what()),
              "builder: material \"gold\" is named but not defined (give it in SceneOptions::materials)");
  }
  // parameters are checked by the reader's rules, at the node's JSON path
  try {
    makeScene(box() | sphere(-1.0).translate({1, 0, 0}));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "builder: /sdf/children/1/child/radius: expected a positive number, got -1.0");
  }
  EXPECT_THROW(makeScene(roundBox(Vec3(0.2), 0.3)), Error);
  EXPECT_THROW(sphere().material(Material{"m", {1, 0, 0}}) | box().material(Material{"m", {0, 1, 0}}), Error);
  // the same definition twice is one material
  Scene s = makeScene(sphere().material(Material{"m", {1, 0, 0}}) | box().material(Material{"m", {1, 0, 0}}));
  EXPECT_EQ(s.materials.size(), 2u);
  EXPECT_EQ(s.root.children[1].material, 1);
}

/// One shape of every catalogue node (docs/scene-format.md), through the builder.
/// A sphere of radius 0.5 as code, for the custom node.
struct HalfSphere final : CustomFunction {
  void evaluate(const double* x, const double* y, const double* z, size_t n, double* out) const override {
    for (size_t i = 0; i < n; ++i) out[i] = std::sqrt(x[i] * x[i] + y[i] * y[i] + z[i] * z[i]) - 0.5;
  }
};

std::vector<Shape> builderCatalogue() {
  Shape a = sphere(0.7), b = box({0.5, 0.4, 0.6}).translate({0.6, 0.2, 0});
  return {
      sphere(0.8), custom(std::make_shared<HalfSphere>(), Aabb{Vec3(-0.5), Vec3(0.5)}, 1.0, "half_sphere"), box({0.8, 0.5, 0.3}), roundBox({0.8, 0.5, 0.3}, 0.1), torus(0.8, 0.2),
      capsule({-0.5, 0, 0}, {0.6, 0.3, 0.1}, 0.3), cylinder(0.6, 0.8), plane({1, 2, 0.5}, 0.3),
      boxFrame({0.8, 0.6, 0.5}, 0.1), cappedTorus(0.8, 0.2, 120), link(0.3, 0.5, 0.12), infiniteCylinder(0.6),
      roundedCylinder(0.6, 0.15, 0.8), cone(0.6, 0.7, 0.2), roundCone(0.5, 0.2, 1.0), hexPrism(0.5, 0.7),
      triPrism(0.8, 0.5), pyramid(1.2), octahedron(0.9), rhombus(0.8, 0.4, 0.1, 0.05), ellipsoid({1, 0.6, 0.4}),
      gyroid(1.0, 0.08), schwarzP(1.0, 0.08), mandelbulb(8, 8, 2), menger(3, 1.0), circle(0.5),
      rect({0.6, 0.3}).extrude(0.4), polygon({{-0.8, -0.5}, {0.7, -0.6}, {0.2, 0.1}, {0.6, 0.7}, {-0.5, 0.5}}).extrude(0.3),
      circle(0.25).revolve(0.8),
      a | b, a & b, a - b, a ^ b, unionOf({a, b, sphere(0.35)}), intersectionOf({a, b}), differenceOf({a, b}), xorOf({a, b}),
      smoothUnion(a, b, 0.3), smoothUnion(a, b, 0.1, BlendKind::Exponential), smoothIntersection(a, b, 0.2),
      smoothDifference({a, b}, 0.2, BlendKind::Exponential), chamferUnion(a, b, 0.2), chamferIntersection(a, b, 0.1),
      chamferDifference({a, b}, 0.1), a.translate({0.3, -0.2, 0.1}), b.rotate({1, 1, 0}, 40), b.rotateEuler({30, 45, 60}),
      b.rotate(glm::dquat(0.9, 0.2, 0.4, 0.1)), b.scale(1.7), a.scale({2, 0.5, 1}), sphere(0.3).translate({0.5, 0, 0.4}).mirror("xz"),
      sphere(0.3).repeat({1, 1, 1}), sphere(0.3).repeat({0.8, 1, 0.8}, glm::ivec3(1, 0, 2)),
      box({0.2, 0.3, 0.25}).translate({0.2, 0.1, 0}).repeat({1, 1, 1}, std::nullopt, true),
      sphere(0.25).translate({0.8, 0, 0}).polarRepeat(5), torus(0.5, 0.15).elongate({0.4, 0, 0.2}), b.twist(2.0),
      box({0.9, 0.15, 0.3}).bend(0.8), b.round(0.1), a.onion(0.05), a.displace(0.05, 6), a.displaceNoise(0.05, 3, 3),
      b.warp(0.1, 1.5, 2),
  };
}

TEST(Builder, EveryNodeTypeIsReachable) {
  std::set<std::string> seen;
  std::function<void(const Node&)> visit = [&](const Node& n) {
    seen.insert(typeName(n.type()));
    for (const Node& c : n.children) visit(c);
  };
  for (const Shape& s : builderCatalogue()) visit(s.node());
  // mesh and grid nodes: reachable as meshFile() and gridFile() (read by makeScene through
  // SceneOptions::files; tests/fields covers them)
  visit(meshFile("x.off").node());
  visit(gridFile("x.vdb").node());
  int count = 0;
  const char* const* names = allTypeNames(&count);
  for (int i = 0; i < count; ++i) EXPECT_TRUE(seen.count(names[i])) << names[i] << " is not reachable from the builder";
}

TEST(Builder, DefaultsAreTheReadersOnes) {
  // a builder call without arguments gives the program of the bare JSON node (the reader's
  // defaults); that these are the documented values is tests/python/test_docs_defaults.py's job
  const std::vector<std::pair<Shape, std::string>> cases = {
      {sphere(), "sphere"}, {box(), "box"}, {roundBox(), "round_box"}, {torus(), "torus"}, {capsule(), "capsule"},
      {cylinder(), "cylinder"}, {boxFrame(), "box_frame"}, {cappedTorus(), "capped_torus"}, {link(), "link"},
      {roundedCylinder(), "rounded_cylinder"}, {cone(), "cone"}, {roundCone(), "round_cone"}, {hexPrism(), "hex_prism"},
      {triPrism(), "tri_prism"}, {pyramid(), "pyramid"}, {octahedron(), "octahedron"}, {rhombus(), "rhombus"},
      {ellipsoid(), "ellipsoid"}, {mandelbulb(), "mandelbulb"}, {menger(), "menger"}, {circle().extrude(), "extrude"},
      {rect().revolve(), "revolve"}, {sphere().twist(), "twist"}, {sphere().bend(), "bend"}, {sphere().round(), "round"},
      {sphere().onion(), "onion"}, {sphere().displace(), "displace"}, {sphere().warp(), "warp"},
      {sphere().polarRepeat(), "polar_repeat"}, {sphere().mirror(), "mirror"}, {sphere().scale(1.0), "scale"},
  };
  for (const auto& [shape, type] : cases) {
    std::string json;
    if (type == "extrude") json = R"({"type": "extrude", "child": {"type": "circle"}})";
    else if (type == "revolve") json = R"({"type": "revolve", "child": {"type": "rect"}})";
    else if (shape.node().children.empty()) json = R"({"type": ")" + type + "\"}";
    else json = R"({"type": ")" + type + R"(", "child": {"type": "sphere"}})";
    SCOPED_TRACE(type);
    Scene built = makeScene(shape);
    Scene read = parseScene(json, "t.json");
    test::expectSameProgram(built, read);
  }
}

TEST(Builder, RealDistances) {
  eval::Program s = eval::compile(makeScene(sphere(1.0)));
  EXPECT_DOUBLE_EQ(s.distance({2, 0, 0}), 1.0);
  EXPECT_DOUBLE_EQ(s.distance({0, 0, 0}), -1.0);
  eval::Program b = eval::compile(makeScene(box(Vec3(0.5)).translate({1, 0, 0})));
  EXPECT_DOUBLE_EQ(b.distance({3, 0, 0}), 1.5);
  // the README example: the origin lies in the bore (distance 0.5 to its wall, outside the solid)
  eval::Program csg = eval::compile(makeScene((sphere(1.0) & box({0.75, 0.75, 0.75})) - cylinder(0.5, 2.0).rotate({1, 0, 0}, 90)));
  EXPECT_NEAR(csg.distance({0, 0, 0}), 0.5, 1e-12);
  EXPECT_LT(csg.distance({0.7, 0.7, 0.0}), 0.0);
}

TEST(Builder, DefaultsThatDisagreedWithTheDocs) {
  // the two defaults that used to differ from docs/scene-format.md, pinned by value
  EXPECT_EQ(cone().node().as<Cone>().radius2, 0.0);  // docs: radius2 (0, top)
  EXPECT_EQ(sphere().warp().node().as<Warp>().frequency, 2.0);  // docs: frequency (2)
  EXPECT_EQ(sphere().displace().node().as<Displace>().frequency, 5.0);
}

TEST(Builder, EveryCatalogueShapeMakesAValidScene) {
  // makeScene reads back writeScene's output: each built tree survives it unchanged
  for (const Shape& s : builderCatalogue()) {
    SCOPED_TRACE(typeName(s.node().type()));
    Scene scene = makeScene(s);
    EXPECT_TRUE(scene.root == s.node());
    EXPECT_EQ(scene.root.jsonPath, "/sdf");
  }
}

TEST(Builder, DocsExample) {
  // the example of docs/scene-format.md, "Building scenes in C++", verbatim
  Material red{"red", {0.9, 0.15, 0.1}, 0.0, 0.4};
  Shape s = (sphere(1.0) & box({0.75, 0.75, 0.75})).material(red) - cylinder(0.5, 2.0).rotate({1, 0, 0}, 90);
  Shape blob = smoothUnion(sphere(0.5).translate({-0.4, 0, 0}), torus(0.5, 0.1), 0.2).twist(1.5);
  Scene scene = makeScene(s | blob.translate({2, 0, 0}));  // SceneOptions: materials, bounds, camera
  ASSERT_EQ(scene.materials.size(), 2u);
  EXPECT_EQ(scene.materials[1].name, "red");
  EXPECT_EQ(scene.root.children[0].children[0].material, 1);
  eval::Program p = eval::compile(scene);
  EXPECT_GT(p.distance({0, 0, 0}), 0.0);   // in the bore
  EXPECT_LT(p.distance({0.7, 0.0, 0.7}), 0.0);  // in the body
  EXPECT_EQ(p.material({0.7, 0.0, 0.7}), 1);
  EXPECT_LT(p.distance({2.5, 0.0, 0.0}), 0.0);  // on the torus tube
}
