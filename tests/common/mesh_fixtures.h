#pragma once
// Meshes and mesh measurements shared by the tests and the quality tool (tests/bench): one
// definition of the icosphere and of the sharpness figures that docs/meshing.md reports and the
// tests assert. No gtest here (the quality tool is a plain program).
#include <glm/gtc/constants.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
#include <vector>

#include "core/material.h"
#include "core/math.h"
#include "eval/program.h"
#include "mesh/mesh.h"

namespace sdfkit::test {

/// The mesh with vertices of bit-identical positions merged (what importers and slicers do);
/// *distinct: how many positions are left.
inline mesh::Mesh weldedByPosition(const mesh::Mesh& m, size_t* distinct) {
  std::map<std::tuple<float, float, float>, uint32_t> ids;
  mesh::Mesh w;
  std::vector<uint32_t> remap(m.positions.size());
  for (size_t i = 0; i < m.positions.size(); ++i) {
    const Vec3f& p = m.positions[i];
    auto [it, fresh] = ids.emplace(std::make_tuple(p.x, p.y, p.z), uint32_t(w.positions.size()));
    if (fresh) w.positions.push_back(p);
    remap[i] = it->second;
  }
  for (uint32_t v : m.indices) w.indices.push_back(remap[v]);
  *distinct = w.positions.size();
  return w;
}

/// Icosphere: an icosahedron subdivided `levels` times, vertices pushed to radius r around
/// `centre`. Closed, outward, genus 0: V - E + F = 2.
inline mesh::Mesh icosphere(double r, int levels, Vec3 centre = Vec3(0.0)) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Vec3> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                         {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<uint32_t> f = {0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4, 11, 10, 2, 10, 7, 6, 7, 1, 8,
                             3, 9, 4, 3, 4, 2, 3, 2, 6, 3, 6, 8, 3, 8, 9, 4, 9, 5, 2, 4, 11, 6, 2, 10, 8, 6, 7, 9, 8, 1};
  for (Vec3& p : v) p = glm::normalize(p);
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
    auto midpoint = [&](uint32_t a, uint32_t b) {
      auto key = std::make_pair(std::min(a, b), std::max(a, b));
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back(glm::normalize(v[a] + v[b]));
      mid.emplace(key, uint32_t(v.size() - 1));
      return uint32_t(v.size() - 1);
    };
    std::vector<uint32_t> g;
    for (size_t i = 0; i < f.size(); i += 3) {
      uint32_t a = f[i], b = f[i + 1], c = f[i + 2];
      uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
      g.insert(g.end(), {a, ab, ca, b, bc, ab, c, ca, bc, ab, bc, ca});
    }
    f.swap(g);
  }
  mesh::Mesh m;
  m.materials.push_back(Material{"default"});
  for (const Vec3& p : v) m.positions.push_back(Vec3f(centre + r * p));
  m.indices = f;
  m.triangleMaterial.assign(m.triangleCount(), 0);
  return m;
}

/// Largest distance from a true corner to the nearest mesh vertex, in voxels of size h.
inline double worstCornerVoxels(const mesh::Mesh& m, const std::vector<Vec3>& corners, double h) {
  double worst = 0;
  for (const Vec3& c : corners) {
    double best = 1e9;
    for (const Vec3f& v : m.positions) best = std::min(best, glm::length(Vec3(v) - c));
    worst = std::max(worst, best / h);
  }
  return worst;
}

/// Area-weighted mean angle (degrees) between triangle normals and the SDF gradient at their
/// centroids (the true face normal on a box).
inline double meanNormalErrorDegrees(const mesh::Mesh& m, const eval::Program& p) {
  double wsum = 0, asum = 0;
  for (size_t t = 0; t < m.triangleCount(); ++t) {
    Vec3 a(m.positions[m.indices[t * 3]]), b(m.positions[m.indices[t * 3 + 1]]), c(m.positions[m.indices[t * 3 + 2]]);
    Vec3 n = glm::cross(b - a, c - a);
    double area = glm::length(n);
    if (area <= 0) continue;
    Vec3 g = glm::normalize(p.gradient((a + b + c) / 3.0));
    wsum += area * std::acos(std::clamp(glm::dot(n / area, g), -1.0, 1.0)) * 180.0 / glm::pi<double>();
    asum += area;
  }
  return asum > 0 ? wsum / asum : 0.0;
}

}  // namespace sdfkit::test
