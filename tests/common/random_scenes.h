#pragma once
// Random scene trees for property tests: every node type of lib/sdf/node.h but custom, mesh and
// grid (primitives, 2D shapes through extrude / revolve, every combinator, transforms in all three
// rotation forms, modifiers, materials), nested up to four levels, sometimes clipped by bounds that
// cut the model, sometimes joined to an unbounded gyroid, Schwarz P, plane or infinite cylinder
// under fixed bounds. The same seed gives the same scene text on every machine: std::mt19937 and
// integer draws only (no std::uniform_real_distribution, whose results the standard leaves to the
// library), every number an integer count of thousandths divided by 1000 (one correctly rounded
// division), every draw in its own braced-list element or statement (sequenced left to right).
// Some trees are rejected by the reader (e.g. a repetition cell smaller than its child) and some
// have no interior (an intersection of shapes that do not overlap): tests skip and count those.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <random>
#include <string>

#include <nlohmann/json.hpp>

namespace sdfkit::test {

class RandomScenes {
 public:
  /// fractals = false leaves out the Mandelbulb, whose estimator is not a guaranteed distance
  /// bound near its surface (docs/scene-format.md): for tests of the Lipschitz guarantees.
  explicit RandomScenes(uint32_t seed, bool fractals = true) : rng_(seed), fractals_(fractals) {}

  /// One scene file's text.
  std::string next() {
    nlohmann::json s;
    s["sdf"] = node(int(between(1, 4)));
    if (chance(35)) {
      s["bounds"] = {{"min", {u(-1.0, -0.1), u(-1.0, -0.1), u(-1.0, -0.1)}}, {"max", {u(0.1, 1.0), u(0.1, 1.0), u(0.1, 1.0)}}};
    } else if (chance(12)) {
      Json open;
      switch (rng_() % 4) {
        case 0: open = {{"type", "gyroid"}, {"period", u(0.3, 1.0)}, {"thickness", u(0.02, 0.08)}}; break;
        case 1: open = {{"type", "schwarz_p"}, {"period", u(0.3, 1.0)}, {"thickness", u(0.02, 0.08)}}; break;
        case 2: open = {{"type", "plane"}, {"normal", v3(-1, 1)}, {"offset", u(-0.2, 0.2)}}; break;
        default: open = {{"type", "infinite_cylinder"}, {"radius", u(0.05, 0.3)}}; break;
      }
      s["sdf"] = Json{{"type", "union"}, {"children", {s["sdf"], open}}};
      s["bounds"] = {{"min", {-0.8, -0.8, -0.8}}, {"max", {0.8, 0.8, 0.8}}};
    }
    if (chance(25)) {  // materials on a few nodes of the tree
      s["materials"] = {{"red", {{"base_color", {0.8, 0.1, 0.1}}}}, {"blue", {{"base_color", {0.1, 0.2, 0.9}}, {"metallic", 0.5}}}};
      s["sdf"]["material"] = "red";
      if (s["sdf"].contains("children")) s["sdf"]["children"][0]["material"] = "blue";
      if (s["sdf"].contains("child")) s["sdf"]["child"]["material"] = "blue";
    }
    return s.dump();
  }

 private:
  using Json = nlohmann::json;
  std::mt19937 rng_;
  bool fractals_ = true;

  uint32_t between(uint32_t lo, uint32_t hi) { return lo + rng_() % (hi - lo + 1); }  // inclusive
  bool chance(int percent) { return int(rng_() % 100) < percent; }
  /// A number in [a, b] on the grid of thousandths: an integer count divided by 1000.
  double u(double a, double b) {
    const long lo = std::lround(a * 1000.0), hi = std::lround(b * 1000.0);
    return double(lo + long(rng_() % uint32_t(hi - lo + 1))) / 1000.0;
  }
  Json v3(double a, double b) { return Json{u(a, b), u(a, b), u(a, b)}; }
  template <class T>
  T pick(std::initializer_list<T> items) { return *(items.begin() + rng_() % items.size()); }

