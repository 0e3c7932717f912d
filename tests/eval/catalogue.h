#pragma once
// The SDF catalogue: one row per node of docs/scene-format.md (several for nodes with variants),
// each a node JSON snippet with what is known of it independently of the compiler: exact or a
// bound, its Lipschitz constant, points inside and outside. Shared by catalogue_test.cpp (the
// per-node properties) and conformance_test.cpp (every evaluator on every row). A new node type
// gets a row here; the conformance test fails until every type name has one.
#include <cmath>
#include <ostream>
#include <string>
#include <vector>

#include "core/math.h"
#include "eval/noise.h"
#include "sdf/custom.h"
#include "sdf/scene.h"

namespace sdfkit::test {

struct Entry {
  const char* name;
  std::string json;
  bool exact;
  double L;
  std::vector<Vec3> inside, outside;
  double extent = 2.0;
  double gradTol = 1e-4;    // analytic vs central differences (relative)
  double minCompared = 0.8;  // fraction of points away from kinks
  bool exteriorOnly = false;  // a distance estimator for the exterior (the interior carries the sign only)
};

inline void PrintTo(const Entry& e, std::ostream* os) { *os << e.name; }

inline const char* const kSphereBox = R"([{"type": "sphere", "radius": 0.7}, {"type": "translate", "offset": [0.6, 0.2, 0], "child": {"type": "box", "half_extents": [0.5, 0.4, 0.6]}}, {"type": "translate", "offset": [0.2, 0.5, 0.1], "child": {"type": "sphere", "radius": 0.35}}])";

inline std::string comb(const std::string& type, const std::string& extra = "") {
  return R"({"type": ")" + type + "\", " + extra + R"("children": )" + kSphereBox + "}";
}
inline std::string wrap(const std::string& type, const std::string& params, const std::string& child) {
  return R"({"type": ")" + type + "\", " + params + (params.empty() ? "" : ", ") + R"("child": )" + child + "}";
}

inline const Vec3 O(0.0);
inline const std::string kBox = R"({"type": "box", "half_extents": [0.3, 0.8, 0.3]})";
inline const std::string kSmallSphere = R"({"type": "sphere", "radius": 0.3})";

inline double twistL(double k, double R) { double kr = k * R; return 0.5 * kr + std::sqrt(1 + 0.25 * kr * kr); }
inline double bendL(double k, double R) { double kr = k * R; return std::sqrt(2 + 2 * kr + kr * kr); }
inline double fbmSum(int oct, double g) { double s = 0, a = 1; for (int i = 0; i < oct; ++i, a *= g) s += a; return s; }

/// The function of the "custom" row: a sphere of radius 0.8, written as code.
struct SphereFunction final : sdf::CustomFunction {
  void evaluate(const double* x, const double* y, const double* z, size_t n, double* out) const override {
    for (size_t i = 0; i < n; ++i) out[i] = std::sqrt(x[i] * x[i] + y[i] * y[i] + z[i] * z[i]) - 0.8;
  }
};
/// Resolves the catalogue's custom function names ("test:sphere").
inline sdf::CustomResolver catalogueFunctions() {
  static const auto sphere = std::make_shared<const SphereFunction>();
  return [](const std::string& name) -> std::shared_ptr<const sdf::CustomFunction> {
    return name == "test:sphere" ? sphere : nullptr;
  };
}
/// A catalogue row's scene (its custom functions resolved).
inline sdf::Scene parseEntry(const std::string& json, const std::string& name) {
  return sdf::parseScene(json, name, catalogueFunctions());
}

