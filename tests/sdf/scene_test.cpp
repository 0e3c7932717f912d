#include <gtest/gtest.h>

#include "core/error.h"
#include "sdf/scene.h"
#include "test_util.h"

using namespace sdfkit;
using namespace sdfkit::sdf;

static std::string errorOf(const std::string& json) {
  try {
    parseScene(json, "scene.json");
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::InvalidInput);
    EXPECT_EQ(exitCodeFor(e.kind()), 2);
    return e.what();
  }
  return "no error";
}

TEST(SceneParse, BareNodeIsAccepted) {
  Scene s = parseScene(R"({"type": "sphere", "radius": 2})", "s.json");
  EXPECT_EQ(s.root.type(), NodeType::Sphere);
  EXPECT_DOUBLE_EQ(s.root.as<Sphere>().radius, 2.0);
  EXPECT_FALSE(s.bounds.has_value());
  EXPECT_EQ(s.materials.size(), 1u);  // the default material
}

TEST(SceneParse, FullSceneWithMaterialsBoundsCamera) {
  Scene s = parseScene(R"({
    "materials": {"red": {"base_color": [1, 0, 0], "metallic": 0.5, "roughness": 0.2}, "blue": {}},
    "bounds": {"min": [-1, -2, -3], "max": [1, 2, 3]},
    "camera": {"eye": [0, 0, 4], "target": [0, 0, 0], "fov": 30},
    "sdf": {"type": "union", "children": [
      {"type": "sphere", "material": "red"},
      {"type": "translate", "offset": [1, 0, 0], "child": {"type": "box", "material": "blue"}}]}})",
                       "s.json");
  ASSERT_EQ(s.materials.size(), 3u);
  EXPECT_EQ(s.materials[1].name, "red");
  EXPECT_EQ(s.materials[2].name, "blue");
  EXPECT_DOUBLE_EQ(s.materials[1].metallic, 0.5);
  EXPECT_EQ(s.root.children[0].material, 1);
  EXPECT_EQ(s.root.children[1].children[0].material, 2);
  EXPECT_DOUBLE_EQ(s.bounds->min.z, -3.0);
  EXPECT_DOUBLE_EQ(s.camera->fovDegrees, 30.0);
  EXPECT_EQ(countNodes(s.root), 4u);
}

TEST(SceneParse, RotateFromAxisDegreesEqualsQuaternion) {
  Scene a = parseScene(R"({"type": "rotate", "axis": [0, 0, 2], "degrees": 90, "child": {"type": "sphere"}})", "a");
  Scene b = parseScene(R"({"type": "rotate", "quaternion": [0, 0, 0.70710678, 0.70710678], "child": {"type": "sphere"}})", "b");
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(a.root.as<Rotate>().rotation()[i], b.root.as<Rotate>().rotation()[i], 1e-7);
}

TEST(SceneParse, MirrorAxesAndPlaneNormalisation) {
  Scene m = parseScene(R"({"type": "mirror", "axes": "xz", "child": {"type": "plane", "normal": [0, 2, 0], "offset": 1}})", "m");
  EXPECT_EQ(m.root.as<Mirror>().axes, 5u);
  EXPECT_DOUBLE_EQ(m.root.children[0].as<Plane>().unitNormal().y, 1.0);
  EXPECT_DOUBLE_EQ(m.root.children[0].as<Plane>().normal.y, 2.0);  // kept as written, for the writer
}

TEST(SceneErrors, BadParameterNamesJsonPath) {
  EXPECT_EQ(errorOf(R"({"sdf": {"type": "union", "children": [{"type": "sphere"}, {"type": "box"}, {"type": "sphere", "radius": -1}]}})"),
            "scene.json: /sdf/children/2/radius: expected a positive number, got -1");
}

TEST(SceneErrors, UnknownTypeSuggestsNearest) {
  EXPECT_EQ(errorOf(R"({"sdf": {"type": "smoth_union", "k": 0.1, "children": []}})"),
            "scene.json: /sdf/type: unknown node type \"smoth_union\"; did you mean \"smooth_union\"?");
  EXPECT_EQ(errorOf(R"({"type": "teapot"})"), "scene.json: /type: unknown node type \"teapot\"");
}

TEST(SceneErrors, UnknownMemberSuggestsNearest) {
  EXPECT_EQ(errorOf(R"({"type": "sphere", "raduis": 1})"),
            "scene.json: /raduis: unknown member \"raduis\"; did you mean \"radius\"?");
}

