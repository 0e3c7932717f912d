// Reader error messages, one case per check of the node table and per scene member. The expected
// texts were recorded from the hand-written reader that the table-driven one replaced (they are
// the documented messages of docs/scene-format.md); the table must keep them.
#include <gtest/gtest.h>

#include "core/error.h"
#include "sdf/scene.h"

using namespace sdfkit;

namespace {

struct Case {
  const char* json;
  const char* message;
};

const Case kCases[] = {
    {R"~({"type": "sphere", "radius": -1})~", R"~(scene.json: /radius: expected a positive number, got -1)~"},
    {R"~({"type": "sphere", "radius": "big"})~", R"~(scene.json: /radius: expected a number, got "big")~"},
    {R"~({"type": "sphere", "radius": 0})~", R"~(scene.json: /radius: expected a positive number, got 0)~"},
    {R"~({"type": "box", "half_extents": [1, 0, 1]})~", R"~(scene.json: /half_extents/1: expected a positive number, got 0)~"},
    {R"~({"type": "box", "half_extents": [1, "a", 1]})~", R"~(scene.json: /half_extents/1: expected a finite number, got "a")~"},
    {R"~({"type": "box", "half_extents": 2})~", R"~(scene.json: /half_extents: expected an array of 3 numbers [x, y, z], got 2)~"},
    {R"~({"type": "round_box", "half_extents": [0.2, 0.5, 0.5], "radius": 0.3})~", R"~(scene.json: /radius: expected a radius no larger than the smallest half extent)~"},
    {R"~({"type": "round_box", "radius": -0.1})~", R"~(scene.json: /radius: expected a number >= 0, got -0.1)~"},
    {R"~({"type": "torus", "minor_radius": -1})~", R"~(scene.json: /minor_radius: expected a positive number, got -1)~"},
    {R"~({"type": "capsule", "a": [0, 0], "b": [0, 1, 0]})~", R"~(scene.json: /a: expected an array of 3 numbers [x, y, z], got [0,0])~"},
    {R"~({"type": "cylinder", "half_height": 0})~", R"~(scene.json: /half_height: expected a positive number, got 0)~"},
    {R"~({"type": "plane", "normal": [0, 0, 0]})~", R"~(scene.json: /normal: expected a non-zero normal vector)~"},
    {R"~({"type": "plane", "offset": "x"})~", R"~(scene.json: /offset: expected a number, got "x")~"},
    {R"~({"type": "gyroid", "period": -1})~", R"~(scene.json: /period: expected a positive number, got -1)~"},
    {R"~({"type": "schwarz_p", "thickness": 0})~", R"~(scene.json: /thickness: expected a positive number, got 0)~"},
    {R"~({"type": "box_frame", "half_extents": [0.5, 0.5, 0.5], "thickness": 0.6})~", R"~(scene.json: /thickness: expected a thickness no larger than the smallest half extent)~"},
    {R"~({"type": "capped_torus", "angle": 190})~", R"~(scene.json: /angle: expected a number in [0.0, 180.0], got 190)~"},
    {R"~({"type": "link", "half_length": -0.1})~", R"~(scene.json: /half_length: expected a number >= 0, got -0.1)~"},
    {R"~({"type": "infinite_cylinder", "radius": 0})~", R"~(scene.json: /radius: expected a positive number, got 0)~"},
    {R"~({"type": "rounded_cylinder", "radius": 0.2, "rounding": 0.3})~", R"~(scene.json: /rounding: expected a rounding no larger than the radius and the half height)~"},
    {R"~({"type": "cone", "radius1": 0, "radius2": 0})~", R"~(scene.json: /radius1: expected radius1 or radius2 to be positive)~"},
    {R"~({"type": "cone", "radius2": -1})~", R"~(scene.json: /radius2: expected a number >= 0, got -1)~"},
    {R"~({"type": "round_cone", "radius1": 1, "radius2": 0.1, "height": 0.5})~", R"~(scene.json: /height: expected a height larger than |radius1 - radius2|)~"},
    {R"~({"type": "hex_prism", "radius": -2})~", R"~(scene.json: /radius: expected a positive number, got -2)~"},
    {R"~({"type": "tri_prism", "half_height": -2})~", R"~(scene.json: /half_height: expected a positive number, got -2)~"},
    {R"~({"type": "pyramid", "height": 0})~", R"~(scene.json: /height: expected a positive number, got 0)~"},
    {R"~({"type": "octahedron", "radius": -1})~", R"~(scene.json: /radius: expected a positive number, got -1)~"},
    {R"~({"type": "rhombus", "la": 0, "lb": 0.3})~", R"~(scene.json: /la: expected a positive number, got 0)~"},
    {R"~({"type": "rhombus", "rounding": -1})~", R"~(scene.json: /rounding: expected a number >= 0, got -1)~"},
    {R"~({"type": "ellipsoid", "radii": [1, -1, 1]})~", R"~(scene.json: /radii/1: expected a positive number, got -1)~"},
    {R"~({"type": "mandelbulb", "power": 20})~", R"~(scene.json: /power: expected a number in [2.0, 16.0], got 20)~"},
    {R"~({"type": "mandelbulb", "iterations": 0})~", R"~(scene.json: /iterations: expected an integer in [1, 64], got 0)~"},
    {R"~({"type": "mandelbulb", "iterations": 2.5})~", R"~(scene.json: /iterations: expected an integer in [1, 64], got 2.5)~"},
    {R"~({"type": "mandelbulb", "bailout": 1})~", R"~(scene.json: /bailout: expected a number in [1.5, 1000000.0], got 1)~"},
    {R"~({"type": "menger", "iterations": 9})~", R"~(scene.json: /iterations: expected an integer in [0, 8], got 9)~"},
    {R"~({"type": "menger", "half_size": 0})~", R"~(scene.json: /half_size: expected a positive number, got 0)~"},
    {R"~({"type": "circle", "radius": 0})~", R"~(scene.json: /radius: expected a positive number, got 0)~"},
    {R"~({"type": "rect", "half_extents": [1, 2, 3]})~", R"~(scene.json: /half_extents: expected an array of 2 positive numbers [x, y], got [1,2,3])~"},
    {R"~({"type": "rect", "half_extents": [1, -2]})~", R"~(scene.json: /half_extents/1: expected a positive number, got -2)~"},
    {R"~({"type": "polygon"})~", R"~(scene.json: /: missing member "vertices" (an array of [x, y] points))~"},
    {R"~({"type": "polygon", "vertices": [[0, 0], [1, 0]]})~", R"~(scene.json: /vertices: expected an array of 3 to 256 [x, y] points, got [[0,0],[1,0]])~"},
    {R"~({"type": "polygon", "vertices": [[0, 0], [1, 0], [1]]})~", R"~(scene.json: /vertices/2: expected a point [x, y] of finite numbers, got [1])~"},
    {R"~({"type": "polygon", "vertices": [[0, 0], [1, 0], [1, 0]]})~", R"~(scene.json: /vertices/2: expected a point different from the previous one)~"},
    {R"~({"type": "union"})~", R"~(scene.json: /: missing member "children" (an array of SDF nodes))~"},
    {R"~({"type": "union", "children": {}})~", R"~(scene.json: /children: expected a non-empty array of SDF nodes, got {})~"},
    {R"~({"type": "union", "k": 1, "children": [{"type": "sphere"}]})~", R"~(scene.json: /k: unknown member "k"; expected one of type, material, children)~"},
    {R"~({"type": "smooth_union", "k": 0, "children": [{"type": "sphere"}]})~", R"~(scene.json: /k: expected a positive number, got 0)~"},
    {R"~({"type": "smooth_union", "blend": "cubic", "children": [{"type": "sphere"}]})~", R"~(scene.json: /blend: expected "polynomial" or "exponential", got "cubic")~"},
    {R"~({"type": "smooth_difference", "radius": 1, "children": [{"type": "sphere"}]})~", R"~(scene.json: /radius: unknown member "radius"; expected one of type, material, children, k, blend)~"},
    {R"~({"type": "chamfer_union", "radius": -1, "children": [{"type": "sphere"}]})~", R"~(scene.json: /radius: expected a positive number, got -1)~"},
    {R"~({"type": "chamfer_intersection", "k": 1, "children": [{"type": "sphere"}]})~", R"~(scene.json: /k: unknown member "k"; expected one of type, material, children, radius)~"},
    {R"~({"type": "translate", "offset": [1, 2], "child": {"type": "sphere"}})~", R"~(scene.json: /offset: expected an array of 3 numbers [x, y, z], got [1,2])~"},
    {R"~({"type": "translate", "child": {"type": "sphere", "radius": -3}})~", R"~(scene.json: /child/radius: expected a positive number, got -3)~"},
    {R"~({"type": "translate", "child": [1]})~", R"~(scene.json: /child: expected an SDF node object with a "type", got [1])~"},
    {R"~({"type": "rotate", "euler": [1, 2, 3], "axis": [1, 0, 0], "child": {"type": "sphere"}})~", R"~(scene.json: /euler: expected one of "euler", "quaternion" or "axis" and "degrees")~"},
    {R"~({"type": "rotate", "quaternion": [0, 0, 0, 1], "degrees": 3, "child": {"type": "sphere"}})~", R"~(scene.json: /quaternion: expected either "quaternion" or "axis" and "degrees", not both)~"},
    {R"~({"type": "rotate", "quaternion": [0, 0, 0], "child": {"type": "sphere"}})~", R"~(scene.json: /quaternion: expected an array of 4 numbers [x, y, z, w], got [0,0,0])~"},
    {R"~({"type": "rotate", "quaternion": [0, 0, "a", 1], "child": {"type": "sphere"}})~", R"~(scene.json: /quaternion/2: expected a number, got "a")~"},
    {R"~({"type": "rotate", "quaternion": [0, 0, 0, 0], "child": {"type": "sphere"}})~", R"~(scene.json: /quaternion: expected a non-zero quaternion)~"},
    {R"~({"type": "rotate", "axis": [0, 0, 0], "degrees": 3, "child": {"type": "sphere"}})~", R"~(scene.json: /axis: expected a non-zero axis vector)~"},
    {R"~({"type": "rotate", "degrees": "x", "child": {"type": "sphere"}})~", R"~(scene.json: /degrees: expected a number, got "x")~"},
    {R"~({"type": "rotate", "euler": [1, 2], "child": {"type": "sphere"}})~", R"~(scene.json: /euler: expected an array of 3 numbers [x, y, z], got [1,2])~"},
    {R"~({"type": "scale", "factor": 0, "child": {"type": "sphere"}})~", R"~(scene.json: /factor: expected a positive number, got 0)~"},
    {R"~({"type": "scale", "factor": [1, 0, 1], "child": {"type": "sphere"}})~", R"~(scene.json: /factor/1: expected a positive number, got 0)~"},
    {R"~({"type": "scale", "factor": 1e-30, "child": {"type": "sphere"}})~", R"~(scene.json: /factor: expected a scale factor in [1e-06, 1e+06], got 1e-30)~"},
    {R"~({"type": "scale", "factor": [1, 2, 1e9], "child": {"type": "sphere"}})~", R"~(scene.json: /factor/2: expected a scale factor in [1e-06, 1e+06], got 1e+09)~"},
    {R"~({"type": "scale", "factor": "2", "child": {"type": "sphere"}})~", R"~(scene.json: /factor: expected a number, got "2")~"},
    {R"~({"type": "mirror", "axes": "", "child": {"type": "sphere"}})~", R"~(scene.json: /axes: expected a string of axes such as "x", "xy" or "xyz", got "")~"},
    {R"~({"type": "mirror", "axes": "xx", "child": {"type": "sphere"}})~", R"~(scene.json: /axes: expected a string of distinct axes from "x", "y", "z", got "xx")~"},
    {R"~({"type": "mirror", "axes": 3, "child": {"type": "sphere"}})~", R"~(scene.json: /axes: expected a string of axes such as "x", "xy" or "xyz", got 3)~"},
    {R"~({"type": "repeat", "spacing": [1, 0, 1], "child": {"type": "sphere"}})~", R"~(scene.json: /spacing/1: expected a positive number, got 0)~"},
    {R"~({"type": "repeat", "limit": [1, 2], "child": {"type": "sphere"}})~", R"~(scene.json: /limit: expected an array of 3 integers >= 0 (cells each side), got [1,2])~"},
    {R"~({"type": "repeat", "limit": [1, -2, 0], "child": {"type": "sphere"}})~", R"~(scene.json: /limit/1: expected an integer >= 0, got -2)~"},
    {R"~({"type": "repeat", "limit": [1, 2.5, 0], "child": {"type": "sphere"}})~", R"~(scene.json: /limit/1: expected an integer >= 0, got 2.5)~"},
    {R"~({"type": "repeat", "mirrored": 1, "child": {"type": "sphere"}})~", R"~(scene.json: /mirrored: expected true or false, got 1)~"},
    {R"~({"type": "polar_repeat", "count": 0, "child": {"type": "sphere"}})~", R"~(scene.json: /count: expected an integer in [1, 1024], got 0)~"},
    {R"~({"type": "elongate", "elongation": [0, -1, 0], "child": {"type": "sphere"}})~", R"~(scene.json: /elongation/1: expected a number >= 0)~"},
    {R"~({"type": "twist", "k": "a", "child": {"type": "sphere"}})~", R"~(scene.json: /k: expected a number, got "a")~"},
    {R"~({"type": "bend", "k": 1, "radius": 2, "child": {"type": "sphere"}})~", R"~(scene.json: /radius: unknown member "radius"; expected one of type, material, child, k)~"},
    {R"~({"type": "round", "radius": -1, "child": {"type": "sphere"}})~", R"~(scene.json: /radius: expected a number >= 0, got -1)~"},
    {R"~({"type": "onion", "thickness": 0, "child": {"type": "sphere"}})~", R"~(scene.json: /thickness: expected a positive number, got 0)~"},
    {R"~({"type": "extrude", "half_height": 0, "child": {"type": "circle"}})~", R"~(scene.json: /half_height: expected a positive number, got 0)~"},
    {R"~({"type": "revolve", "offset": -1, "child": {"type": "circle"}})~", R"~(scene.json: /offset: expected a number >= 0, got -1)~"},
    {R"~({"type": "displace", "kind": "perlin", "child": {"type": "sphere"}})~", R"~(scene.json: /kind: expected "sine" or "noise", got "perlin")~"},
    {R"~({"type": "displace", "octaves": 2, "child": {"type": "sphere"}})~", R"~(scene.json: /kind: octaves, lacunarity, gain and seed need "kind": "noise")~"},
    {R"~({"type": "displace", "kind": "noise", "octaves": 13, "child": {"type": "sphere"}})~", R"~(scene.json: /octaves: expected an integer in [1, 12], got 13)~"},
    {R"~({"type": "displace", "amplitude": -1, "child": {"type": "sphere"}})~", R"~(scene.json: /amplitude: expected a number >= 0, got -1)~"},
    {R"~({"type": "displace", "frequency": 0, "child": {"type": "sphere"}})~", R"~(scene.json: /frequency: expected a positive number, got 0)~"},
    {R"~({"type": "displace", "kind": "noise", "lacunarity": 5, "child": {"type": "sphere"}})~", R"~(scene.json: /lacunarity: expected a number in [1.0, 4.0], got 5)~"},
    {R"~({"type": "displace", "kind": "noise", "gain": 2, "child": {"type": "sphere"}})~", R"~(scene.json: /gain: expected a number in [0.0, 1.0], got 2)~"},
    {R"~({"type": "displace", "kind": "noise", "seed": -1, "child": {"type": "sphere"}})~", R"~(scene.json: /seed: expected an integer in [0, 1000000], got -1)~"},
    {R"~({"type": "warp", "amplitude": -1, "child": {"type": "sphere"}})~", R"~(scene.json: /amplitude: expected a number >= 0, got -1)~"},
    {R"~({"type": "warp", "kind": "noise", "child": {"type": "sphere"}})~", R"~(scene.json: /kind: unknown member "kind"; expected one of type, material, child, amplitude, frequency, octaves, lacunarity, gain, seed)~"},
    {R"~({"type": "warp", "octaves": 0, "child": {"type": "sphere"}})~", R"~(scene.json: /octaves: expected an integer in [1, 12], got 0)~"},
    {R"~({"type": "sphere", "material": 3})~", R"~(scene.json: /material: expected a material name (string), got 3)~"},
    {R"~({"type": "sphere", "material": "gold"})~", R"~(scene.json: /material: unknown material "gold"; the scene defines no materials (add them under /materials))~"},
    {R"~({"type": 3})~", R"~(scene.json: /type: expected a node type name (string), got 3)~"},
    {R"~({})~", R"~(scene.json: /: expected a scene object with an "sdf" member, or an SDF node with a "type")~"},
    {R"~({"sdf": {"type": "sphere"}, "materials": {"m": {"base_color": [2, 0, 0]}}})~", R"~(scene.json: /materials/m/base_color/0: expected a number in [0, 1])~"},
    {R"~({"sdf": {"type": "sphere"}, "materials": {"m": {"metallic": 2}}})~", R"~(scene.json: /materials/m/metallic: expected a number in [0, 1])~"},
    {R"~({"sdf": {"type": "sphere"}, "materials": {"m": {"roughness": -1}}})~", R"~(scene.json: /materials/m/roughness: expected a number in [0, 1])~"},
    {R"~({"sdf": {"type": "sphere"}, "materials": {"m": {"colour": [1, 0, 0]}}})~", R"~(scene.json: /materials/m/colour: unknown member "colour"; expected one of base_color, metallic, roughness)~"},
    {R"~({"sdf": {"type": "sphere"}, "materials": {"m": 3}})~", R"~(scene.json: /materials/m: expected an object {base_color, metallic, roughness}, got 3)~"},
    {R"~({"sdf": {"type": "sphere"}, "materials": []})~", R"~(scene.json: /materials: expected an object {NAME: {base_color, metallic, roughness}}, got [])~"},
    {R"~({"sdf": {"type": "sphere"}, "bounds": {"min": [0, 0, 0]}})~", R"~(scene.json: /bounds: missing member "max")~"},
    {R"~({"sdf": {"type": "sphere"}, "bounds": {"max": [0, 0, 0]}})~", R"~(scene.json: /bounds: missing member "min")~"},
    {R"~({"sdf": {"type": "sphere"}, "bounds": [1]})~", R"~(scene.json: /bounds: expected an object {"min": [x,y,z], "max": [x,y,z]}, got [1])~"},
    {R"~({"sdf": {"type": "sphere"}, "camera": {"fov": 180}})~", R"~(scene.json: /camera/fov: expected a field of view below 180 degrees)~"},
    {R"~({"sdf": {"type": "sphere"}, "camera": {"eye": [0, 0, 0]}})~", R"~(scene.json: /camera/target: expected a target different from the eye)~"},
    {R"~({"sdf": {"type": "sphere"}, "camera": {"eye": [0, 0, 1], "look": [0, 0, 0]}})~", R"~(scene.json: /camera/look: unknown member "look"; expected one of eye, target, up, fov)~"},
    {R"~({"sdf": {"type": "sphere"}, "camera": 2})~", R"~(scene.json: /camera: expected an object {eye, target, up, fov}, got 2)~"},
    {R"~({"sdf": {"type": "sphere"}, "title": "x"})~", R"~(scene.json: /title: unknown member "title"; expected one of sdf, materials, bounds, camera, name, description)~"},
    {R"~({"sdf": {"type": "sphere"}, "name": "x", "description": "y"})~", R"~(no error)~"},
};

}  // namespace

