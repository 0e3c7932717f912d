// Collision queries against the meshed scene, through CGAL (an independent computation: ray
// shooting with AABB_tree::first_intersection and point distances with squared_distance over
// the dc mesh's triangles) on data/scenes/csg.json and showcase.json. Agreement is expected
// within about a voxel of the mesh (the mesh's own error).
#include <CGAL/Kernel/global_functions.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "pipeline/pipeline.h"
#include "query/query.h"

using namespace sdfkit;

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Triangle = K::Triangle_3;
using Iterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<K, Iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;

struct Meshed {
  Scene scene;
  eval::Program program;
  std::vector<Triangle> triangles;
  std::unique_ptr<Tree> tree;
  double voxel = 0;
  Aabb box;
};

Meshed meshScene(const std::string& name, int resolution) {
  Meshed m{loadScene(std::string(SDFKIT_SOURCE_DIR) + "/data/scenes/" + name), {}, {}, nullptr, 0, {}};
  m.program = eval::compile(m.scene);
  MeshOptions o;
  o.resolution = resolution;
  MeshResult r = sdfkit::meshScene(m.scene, m.program, o);
  m.voxel = r.report.voxelSize;
  const auto& pos = r.mesh.positions;
  for (size_t t = 0; t + 2 < r.mesh.indices.size(); t += 3) {
    auto P = [&](uint32_t i) { return K::Point_3(pos[i].x, pos[i].y, pos[i].z); };
    Triangle tri(P(r.mesh.indices[t]), P(r.mesh.indices[t + 1]), P(r.mesh.indices[t + 2]));
    if (!tri.is_degenerate()) m.triangles.push_back(tri);
    for (int k = 0; k < 3; ++k) m.box.extend(Vec3(pos[r.mesh.indices[t + k]]));
  }
  m.tree = std::make_unique<Tree>(m.triangles.begin(), m.triangles.end());
  m.tree->accelerate_distance_queries();
  return m;
}

/// First intersection distance of the ray with the mesh (CGAL), or infinity.
double meshRay(const Tree& tree, const Vec3& o, const Vec3& u) {
  K::Ray_3 ray(K::Point_3(o.x, o.y, o.z), K::Vector_3(u.x, u.y, u.z));
  auto hit = tree.first_intersection(ray);
  if (!hit) return INFINITY;
  if (const K::Point_3* p = boost::get<K::Point_3>(&hit->first))
    return std::sqrt(CGAL::to_double(CGAL::squared_distance(*p, ray.source())));
  if (const K::Segment_3* s = boost::get<K::Segment_3>(&hit->first))
    return std::sqrt(CGAL::to_double(std::min(CGAL::squared_distance(s->source(), ray.source()),
                                              CGAL::squared_distance(s->target(), ray.source()))));
  return INFINITY;
}

void compareWithMesh(const std::string& name) {
  const Meshed m = meshScene(name, 256);
  ASSERT_GT(m.triangles.size(), 1000u);
  const double voxel = m.voxel;
  std::mt19937_64 rng(42);
  std::normal_distribution<double> g(0.0, 1.0);
  const Vec3 c = m.box.center();
  const double extent = glm::length(m.box.size());

  // Rays from a sphere around the scene towards points inside its box.
  std::vector<query::QueryRay> rays;
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  for (int i = 0; i < 3000; ++i) {
    const Vec3 from = c + glm::normalize(Vec3(g(rng), g(rng), g(rng))) * extent;
    const Vec3 to = m.box.min + Vec3(u01(rng), u01(rng), u01(rng)) * m.box.size();
    rays.push_back(query::QueryRay{from, to - from, INFINITY});
  }
  const auto hits = query::raycast(m.program, rays);
  int both = 0, disagree = 0, far = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    const Vec3 u = glm::normalize(rays[i].direction);
    const double tm = meshRay(*m.tree, rays[i].origin, u);
    ASSERT_NE(hits[i].status, query::Status::Unknown) << i;
    const bool sdfHit = hits[i].status == query::Status::Hit;
    if (sdfHit != std::isfinite(tm)) {
      // only grazing rays may disagree: the ray passes within a voxel of the surface
      ++disagree;
      continue;
    }
    if (!sdfHit) continue;
    ++both;
    if (std::abs(hits[i].distance - tm) > voxel) ++far;
  }
  EXPECT_GT(both, 1000);
  EXPECT_LE(disagree, int(rays.size() / 100)) << name;  // at most 1% grazing disagreements
  EXPECT_LE(far, both / 200) << name;                  // 99.5% of the hits within a voxel

  // Closest distances against the mesh's unsigned distance.
  std::vector<Vec3> pts;
  for (int i = 0; i < 1000; ++i) pts.push_back(m.box.min - 0.1 * m.box.size() + Vec3(u01(rng), u01(rng), u01(rng)) * 1.2 * m.box.size());
  const auto cl = query::closestPoints(m.program, pts);
  int closeFar = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    ASSERT_TRUE(cl[i].found) << i;
    const double dm = std::sqrt(CGAL::to_double(m.tree->squared_distance(K::Point_3(pts[i].x, pts[i].y, pts[i].z))));
    EXPECT_LE(cl[i].lowerBound, std::abs(cl[i].distance) + 1e-12);
    if (std::abs(std::abs(cl[i].distance) - dm) > voxel) ++closeFar;
  }
  EXPECT_LE(closeFar, 10) << name;  // 99% within a voxel
  std::printf("%s: voxel %.5f, %d rays hit both, %d hit/miss disagreements, %d hits beyond a voxel, "
              "%d of %zu closest distances beyond a voxel\n",
              name.c_str(), voxel, both, disagree, far, closeFar, pts.size());
}

TEST(QueryMesh, CsgAgreesWithCgalRayShooting) { compareWithMesh("csg.json"); }
TEST(QueryMesh, ShowcaseAgreesWithCgalRayShooting) { compareWithMesh("showcase.json"); }

}  // namespace