inline std::vector<Entry> catalogue() {
  // chamfer fold over 3 children: L2 = sqrt(2), L3 = (L2 + 1) / sqrt(2)
  const double c3 = (std::sqrt(2.0) + 1) / std::sqrt(2.0);
  return {
      {"sphere", R"({"type": "sphere", "radius": 0.8})", true, 1, {O}, {Vec3(0.9, 0, 0)}},
      {"custom", R"({"type": "custom", "function": "test:sphere", "min": [-0.8, -0.8, -0.8], "max": [0.8, 0.8, 0.8]})", false, 1, {O}, {Vec3(0.9, 0, 0)}},
      {"box", R"({"type": "box", "half_extents": [0.8, 0.5, 0.3]})", true, 1, {O}, {Vec3(0, 0.6, 0)}},
      {"round_box", R"({"type": "round_box", "half_extents": [0.8, 0.5, 0.3], "radius": 0.1})", true, 1, {O}, {Vec3(0.79, 0.49, 0.29)}},
      {"box_frame", R"({"type": "box_frame", "half_extents": [0.8, 0.6, 0.5], "thickness": 0.1})", true, 1, {Vec3(0.75, 0.55, 0)}, {O}},
      {"torus", R"({"type": "torus", "major_radius": 0.8, "minor_radius": 0.2})", true, 1, {Vec3(0.8, 0, 0)}, {O}},
      {"capped_torus", R"({"type": "capped_torus", "major_radius": 0.8, "minor_radius": 0.2, "angle": 120})", true, 1, {Vec3(0, 0.8, 0), Vec3(0.7, 0.4, 0)}, {O, Vec3(0, -0.8, 0)}},
      {"link", R"({"type": "link", "half_length": 0.3, "major_radius": 0.5, "minor_radius": 0.12})", true, 1, {Vec3(0.5, 0, 0), Vec3(0, 0.8, 0)}, {O}},
      {"capsule", R"({"type": "capsule", "a": [-0.5, 0, 0], "b": [0.6, 0.3, 0.1], "radius": 0.3})", true, 1, {O}, {Vec3(0, 1, 0)}},
      {"cylinder", R"({"type": "cylinder", "radius": 0.6, "half_height": 0.8})", true, 1, {O}, {Vec3(0, 0.9, 0)}},
      {"infinite_cylinder", R"({"type": "infinite_cylinder", "radius": 0.6})", true, 1, {O, Vec3(0, 5, 0)}, {Vec3(0.7, 0, 0)}},
      {"rounded_cylinder", R"({"type": "rounded_cylinder", "radius": 0.6, "rounding": 0.15, "half_height": 0.8})", true, 1, {O}, {Vec3(0.59, 0.79, 0)}},
      {"cone", R"({"type": "cone", "half_height": 0.6, "radius1": 0.7, "radius2": 0.2})", true, 1, {O, Vec3(0.6, -0.55, 0)}, {Vec3(0.6, 0.55, 0)}},
      {"cone_pointed", R"({"type": "cone", "half_height": 0.8, "radius1": 0.6, "radius2": 0})", true, 1, {O}, {Vec3(0, 0.85, 0)}},
      {"round_cone", R"({"type": "round_cone", "radius1": 0.5, "radius2": 0.2, "height": 1.0})", true, 1, {O, Vec3(0, 1.1, 0)}, {Vec3(0.45, 0.9, 0)}},
      {"hex_prism", R"({"type": "hex_prism", "radius": 0.5, "half_height": 0.7})", true, 1, {O, Vec3(0.55, 0, 0)}, {Vec3(0, 0.55, 0)}},
      {"tri_prism", R"({"type": "tri_prism", "radius": 0.8, "half_height": 0.5})", false, 1, {O}, {Vec3(0, -0.5, 0)}},
      {"pyramid", R"({"type": "pyramid", "height": 1.2})", true, 1, {Vec3(0, 0.3, 0)}, {Vec3(0, -0.1, 0), Vec3(0, 1.3, 0)}},
      {"octahedron", R"({"type": "octahedron", "radius": 0.9})", true, 1, {O, Vec3(0.8, 0, 0)}, {Vec3(0.4, 0.4, 0.4)}},
      {"rhombus", R"({"type": "rhombus", "la": 0.8, "lb": 0.4, "half_height": 0.1, "rounding": 0.05})", true, 1, {O}, {Vec3(0, 0.2, 0)}},
      {"ellipsoid", R"({"type": "ellipsoid", "radii": [1.0, 0.6, 0.4]})", false, 1, {O}, {Vec3(0, 0.65, 0)}},
      {"plane", R"({"type": "plane", "normal": [1, 2, 0.5], "offset": 0.3})", true, 1, {Vec3(-1, -1, 0)}, {Vec3(1, 1, 0)}},
      {"gyroid", R"({"type": "gyroid", "period": 1.0, "thickness": 0.08})", false, 1, {O}, {Vec3(0.125, 0.125, 0.125)}},
      {"schwarz_p", R"({"type": "schwarz_p", "period": 1.0, "thickness": 0.08})", false, 1, {Vec3(0.25, 0.25, 0.25)}, {O}},
      {"mandelbulb", R"({"type": "mandelbulb", "power": 8, "iterations": 8, "bailout": 2})", false, 1, {O, Vec3(0.3, 0, 0)}, {Vec3(1.5, 0, 0)}, 1.5, 1e-3, 0.6, true},
      {"menger", R"({"type": "menger", "iterations": 3, "half_size": 1.0})", false, 1, {Vec3(0.95, 0.95, 0.95)}, {O, Vec3(1.1, 0, 0)}},
      {"circle_prism", R"({"type": "circle", "radius": 0.5})", true, 1, {O, Vec3(0, 0, 3)}, {Vec3(0.6, 0, 0)}},
      {"extrude_rect", wrap("extrude", R"("half_height": 0.4)", R"({"type": "rect", "half_extents": [0.6, 0.3]})"), true, 1, {O}, {Vec3(0, 0, 0.5)}},
      {"extrude_polygon", wrap("extrude", R"("half_height": 0.3)", R"({"type": "polygon", "vertices": [[-0.8, -0.5], [0.7, -0.6], [0.2, 0.1], [0.6, 0.7], [-0.5, 0.5]]})"), true, 1, {Vec3(-0.3, 0, 0)}, {Vec3(0.6, 0.1, 0)}},
      {"revolve_circle", wrap("revolve", R"("offset": 0.8)", R"({"type": "circle", "radius": 0.25})"), true, 1, {Vec3(0.8, 0, 0), Vec3(0, 0, -0.8)}, {O}},
      {"revolve_rect", wrap("revolve", R"("offset": 0.5)", R"({"type": "rect", "half_extents": [0.2, 0.4]})"), true, 1, {Vec3(0.5, 0.3, 0)}, {O}},
      {"union", comb("union"), false, 1, {O, Vec3(1.0, 0.2, 0)}, {Vec3(0, -0.9, 0)}},
      {"intersection", comb("intersection"), false, 1, {Vec3(0.25, 0.4, 0.05)}, {O}},
      {"difference", comb("difference"), false, 1, {Vec3(-0.4, -0.3, 0)}, {Vec3(0.3, 0, 0)}},
      {"xor", comb("xor"), false, 1, {Vec3(-0.4, -0.3, 0), Vec3(1.0, 0, 0)}, {Vec3(0.3, 0, 0)}},
      {"smooth_union", comb("smooth_union", R"("k": 0.3, )"), false, 1, {O, Vec3(1.0, 0.2, 0)}, {Vec3(0, -0.9, 0)}},
      {"smooth_union_exp", comb("smooth_union", R"("k": 0.1, "blend": "exponential", )"), false, 1, {O, Vec3(1.0, 0.2, 0)}, {Vec3(0, -0.9, 0)}},
      {"smooth_intersection", comb("smooth_intersection", R"("k": 0.2, )"), false, 1, {Vec3(0.25, 0.4, 0.05)}, {O}},
      {"smooth_intersection_exp", comb("smooth_intersection", R"("k": 0.05, "blend": "exponential", )"), false, 1, {Vec3(0.25, 0.4, 0.05)}, {O}},
      {"smooth_difference", comb("smooth_difference", R"("k": 0.2, )"), false, 1, {Vec3(-0.4, -0.3, 0)}, {Vec3(0.3, 0, 0)}},
      {"smooth_difference_exp", comb("smooth_difference", R"("k": 0.05, "blend": "exponential", )"), false, 1, {Vec3(-0.4, -0.3, 0)}, {Vec3(0.3, 0, 0)}},
      {"chamfer_union", comb("chamfer_union", R"("radius": 0.2, )"), false, c3, {O, Vec3(1.0, 0.2, 0)}, {Vec3(0, -0.9, 0)}},
      {"chamfer_intersection", comb("chamfer_intersection", R"("radius": 0.1, )"), false, c3, {Vec3(0.25, 0.4, 0.05)}, {O}},
      {"chamfer_difference", comb("chamfer_difference", R"("radius": 0.1, )"), false, c3, {Vec3(-0.4, -0.3, 0)}, {Vec3(0.3, 0, 0)}},
      {"translate", wrap("translate", R"("offset": [0.3, -0.2, 0.1])", kBox), true, 1, {Vec3(0.3, -0.2, 0.1)}, {O + Vec3(0, 0.7, 0)}},
      {"rotate_axis", wrap("rotate", R"("axis": [1, 1, 0], "degrees": 40)", kBox), true, 1, {O}, {Vec3(0.6, 0, 0)}},
      {"rotate_euler", wrap("rotate", R"("euler": [30, 45, 60])", kBox), true, 1, {O}, {Vec3(0, 0, 0.9)}},
      {"rotate_quaternion", wrap("rotate", R"("quaternion": [0.2, 0.4, 0.1, 0.9])", kBox), true, 1, {O}, {Vec3(0, 0, 0.9)}},
      {"scale_uniform", wrap("scale", R"("factor": 1.7)", kBox), true, 1, {Vec3(0, 1.2, 0)}, {Vec3(0.6, 0, 0)}},
      {"scale_nonuniform", wrap("scale", R"("factor": [2, 0.5, 1])", R"({"type": "sphere", "radius": 0.8})"), false, 1, {Vec3(1.5, 0, 0)}, {Vec3(0, 0.45, 0)}},
      {"mirror", wrap("mirror", R"("axes": "xz")", wrap("translate", R"("offset": [0.5, 0, 0.4])", kSmallSphere)), true, 1, {Vec3(-0.5, 0, -0.4)}, {O}},
      {"repeat", wrap("repeat", R"("spacing": [1, 1, 1])", kSmallSphere), false, 1, {O, Vec3(1, -2, 1)}, {Vec3(0.5, 0.5, 0.5)}},
      {"repeat_limited", wrap("repeat", R"("spacing": [0.8, 1, 0.8], "limit": [1, 0, 2])", kSmallSphere), false, 1, {Vec3(0.8, 0, 1.6)}, {Vec3(1.6, 0, 0), Vec3(0, 0, 2.4)}},
      {"repeat_mirrored", wrap("repeat", R"("spacing": [1, 1, 1], "mirrored": true)", wrap("translate", R"("offset": [0.2, 0.1, 0])", R"({"type": "box", "half_extents": [0.2, 0.3, 0.25]})")), true, 1, {Vec3(0.2, 0.1, 0), Vec3(0.8, 1.1, 0)}, {Vec3(0.5, 0.5, 0.5)}},
      {"polar_repeat", wrap("polar_repeat", R"("count": 5)", wrap("translate", R"("offset": [0.8, 0, 0])", R"({"type": "sphere", "radius": 0.25})")), false, 1, {Vec3(0.8 * std::cos(2 * M_PI / 5), 0, 0.8 * std::sin(2 * M_PI / 5))}, {O}},
      {"elongate", wrap("elongate", R"("elongation": [0.4, 0, 0.2])", R"({"type": "torus", "major_radius": 0.5, "minor_radius": 0.15})"), false, 1, {Vec3(0.9, 0, 0.2)}, {O}},
      {"twist", wrap("twist", R"("k": 2.0)", kBox), false, twistL(2.0, std::sqrt(0.18)), {O}, {Vec3(0.4, 0, 0.4)}},
      {"bend", wrap("bend", R"("k": 0.8)", R"({"type": "box", "half_extents": [0.9, 0.15, 0.3]})"), false, bendL(0.8, std::sqrt(0.81 + 0.0225)), {O}, {Vec3(0, 0.5, 0)}},
      {"round", wrap("round", R"("radius": 0.1)", kBox), false, 1, {Vec3(0.35, 0, 0)}, {Vec3(0.45, 0, 0)}},
      {"onion", wrap("onion", R"("thickness": 0.05)", R"({"type": "sphere", "radius": 0.8})"), false, 1, {Vec3(0.8, 0, 0)}, {O}},
      {"displace_sine", wrap("displace", R"("amplitude": 0.05, "frequency": 6)", R"({"type": "sphere", "radius": 0.8})"), false, 1 + 0.05 * 6, {O}, {Vec3(1.0, 0, 0)}},
      {"displace_noise", wrap("displace", R"("kind": "noise", "amplitude": 0.05, "frequency": 3, "octaves": 3)", R"({"type": "sphere", "radius": 0.8})"), false,
       1 + 0.05 * 3 * eval::noise::kNoiseLipschitz * fbmSum(3, 1.0), {O}, {Vec3(1.0, 0, 0)}},
      {"warp", wrap("warp", R"("amplitude": 0.1, "frequency": 1.5, "octaves": 2)", kBox), false,
       1 + 0.1 * 1.5 * std::sqrt(3.0) * eval::noise::kNoiseLipschitz * fbmSum(2, 1.0), {O}, {Vec3(0, 1.2, 0)}},
  };
}

}  // namespace sdfkit::test
