#pragma once
// Small math vocabulary shared by all modules, on top of GLM.
#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace sdfkit {

using Vec3 = glm::dvec3;
using Vec3f = glm::vec3;
using Mat3 = glm::dmat3;

/// Set bits of x. Debian builds for baseline x86-64 (no POPCNT), where __builtin_popcount is a
/// call into libgcc (1.4 % of a csg mesh job's samples at 512); the bit-parallel sum is inline.
inline uint32_t popcount64(uint64_t x) {
#if defined(__POPCNT__) || !defined(__x86_64__)
  return uint32_t(__builtin_popcountll(x));
#else
  x = x - ((x >> 1) & 0x5555555555555555ull);
  x = (x & 0x3333333333333333ull) + ((x >> 2) & 0x3333333333333333ull);
  x = (x + (x >> 4)) & 0x0f0f0f0f0f0f0f0full;
  return uint32_t((x * 0x0101010101010101ull) >> 56);
#endif
}

/// The largest component.
inline double maxComponent(const Vec3& v) { return std::max({v.x, v.y, v.z}); }

/// Axis-aligned box in world space. An empty box has min > max.
struct Aabb {
  Vec3 min{std::numeric_limits<double>::infinity()};
  Vec3 max{-std::numeric_limits<double>::infinity()};

  static Aabb infinite() {
    const double inf = std::numeric_limits<double>::infinity();
    return {Vec3(-inf), Vec3(inf)};
  }
  bool empty() const { return min.x > max.x || min.y > max.y || min.z > max.z; }
  bool finite() const {
    return std::isfinite(min.x) && std::isfinite(min.y) && std::isfinite(min.z) &&
           std::isfinite(max.x) && std::isfinite(max.y) && std::isfinite(max.z);
  }
  Vec3 size() const { return max - min; }
  Vec3 center() const { return 0.5 * (min + max); }
  void extend(const Vec3& p) {
    min = glm::min(min, p);
    max = glm::max(max, p);
  }
  Aabb expanded(double margin) const { return {min - Vec3(margin), max + Vec3(margin)}; }
  static Aabb unite(const Aabb& a, const Aabb& b) { return {glm::min(a.min, b.min), glm::max(a.max, b.max)}; }
  static Aabb intersect(const Aabb& a, const Aabb& b) { return {glm::max(a.min, b.min), glm::min(a.max, b.max)}; }
};

}  // namespace sdfkit