  Json shape2d() {
    switch (rng_() % 3) {
      case 0: return {{"type", "circle"}, {"radius", u(0.1, 0.4)}};
      case 1: return {{"type", "rect"}, {"half_extents", {u(0.1, 0.4), u(0.1, 0.4)}}};
      default: {
        Json v = Json::array();
        for (uint32_t i = 0, n = between(3, 6); i < n; ++i) v.push_back({u(-0.5, 0.5), u(-0.5, 0.5)});
        return {{"type", "polygon"}, {"vertices", v}};
      }
    }
  }

  Json primitive() {
    const std::string t = pick<const char*>({"sphere", "box", "round_box", "torus", "capsule", "cylinder", "box_frame",
                                              "capped_torus", "link", "cone", "round_cone", "hex_prism", "tri_prism",
                                              "pyramid", "octahedron", "rhombus", "ellipsoid", "menger", "extrude",
                                              "revolve", "rounded_cylinder", "mandelbulb", "box", "sphere", "box"});
    if (t == "sphere") return {{"type", t}, {"radius", u(0.2, 0.8)}};
    if (t == "box") return {{"type", t}, {"half_extents", v3(0.1, 0.7)}};
    if (t == "round_box") {
      Json h = v3(0.2, 0.7);
      const double m = std::min({h[0].get<double>(), h[1].get<double>(), h[2].get<double>()});
      return {{"type", t}, {"half_extents", h}, {"radius", u(0.01, 0.9 * m)}};
    }
    if (t == "torus") return {{"type", t}, {"major_radius", u(0.3, 0.7)}, {"minor_radius", u(0.01, 0.25)}};
    if (t == "capsule") return {{"type", t}, {"a", v3(-0.5, 0.5)}, {"b", v3(-0.5, 0.5)}, {"radius", u(0.05, 0.3)}};
    if (t == "cylinder") return {{"type", t}, {"radius", u(0.1, 0.6)}, {"half_height", u(0.1, 0.6)}};
    if (t == "rounded_cylinder") {
      const double r = u(0.15, 0.6), h = u(0.15, 0.6);
      return {{"type", t}, {"radius", r}, {"rounding", u(0.01, 0.9 * std::min(r, h))}, {"half_height", h}};
    }
    if (t == "mandelbulb" && !fractals_) return {{"type", "sphere"}, {"radius", u(0.2, 0.8)}};
    if (t == "mandelbulb")  // small: an expensive estimator
      return {{"type", "scale"}, {"factor", u(0.3, 0.6)}, {"child", {{"type", t}, {"power", between(2, 8)}, {"iterations", between(3, 6)}}}};
    if (t == "box_frame") return {{"type", t}, {"half_extents", v3(0.3, 0.7)}, {"thickness", u(0.005, 0.1)}};
    if (t == "capped_torus")
      return {{"type", t}, {"major_radius", u(0.3, 0.7)}, {"minor_radius", u(0.05, 0.2)}, {"angle", u(10, 170)}};
    if (t == "link")
      return {{"type", t}, {"half_length", u(0.1, 0.4)}, {"major_radius", u(0.2, 0.4)}, {"minor_radius", u(0.04, 0.12)}};
    if (t == "cone")
      return {{"type", t}, {"half_height", u(0.2, 0.6)}, {"radius1", u(0.1, 0.6)}, {"radius2", chance(50) ? 0.0 : u(0.0, 0.4)}};
    if (t == "round_cone") {
      const double r1 = u(0.1, 0.4), r2 = u(0.05, 0.3);
      return {{"type", t}, {"radius1", r1}, {"radius2", r2}, {"height", std::abs(r1 - r2) + u(0.1, 0.6)}};
    }
    if (t == "hex_prism" || t == "tri_prism") return {{"type", t}, {"radius", u(0.1, 0.5)}, {"half_height", u(0.1, 0.5)}};
    if (t == "pyramid") return {{"type", t}, {"height", u(0.3, 1.2)}};
    if (t == "octahedron") return {{"type", t}, {"radius", u(0.2, 0.8)}};
    if (t == "rhombus")
      return {{"type", t}, {"la", u(0.2, 0.6)}, {"lb", u(0.1, 0.4)}, {"half_height", u(0.05, 0.2)}, {"rounding", u(0.0, 0.05)}};
    if (t == "ellipsoid") return {{"type", t}, {"radii", v3(0.15, 0.7)}};
    if (t == "menger") return {{"type", t}, {"iterations", between(0, 3)}, {"half_size", u(0.3, 0.8)}};
    if (t == "extrude") return {{"type", t}, {"half_height", u(0.05, 0.5)}, {"child", shape2d()}};
    return {{"type", "revolve"}, {"offset", u(0.0, 0.4)}, {"child", shape2d()}};
  }