TEST(SceneErrors, EveryCheckKeepsItsMessage) {
  for (const Case& c : kCases) {
    std::string got = "no error";
    try {
      sdf::parseScene(c.json, "scene.json");
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::InvalidInput) << c.json;
      got = e.what();
    }
    EXPECT_EQ(got, c.message) << c.json;
  }
}

TEST(SceneErrors, NumberOverflowIsAnInputError) {
  try {
    sdf::parseScene(R"({"type": "sphere", "radius": 1e400})", "scene.json");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::InvalidInput);
    EXPECT_EQ(std::string(e.what()), "scene.json: byte 30 (line 1, column 30): the number 1e400 is out of range (the largest magnitude is about 1.8e308)");
  }
}

namespace {
/// A chain of `levels` nodes of `type` around a sphere, as a bare-node document.
std::string chain(const std::string& type, int levels) {
  std::string open, close;
  for (int i = 0; i < levels; ++i) {
    if (type == "union") open += R"({"type": "union", "children": [)", close += "]}";
    else open += R"({"type": "translate", "offset": [0.0001, 0, 0], "child": )", close += "}";
  }
  return open + R"({"type": "sphere"})" + close;
}
}  // namespace

// 20,000 nested transforms or unions used to overflow the stack (exit 139); the reader now
// refuses trees deeper than kMaxTreeDepth with a message naming the limit, and the limit itself works.
TEST(SceneErrors, DeepNestingIsAnInputErrorNotACrash) {
  for (const char* type : {"translate", "union"}) {
    try {
      sdf::parseScene(chain(type, 20000), "deep.json");
      ADD_FAILURE() << type;
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::InvalidInput);
      // the path is cut to its first member (the full one would be 1000 levels long)
      EXPECT_EQ(std::string(e.what()), std::string("deep.json: ") + (std::string(type) == "union" ? "/children" : "/child") +
                                           ": the tree nests deeper than 1000 levels (sdfkit's limit); flatten long "
                                           "chains of transforms or unions")
          << type;
    }
  }
  sdf::Scene ok = sdf::parseScene(chain("translate", sdf::kMaxTreeDepth), "deep.json");
  EXPECT_EQ(sdf::countNodes(ok.root), size_t(sdf::kMaxTreeDepth) + 1);
}

// A member name with control characters (found by libFuzzer) is quoted escaped, and a long one
// cut, so the message stays one short line.
TEST(SceneErrors, MemberNamesAreQuotedOnOneLine) {
  try {
    sdf::parseScene("{\"type\": \"sphere\", \"radius\": 1, \"a\\nb\\u0001\": 2}", "scene.json");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "scene.json: /a\\nb\\u0001: unknown member \"a\\nb\\u0001\"; expected one of type, material, radius");
  }
  try {
    sdf::parseScene("{\"type\": \"sphere\", \"radius\": 1, \"" + std::string(5000, 'x') + "\": 2}", "scene.json");
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.find('\n'), std::string::npos);
    EXPECT_LT(m.size(), 400u) << m;
    EXPECT_NE(m.find("unknown member \"" + std::string(64, 'x') + "...\""), std::string::npos) << m;
  }
}