TEST(SceneErrors, SyntaxErrorGivesByteLineColumn) {
  std::string e = errorOf("{\n  \"type\": \"sphere\",\n  \"radius\": 1,\n}");
  EXPECT_EQ(e.rfind("scene.json: byte 38 (line 4, column 1): invalid JSON: ", 0), 0u) << e;
}

TEST(SceneErrors, WrongShapes) {
  EXPECT_EQ(errorOf(R"({"type": "box", "half_extents": [1, 2]})"),
            "scene.json: /half_extents: expected an array of 3 numbers [x, y, z], got [1,2]");
  EXPECT_EQ(errorOf(R"({"type": "translate", "offset": [1, 0, 0]})"),
            "scene.json: /: missing member \"child\" (an SDF node)");
  EXPECT_EQ(errorOf(R"({"type": "union", "children": []})"),
            "scene.json: /children: expected a non-empty array of SDF nodes, got []");
  EXPECT_EQ(errorOf(R"({"sdf": {"type": "sphere", "material": "gold"}, "materials": {"golden": {}}})"),
            "scene.json: /sdf/material: unknown material \"gold\"; did you mean \"golden\"?");
  EXPECT_EQ(errorOf(R"({"bounds": {"min": [0, 0, 0], "max": [1, 0, 1]}, "sdf": {"type": "sphere"}})"),
            "scene.json: /bounds/max/1: expected max > min on every axis");
  EXPECT_EQ(errorOf(R"({"type": "mirror", "axes": "xw", "child": {"type": "sphere"}})"),
            "scene.json: /axes: expected a string of distinct axes from \"x\", \"y\", \"z\", got \"xw\"");
  EXPECT_EQ(errorOf("[1, 2]"), "scene.json: /: expected an object (a scene or an SDF node), got [1,2]");
}

TEST(SceneFiles, ExamplesParse) {
  for (const std::string& name : test::catalogueScenes()) {
    Scene s = loadSceneFile(test::scenePath(name));
    EXPECT_GT(countNodes(s.root), 1u) << name;
  }
}

TEST(SceneFiles, MissingFileIsAnIoError) {
  try {
    loadSceneFile("/nonexistent/scene.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Io);
    EXPECT_EQ(std::string(e.what()), "/nonexistent/scene.json: no such file");
  }
}

TEST(SceneModel, DefaultsAreTheDocumentedOnes) {
  // the fat Node of before had cone radius2 = 0.5 and warp frequency = 5 built in, while the
  // reader and docs/scene-format.md said 0 and 2; each struct now carries the documented value
  EXPECT_EQ(Cone{}.radius2, 0.0);
  EXPECT_EQ(Warp{}.frequency, 2.0);
  EXPECT_EQ(Displace{}.frequency, 5.0);
  EXPECT_EQ(Cylinder{}.radius, 0.5);
  EXPECT_TRUE(parseScene(R"({"type": "cone"})", "c").root == Node(Cone{}));
  EXPECT_TRUE(parseScene(R"({"type": "warp", "child": {"type": "sphere"}})", "w").root == Node(Warp{}, {Node(Sphere{})}));
}

TEST(SceneModel, TableNamesKindsAndDocs) {
  int count = 0;
  const char* const* names = allTypeNames(&count);
  ASSERT_EQ(count, static_cast<int>(NodeType::Warp) + 1);
  for (int i = 0; i < count; ++i) {
    NodeType t = static_cast<NodeType>(i);
    EXPECT_GT(std::string(typeDoc(t)).size(), 5u) << names[i];
  }
  EXPECT_EQ(kindOf(NodeType::Rect), NodeKind::Primitive2D);
  EXPECT_TRUE(isCombinator(NodeType::ChamferDifference));
  EXPECT_TRUE(isTransform(NodeType::Translate));
  EXPECT_TRUE(isPrimitive(NodeType::Polygon));
}

TEST(SceneModel, EqualityComparesEveryParameter) {
  Node a = parseScene(R"({"type": "displace", "kind": "noise", "seed": 3, "child": {"type": "sphere"}})", "a").root;
  Node b = parseScene(R"({"type": "displace", "kind": "noise", "seed": 4, "child": {"type": "sphere"}})", "b").root;
  EXPECT_FALSE(a == b);
  b.params = a.params;
  EXPECT_TRUE(a == b);
  b.children[0] = Node(Sphere{0.5});
  EXPECT_FALSE(a == b);
}