  Json node(int depth) {
    const uint32_t r = rng_() % 100;
    if (depth <= 0 || r < 30) return primitive();
    if (r < 65) {
      const std::string t = pick<const char*>({"union", "intersection", "difference", "xor", "smooth_union",
                                                "smooth_intersection", "smooth_difference", "chamfer_union",
                                                "chamfer_intersection", "chamfer_difference", "union", "difference"});
      Json children = Json::array();
      for (uint32_t i = 0, n = between(2, 3); i < n; ++i) children.push_back(node(depth - 1));
      Json n{{"type", t}, {"children", children}};
      if (t.rfind("smooth", 0) == 0) {
        n["k"] = u(0.02, 0.3);
        if (chance(30)) n["blend"] = "exponential";
      }
      if (t.rfind("chamfer", 0) == 0) n["radius"] = u(0.02, 0.2);
      return n;
    }
    const std::string t = pick<const char*>({"translate", "rotate", "scale", "mirror", "repeat", "polar_repeat",
                                              "elongate", "twist", "bend", "round", "onion", "displace", "warp",
                                              "rotate", "translate"});
    Json c = node(depth - 1);
    auto small = [&](Json child) { return Json{{"type", "scale"}, {"factor", 0.4}, {"child", std::move(child)}}; };
    if (t == "translate") return {{"type", t}, {"offset", v3(-0.3, 0.3)}, {"child", c}};
    if (t == "rotate") {
      switch (rng_() % 3) {
        case 0: return {{"type", t}, {"axis", v3(-1, 1)}, {"degrees", u(-180, 180)}, {"child", c}};
        case 1: return {{"type", t}, {"euler", v3(-90, 90)}, {"child", c}};
        default: return {{"type", t}, {"quaternion", {u(-1, 1), u(-1, 1), u(-1, 1), u(0.1, 1)}}, {"child", c}};
      }
    }
    if (t == "scale") return {{"type", t}, {"factor", chance(50) ? Json(u(0.5, 1.5)) : v3(0.5, 1.5)}, {"child", c}};
    if (t == "mirror") return {{"type", t}, {"axes", pick<const char*>({"x", "y", "z", "xy", "xyz"})}, {"child", c}};
    if (t == "repeat")
      return {{"type", t}, {"spacing", v3(0.4, 1.0)}, {"limit", {between(0, 1), between(0, 1), between(0, 1)}},
              {"mirrored", chance(30)}, {"child", small(c)}};
    if (t == "polar_repeat")
      return {{"type", t}, {"count", between(2, 8)},
              {"child", {{"type", "translate"}, {"offset", {u(0.2, 0.5), 0, 0}}, {"child", small(c)}}}};
    if (t == "elongate") return {{"type", t}, {"elongation", v3(0, 0.3)}, {"child", c}};
    if (t == "twist") return {{"type", t}, {"k", u(-3, 3)}, {"child", c}};
    if (t == "bend") return {{"type", t}, {"k", u(-1.5, 1.5)}, {"child", c}};
    if (t == "round") return {{"type", t}, {"radius", u(0.01, 0.1)}, {"child", c}};
    if (t == "onion") return {{"type", t}, {"thickness", u(0.02, 0.08)}, {"child", c}};
    if (t == "displace") {
      if (chance(50))
        return {{"type", t}, {"kind", "sine"}, {"amplitude", u(0.01, 0.08)}, {"frequency", u(2, 12)}, {"child", c}};
      return {{"type", t}, {"kind", "noise"}, {"amplitude", u(0.01, 0.08)}, {"frequency", u(2, 8)},
              {"octaves", between(1, 3)}, {"seed", between(0, 9)}, {"child", c}};
    }
    return {{"type", "warp"}, {"amplitude", u(0.01, 0.1)}, {"frequency", u(1, 4)}, {"child", c}};
  }
};

}  // namespace sdfkit::test
