// Collision queries against closed forms: closest points (sphere, box, torus), ray hits (sphere,
// box, and the torus quartic), sphere sweeps (sphere-sphere, sphere-box through the Minkowski
// sum), shape casts (sphere and box moving against a sphere and a box), the guarantees (never a
// hit later than the true contact, no miss where there is a contact), and thread-count
// independence.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <optional>
#include <random>
#include <sstream>

#include "core/error.h"
#include "pipeline/pipeline.h"
#include "query/query.h"
#include "random_scenes.h"

using namespace sdfkit;

namespace {

eval::Program compileJson(const std::string& sdf) {
  return eval::compile(parseScene("{\"sdf\": " + sdf + "}", "test"));
}

const Vec3 kCentre(0.3, -0.2, 0.1);
const double kRadius = 0.8;
const Vec3 kHalf(0.5, 0.3, 0.7);
const double kMajor = 0.9, kMinor = 0.25;

eval::Program sphereProgram() {
  return compileJson("{\"type\": \"translate\", \"offset\": [0.3, -0.2, 0.1], \"child\": {\"type\": \"sphere\", \"radius\": 0.8}}");
}
eval::Program boxProgram() { return compileJson("{\"type\": \"box\", \"half_extents\": [0.5, 0.3, 0.7]}"); }
eval::Program torusProgram() {
  return compileJson("{\"type\": \"torus\", \"major_radius\": 0.9, \"minor_radius\": 0.25}");
}

/// Seeded points at magnitudes from 1e-3 to 1e2 around the origin.
std::vector<Vec3> randomPoints(size_t n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> e(-3.0, 2.0);
  std::vector<Vec3> pts;
  while (pts.size() < n) {
    Vec3 v(g(rng), g(rng), g(rng));
    if (glm::length(v) < 1e-9) continue;
    pts.push_back(glm::normalize(v) * std::pow(10.0, e(rng)));
  }
  return pts;
}

// --- closed forms ------------------------------------------------------------------------

/// First entry t >= 0 of o + t u into the sphere, or infinity.
double raySphere(const Vec3& o, const Vec3& u, const Vec3& c, double r) {
  const Vec3 oc = o - c;
  const double b = glm::dot(oc, u), cc = glm::dot(oc, oc) - r * r;
  if (cc <= 0) return 0.0;
  const double disc = b * b - cc;
  if (disc < 0) return INFINITY;
  const double t = -b - std::sqrt(disc);
  return t >= 0 ? t : INFINITY;
}
/// First entry t >= 0 into the box [lo, hi], or infinity.
double rayBox(const Vec3& o, const Vec3& u, const Vec3& lo, const Vec3& hi) {
  double t0 = 0, t1 = INFINITY;
  for (int a = 0; a < 3; ++a) {
    if (u[a] == 0) {
      if (o[a] < lo[a] || o[a] > hi[a]) return INFINITY;
      continue;
    }
    double ta = (lo[a] - o[a]) / u[a], tb = (hi[a] - o[a]) / u[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return INFINITY;
  }
  return t0;
}
/// First entry into a finite cylinder's side (axis a through p, half length h around p, radius r).
double rayCylinderSide(const Vec3& o, const Vec3& u, const Vec3& p, int axis, double h, double r) {
  const int i = (axis + 1) % 3, j = (axis + 2) % 3;
  const double ox = o[i] - p[i], oy = o[j] - p[j], ux = u[i], uy = u[j];
  const double A = ux * ux + uy * uy, B = ox * ux + oy * uy, C = ox * ox + oy * oy - r * r;
  auto within = [&](double t) { return std::abs(o[axis] + t * u[axis] - p[axis]) <= h; };
  if (C <= 0 && within(0)) return 0.0;
  if (A == 0) return INFINITY;
  const double disc = B * B - A * C;
  if (disc < 0) return INFINITY;
  const double t = (-B - std::sqrt(disc)) / A;
  return t >= 0 && within(t) ? t : INFINITY;
}
/// First entry into the box [-b, b] grown by R (the Minkowski sum with a ball): the union of
/// three slabs-grown boxes, twelve edge cylinders and eight corner balls.
double rayRoundedBox(const Vec3& o, const Vec3& u, const Vec3& b, double R) {
  double t = INFINITY;
  for (int a = 0; a < 3; ++a) {
    Vec3 g = b;
    g[a] += R;
    t = std::min(t, rayBox(o, u, -g, g));
    for (int s1 = -1; s1 <= 1; s1 += 2)
      for (int s2 = -1; s2 <= 1; s2 += 2) {
        Vec3 p(0.0);
        p[(a + 1) % 3] = s1 * b[(a + 1) % 3];
        p[(a + 2) % 3] = s2 * b[(a + 2) % 3];
        t = std::min(t, rayCylinderSide(o, u, p, a, b[a], R));
      }
  }
  for (int k = 0; k < 8; ++k) t = std::min(t, raySphere(o, u, Vec3(k & 1 ? b.x : -b.x, k & 2 ? b.y : -b.y, k & 4 ? b.z : -b.z), R));
  return t;
}
/// First root of the torus quartic (x^2+y^2+z^2+R^2-r^2)^2 - 4 R^2 (x^2+z^2) along the ray:
/// sign changes on a fine grid, then bisection (the polynomial is independent of the SDF).
double rayTorus(const Vec3& o, const Vec3& u, double R, double r, double tMax) {
  auto P = [&](double t) {
    const Vec3 p = o + t * u;
    const double s = glm::dot(p, p) + R * R - r * r;
    return s * s - 4 * R * R * (p.x * p.x + p.z * p.z);
  };
  const int n = 200000;
  double prev = P(0);
  if (prev <= 0) return 0.0;
  for (int k = 1; k <= n; ++k) {
    double t1 = tMax * k / n, v = P(t1);
    if (v <= 0) {
      double a = tMax * (k - 1) / n, b = t1;
      for (int it = 0; it < 200; ++it) {
        double m = 0.5 * (a + b);
        (P(m) > 0 ? a : b) = m;
      }
      return 0.5 * (a + b);
    }
    prev = v;
  }
  return INFINITY;
}

// --- closest points ------------------------------------------------------------------------

TEST(QueryClosest, SphereClosedForm) {
  const eval::Program p = sphereProgram();
  auto pts = randomPoints(2000, 1);
  for (Vec3& v : pts) v += kCentre;
  const auto r = query::closestPoints(p, pts);
  for (size_t i = 0; i < pts.size(); ++i) {
    const Vec3 d = pts[i] - kCentre;
    if (glm::length(d) < 1e-2) continue;  // near the medial point every surface point is as far
    const Vec3 q = kCentre + kRadius * glm::normalize(d);
    ASSERT_TRUE(r[i].found);
    EXPECT_NEAR(r[i].distance, glm::length(d) - kRadius, 1e-6) << i;
    EXPECT_LT(glm::length(r[i].point - q), 1e-6) << i;
    EXPECT_TRUE(r[i].certified) << i;
    EXPECT_LE(r[i].lowerBound, std::abs(r[i].distance) + 1e-12);
  }
}

TEST(QueryClosest, BoxClosedForm) {
  const eval::Program p = boxProgram();
  const auto pts = randomPoints(3000, 2);
  const auto r = query::closestPoints(p, pts);
  int inside = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    const Vec3 x = pts[i];
    Vec3 q;
    double dist;
    if (glm::all(glm::lessThan(glm::abs(x), kHalf))) {
      // inside: the nearest face; skip points nearly equidistant from two faces
      Vec3 gap = kHalf - glm::abs(x);
      int a = gap.x < gap.y ? (gap.x < gap.z ? 0 : 2) : (gap.y < gap.z ? 1 : 2);
      double second = INFINITY;
      for (int k = 0; k < 3; ++k)
        if (k != a) second = std::min(second, gap[k]);
      if (second - gap[a] < 1e-3) continue;
      q = x;
      q[a] = x[a] < 0 ? -kHalf[a] : kHalf[a];
      dist = -gap[a];
      ++inside;
    } else {
      q = glm::clamp(x, -kHalf, kHalf);
      dist = glm::length(x - q);
    }
    EXPECT_NEAR(r[i].distance, dist, 1e-6) << i;
    EXPECT_LT(glm::length(r[i].point - q), 1e-6) << i;
    EXPECT_TRUE(r[i].certified) << i;
  }
  EXPECT_GT(inside, 100);
}

TEST(QueryClosest, TorusClosedForm) {
  const eval::Program p = torusProgram();
  const auto pts = randomPoints(3000, 3);
  const auto r = query::closestPoints(p, pts);
  for (size_t i = 0; i < pts.size(); ++i) {
    const Vec3 x = pts[i];
    const double rho = std::hypot(x.x, x.z);
    if (rho < 1e-2) continue;  // on the axis the whole ring is closest
    const Vec3 ring = kMajor * Vec3(x.x / rho, 0.0, x.z / rho);
    if (glm::length(x - ring) < 1e-2) continue;  // on the core circle
    const Vec3 q = ring + kMinor * glm::normalize(x - ring);
    EXPECT_NEAR(r[i].distance, glm::length(x - ring) - kMinor, 1e-6) << i;
    EXPECT_LT(glm::length(r[i].point - q), 1e-6) << i;
    EXPECT_TRUE(r[i].certified) << i;
  }
}

// A bound field (an ellipsoid is not an exact distance): projection alone does not certify, the
// local search finds the closest point of a dense parametric sampling of the surface or better.
TEST(QueryClosest, EllipsoidBoundFieldSearch) {
  const eval::Program p = compileJson("{\"type\": \"ellipsoid\", \"radii\": [1.0, 0.5, 0.3]}");
  ASSERT_FALSE(p.exact());
  const Vec3 radii(1.0, 0.5, 0.3);
  std::vector<Vec3> pts = {{1.5, 0.4, 0.2}, {0.2, 1.1, -0.4}, {-0.7, -0.2, 0.9}, {0.1, 0.05, 0.02}, {2.0, 2.0, 2.0}};
  const auto r = query::closestPoints(p, pts);
  const int n = 1500;
  for (size_t i = 0; i < pts.size(); ++i) {
    double best = INFINITY;
    for (int a = 0; a <= n; ++a)
      for (int b = 0; b < 2 * n; b += 1) {
        const double th = M_PI * a / n, ph = M_PI * b / n;
        const Vec3 s(radii.x * std::sin(th) * std::cos(ph), radii.y * std::sin(th) * std::sin(ph), radii.z * std::cos(th));
        best = std::min(best, glm::length(pts[i] - s));
      }
    const double ours = std::abs(r[i].distance);
    EXPECT_LE(ours, best + 1e-9) << i;          // a true surface point, at least as near as the sampling
    EXPECT_GE(ours, best - 2e-3) << i;          // the sampling's spacing
    EXPECT_LE(r[i].lowerBound, ours + 1e-12) << i;
    EXPECT_LE(r[i].lowerBound, best + 1e-12) << i;  // proven: below the true distance
    // the point is on the surface: x^2/a^2 + ... = 1
    const Vec3 q = r[i].point / radii;
    EXPECT_NEAR(glm::dot(q, q), 1.0, 1e-6) << i;
  }
}

// --- ray casts ---------------------------------------------------------------------------------

std::vector<query::QueryRay> randomRays(size_t n, uint64_t seed, double spread, double distance) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<query::QueryRay> rays;
  for (size_t i = 0; i < n; ++i) {
    const Vec3 from = glm::normalize(Vec3(g(rng), g(rng), g(rng))) * distance;
    const Vec3 target = Vec3(g(rng), g(rng), g(rng)) * spread;
    rays.push_back(query::QueryRay{from, target - from, INFINITY});
  }
  return rays;
}

void expectRays(const eval::Program& p, const std::vector<query::QueryRay>& rays,
                const std::function<double(const Vec3&, const Vec3&)>& truth, int* hits) {
  const auto r = query::raycast(p, rays);
  for (size_t i = 0; i < rays.size(); ++i) {
    const Vec3 u = glm::normalize(rays[i].direction);
    const double t = truth(rays[i].origin, u);
    if (std::isfinite(t)) {
      ++*hits;
      ASSERT_EQ(r[i].status, query::Status::Hit) << i;   // never a miss where there is a contact
      EXPECT_LE(r[i].distance, t + 1e-12) << i;         // never later than the true contact
      EXPECT_NEAR(r[i].distance, t, 1e-6) << i;
    } else {
      // a miss of the closed form: a grazing ray may stop within the tolerance of the surface
      if (r[i].status == query::Status::Hit) {
        EXPECT_LT(std::abs(p.distance(r[i].point)), 1e-9) << i;
      } else {
        EXPECT_EQ(r[i].status, query::Status::Miss) << i;
      }
    }
  }
}

TEST(QueryRaycast, SphereClosedForm) {
  const eval::Program p = sphereProgram();
  auto rays = randomRays(3000, 4, 0.6, 5.0);
  for (auto& r : rays) r.origin += kCentre;
  int hits = 0;
  expectRays(p, rays, [](const Vec3& o, const Vec3& u) { return raySphere(o, u, kCentre, kRadius); }, &hits);
  EXPECT_GT(hits, 1000);
}

TEST(QueryRaycast, BoxClosedForm) {
  const eval::Program p = boxProgram();
  int hits = 0;
  expectRays(p, randomRays(3000, 5, 0.5, 4.0), [](const Vec3& o, const Vec3& u) { return rayBox(o, u, -kHalf, kHalf); }, &hits);
  EXPECT_GT(hits, 1000);
}

TEST(QueryRaycast, TorusClosedForm) {
  const eval::Program p = torusProgram();
  int hits = 0;
  expectRays(p, randomRays(400, 6, 0.6, 3.0),
             [](const Vec3& o, const Vec3& u) { return rayTorus(o, u, kMajor, kMinor, 6.0); }, &hits);
  EXPECT_GT(hits, 100);
}

TEST(QueryRaycast, MaxDistanceAndInside) {
  const eval::Program p = sphereProgram();
  std::vector<query::QueryRay> rays = {
      {kCentre + Vec3(0, 0, -3), Vec3(0, 0, 1), 2.0},   // stops 0.2 short of the sphere: miss
      {kCentre + Vec3(0, 0, -3), Vec3(0, 0, 1), 2.5},   // reaches it
      {kCentre, Vec3(1, 0, 0), INFINITY},               // starts inside
  };
  const auto r = query::raycast(p, rays);
  EXPECT_EQ(r[0].status, query::Status::Miss);
  ASSERT_EQ(r[1].status, query::Status::Hit);
  EXPECT_NEAR(r[1].distance, 3.0 - kRadius, 1e-9);
  EXPECT_NEAR(r[1].normal.z, -1.0, 1e-9);
  ASSERT_EQ(r[2].status, query::Status::Hit);
  EXPECT_TRUE(r[2].inside);
  EXPECT_EQ(r[2].distance, 0.0);
  // the same with the local bounds: same answers (segment tracing)
  query::MarchOptions local;
  local.localBounds = true;
  const auto s = query::raycast(p, rays, local);
  for (size_t i = 0; i < rays.size(); ++i) {
    EXPECT_EQ(s[i].status, r[i].status);
    EXPECT_NEAR(s[i].distance, r[i].distance, 1e-9);
  }
  EXPECT_THROW(query::raycast(p, {{Vec3(0.0), Vec3(0.0), 1.0}}), Error);
}

// --- sweeps --------------------------------------------------------------------------------

std::vector<query::SphereSweep> randomSweeps(size_t n, uint64_t seed, double spread) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> rad(0.01, 0.6);
  std::vector<query::SphereSweep> s;
  for (size_t i = 0; i < n; ++i) {
    const Vec3 from = glm::normalize(Vec3(g(rng), g(rng), g(rng))) * 4.0;
    const Vec3 to = Vec3(g(rng), g(rng), g(rng)) * spread - from * 0.3;
    s.push_back(query::SphereSweep{rad(rng), from, to});
  }
  return s;
}

void expectSweeps(const eval::Program& p, const std::vector<query::SphereSweep>& sweeps,
                  const std::function<double(const Vec3&, const Vec3&, double)>& truth, int* hits) {
  const auto r = query::sweepSpheres(p, sweeps);
  for (size_t i = 0; i < sweeps.size(); ++i) {
    const Vec3 d = sweeps[i].to - sweeps[i].from;
    const double len = glm::length(d);
    const double s = truth(sweeps[i].from, d / len, sweeps[i].radius);
    if (s <= len) {
      ++*hits;
      ASSERT_EQ(r[i].status, query::Status::Hit) << i;
      EXPECT_LE(r[i].time, s / len + 1e-12) << i;
      EXPECT_NEAR(r[i].time, s / len, 1e-5) << i;
    } else if (r[i].status == query::Status::Hit) {
      EXPECT_LT(std::abs(p.distance(r[i].centre) - sweeps[i].radius), 1e-9) << i;  // grazing
    } else {
      EXPECT_EQ(r[i].status, query::Status::Miss) << i;
    }
  }
}

TEST(QuerySweep, SphereSphereClosedForm) {
  const eval::Program p = sphereProgram();
  auto sweeps = randomSweeps(3000, 7, 0.7);
  int hits = 0;
  expectSweeps(p, sweeps, [](const Vec3& o, const Vec3& u, double R) { return raySphere(o, u, kCentre, kRadius + R); }, &hits);
  EXPECT_GT(hits, 1000);
}

TEST(QuerySweep, SphereBoxClosedForm) {
  const eval::Program p = boxProgram();
  auto sweeps = randomSweeps(3000, 8, 0.8);
  int hits = 0;
  expectSweeps(p, sweeps, [](const Vec3& o, const Vec3& u, double R) { return rayRoundedBox(o, u, kHalf, R); }, &hits);
  EXPECT_GT(hits, 1000);
}

TEST(QuerySweep, InitialOverlapAndStationary) {
  const eval::Program p = sphereProgram();
  const auto r = query::sweepSpheres(p, {{0.5, kCentre + Vec3(1.0, 0, 0), kCentre + Vec3(3.0, 0, 0)},
                                         {0.1, kCentre + Vec3(2.0, 0, 0), kCentre + Vec3(2.0, 0, 0)}});
  ASSERT_EQ(r[0].status, query::Status::Hit);
  EXPECT_EQ(r[0].time, 0.0);
  EXPECT_TRUE(r[0].initiallyOverlapping);
  EXPECT_EQ(r[1].status, query::Status::Miss);
}

// --- shape casts ---------------------------------------------------------------------------

TEST(QueryShapeCast, SphereAgainstSphereAndBox) {
  const eval::Program movingSphere = compileJson("{\"type\": \"sphere\", \"radius\": 0.3}");
  const eval::Program sphere = sphereProgram(), box = boxProgram();
  std::vector<query::ShapeCastPath> paths = {
      {Vec3(-3, 0.1, 0.2), Vec3(3, 0.0, 0.0)}, {Vec3(0.5, 3, -0.3), Vec3(0.2, -2, 0.4)},
      {Vec3(2, 2, 2), Vec3(-1, -1.5, -1)}, {Vec3(-3, 2, 0), Vec3(3, 2, 0)}};
  query::ShapeCastOptions o;
  o.timeTolerance = 3e-6;
  for (int which = 0; which < 2; ++which) {
    const eval::Program& scene = which == 0 ? sphere : box;
    const auto r = query::shapeCast(scene, movingSphere, paths, o);
    for (size_t i = 0; i < paths.size(); ++i) {
      const Vec3 d = paths[i].to - paths[i].from;
      const double len = glm::length(d);
      const double s = which == 0 ? raySphere(paths[i].from, d / len, kCentre, kRadius + 0.3)
                                  : rayRoundedBox(paths[i].from, d / len, kHalf, 0.3);
      SCOPED_TRACE("scene " + std::to_string(which) + " path " + std::to_string(i));
      if (s <= len) {
        ASSERT_EQ(r[i].status, query::Status::Hit);
        EXPECT_LE(r[i].time, s / len + 1e-12);
        EXPECT_NEAR(r[i].time, s / len, 1e-5);
        EXPECT_GE(r[i].timeUpper, r[i].time);
      } else {
        EXPECT_EQ(r[i].status, query::Status::Miss);
      }
    }
  }
}

// A box moving against a sphere: relative to the box, the sphere's centre moves the other way,
// so the time of impact is the entry of that reversed segment into the box grown by the radius.
TEST(QueryShapeCast, BoxAgainstSphere) {
  const eval::Program movingBox = boxProgram();
  const eval::Program ball = compileJson("{\"type\": \"sphere\", \"radius\": 0.4}");
  std::vector<query::ShapeCastPath> paths = {
      {Vec3(-3, 0.1, 0.0), Vec3(3, 0.1, 0.0)}, {Vec3(2, 2.5, 1), Vec3(-0.3, -0.8, -0.2)}, {Vec3(0, 0, 4), Vec3(0.9, 0.5, 0.0)}};
  query::ShapeCastOptions o;
  o.timeTolerance = 3e-6;
  const auto r = query::shapeCast(ball, movingBox, paths, o);
  for (size_t i = 0; i < paths.size(); ++i) {
    const Vec3 d = paths[i].to - paths[i].from;
    const double len = glm::length(d);
    const double s = rayRoundedBox(-paths[i].from, -d / len, kHalf, 0.4);
    SCOPED_TRACE("path " + std::to_string(i));
    ASSERT_LE(s, len);
    ASSERT_EQ(r[i].status, query::Status::Hit);
    EXPECT_LE(r[i].time, s / len + 1e-12);
    EXPECT_NEAR(r[i].time, s / len, 1e-5);
  }
}

// The scene lies inside the moving shape at time 0: the contact is at time 0, although the
// moving shape's boundary reaches the scene only later.
TEST(QueryShapeCast, SceneInsideTheMovingShapeAtTimeZero) {
  const eval::Program tiny = compileJson("{\"type\": \"sphere\", \"radius\": 0.1}");
  const eval::Program big = compileJson("{\"type\": \"sphere\", \"radius\": 1.0}");
  const auto r = query::shapeCast(tiny, big, {{Vec3(0.05, 0, 0), Vec3(5, 0, 0)}, {Vec3(3, 0, 0), Vec3(8, 0, 0)}});
  ASSERT_EQ(r[0].status, query::Status::Hit);
  EXPECT_EQ(r[0].time, 0.0);
  EXPECT_EQ(r[1].status, query::Status::Miss);
}

// Rotations: a ball on an arm of length 1 swinging about y (right-handed, as the rotate node:
// x turns towards -z) meets a ball at (0, 0, -1) when 2 - 2 sin(theta) = (0.2 + 0.3)^2.
TEST(QueryShapeCast, RotatingArmClosedForm) {
  const eval::Program arm =
      compileJson("{\"type\": \"translate\", \"offset\": [1, 0, 0], \"child\": {\"type\": \"sphere\", \"radius\": 0.2}}");
  const eval::Program target =
      compileJson("{\"type\": \"translate\", \"offset\": [0, 0, -1], \"child\": {\"type\": \"sphere\", \"radius\": 0.3}}");
  query::ShapeCastPath spin{Vec3(0.0), Vec3(0.0), Vec3(0, 2, 0), 180.0};
  query::ShapeCastPath backwards{Vec3(0.0), Vec3(0.0), Vec3(0, 1, 0), -90.0};  // turns towards +z: clear
  query::ShapeCastOptions o;
  o.timeTolerance = 3e-6;
  const auto r = query::shapeCast(target, arm, {spin, backwards}, o);
  const double t = std::asin(1.0 - 0.25 / 2.0) / M_PI;
  ASSERT_EQ(r[0].status, query::Status::Hit);
  EXPECT_LE(r[0].time, t + 1e-12);
  EXPECT_NEAR(r[0].time, t, 1e-5);
  EXPECT_EQ(r[1].status, query::Status::Miss);
}

// A bar (the box) turning 90 degrees about z sweeps into a small ball at (0, 0.45, 0): in the
// bar's frame the ball's centre is at 0.45 (sin theta, cos theta, 0); contact when the closed-form
// box distance there reaches the ball's radius.
TEST(QueryShapeCast, TurningBarClosedForm) {
  const eval::Program bar = compileJson("{\"type\": \"box\", \"half_extents\": [0.5, 0.1, 0.1]}");
  const eval::Program ball =
      compileJson("{\"type\": \"translate\", \"offset\": [0, 0.45, 0], \"child\": {\"type\": \"sphere\", \"radius\": 0.05}}");
  auto gap = [](double t) {
    const double th = t * M_PI / 2;
    const Vec3 p(0.45 * std::sin(th), 0.45 * std::cos(th), 0.0), h(0.5, 0.1, 0.1);
    const Vec3 q = glm::abs(p) - h;
    return glm::length(glm::max(q, Vec3(0.0))) + std::min(std::max({q.x, q.y, q.z}), 0.0) - 0.05;
  };
  double lo = 0, hi = 0;
  for (int k = 1; k <= 100000; ++k)
    if (gap(k * 1e-5) <= 0) {
      lo = (k - 1) * 1e-5, hi = k * 1e-5;
      break;
    }
  ASSERT_GT(hi, 0.0);
  for (int it = 0; it < 100; ++it) (gap(0.5 * (lo + hi)) > 0 ? lo : hi) = 0.5 * (lo + hi);
  query::ShapeCastOptions o;
  o.timeTolerance = 3e-6;
  const auto r = query::shapeCast(ball, bar, {{Vec3(0.0), Vec3(0.0), Vec3(0, 0, 1), 90.0}}, o);
  ASSERT_EQ(r[0].status, query::Status::Hit);
  EXPECT_LE(r[0].time, hi + 1e-12);
  EXPECT_NEAR(r[0].time, hi, 1e-5);
}

TEST(QueryShapeCast, NeedsFiniteBounds) {
  const eval::Program plane = compileJson("{\"type\": \"plane\", \"normal\": [0, 1, 0], \"offset\": 0}");
  EXPECT_THROW(query::shapeCast(sphereProgram(), plane, {{Vec3(0.0), Vec3(1.0)}}), Error);
}

// --- determinism -------------------------------------------------------------------------

template <class T> bool sameBytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

TEST(QueryDeterminism, SameResultsForAnyThreadCount) {
  const eval::Program p = eval::compile(loadScene(std::string(SDFKIT_SOURCE_DIR) + "/data/scenes/showcase.json"));
  const auto rays = randomRays(2000, 9, 0.8, 5.0);
  const auto pts = randomPoints(500, 10);
  const auto sweeps = randomSweeps(500, 11, 0.8);
  std::vector<query::RayHit> r1, r2;
  std::vector<query::ClosestResult> c1, c2;
  std::vector<query::SweepHit> s1, s2;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    r1 = query::raycast(p, rays);
    c1 = query::closestPoints(p, pts);
    s1 = query::sweepSpheres(p, sweeps);
  }
  r2 = query::raycast(p, rays);
  c2 = query::closestPoints(p, pts);
  s2 = query::sweepSpheres(p, sweeps);
  for (size_t i = 0; i < r1.size(); ++i) {
    EXPECT_EQ(r1[i].status, r2[i].status);
    EXPECT_EQ(r1[i].distance, r2[i].distance);
    EXPECT_EQ(r1[i].steps, r2[i].steps);
  }
  for (size_t i = 0; i < c1.size(); ++i) {
    EXPECT_EQ(c1[i].distance, c2[i].distance);
    EXPECT_EQ(c1[i].point, c2[i].point);
  }
  for (size_t i = 0; i < s1.size(); ++i) {
    EXPECT_EQ(s1[i].status, s2[i].status);
    EXPECT_EQ(s1[i].time, s2[i].time);
  }
  // Rays are marched together in blocks (one batch evaluation per step): one ray alone gives
  // the same bits as in a block.
  for (size_t i = 0; i < 300; ++i) {
    const auto alone = query::raycast(p, {rays[i]});
    EXPECT_EQ(alone[0].status, r2[i].status) << i;
    EXPECT_EQ(alone[0].distance, r2[i].distance) << i;
    EXPECT_EQ(alone[0].steps, r2[i].steps) << i;
    EXPECT_EQ(alone[0].normal, r2[i].normal) << i;
    const auto one = query::sweepSpheres(p, {sweeps[i]});
    EXPECT_EQ(one[0].time, s2[i].time) << i;
  }
}

}  // namespace

// --- random scene trees ---------------------------------------------------------------------

// Random scene trees (tests/common/random_scenes.h): the compiled program's Lipschitz bound holds
// between random pairs of points, and a ray cast never reports a hit later than the first point
// of the ray that dense sampling finds inside, nor a miss of a ray that sampling finds entering;
// a hit lies on the ray and on the surface. Trees without the Mandelbulb: its estimator
// overshoots near its surface (this test found it; docs/scene-format.md). 4,000 such trees (closest points included) found
// nothing before this test was written; it keeps 80. (The points come from the standard
// library's distributions: the same on one platform, not necessarily across them.)
TEST(RandomTrees, LipschitzBoundHoldsAndRayCastsFindTheFirstEntry) {
  test::RandomScenes scenes(17, /*fractals=*/false);  // the Mandelbulb's L is empirical (scene-format.md)
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0), logStep(-4.0, -0.5);
  std::normal_distribution<double> g(0.0, 1.0);
  auto direction = [&] {
    const double x = g(rng), y = g(rng), z = g(rng);  // one declaration: initialised in order
    return glm::normalize(Vec3(x, y, z));
  };
  int compiled = 0;
  size_t pairs = 0, rays = 0, hits = 0;
  for (int i = 0; i < 80; ++i) {
    const std::string json = scenes.next();
    sdf::Scene scene;
    std::optional<eval::Program> compiledProgram;
    try {
      scene = parseScene(json, "random.json");
      compiledProgram.emplace(eval::compile(scene));
    } catch (const Error&) {
      continue;  // rejected by the reader or the compiler (e.g. a repetition cell smaller than its child)
    }
    const eval::Program& p = *compiledProgram;
    const Aabb box = scene.bounds ? *scene.bounds : p.bounds();
    if (box.empty() || !box.finite()) continue;  // no interior anywhere
    ++compiled;
    const double L = p.lipschitz();
    auto ws = p.workspace();
    auto inBox = [&] {
      const double x = unit(rng), y = unit(rng), z = unit(rng);
      return box.min + Vec3(x, y, z) * (box.max - box.min);
    };
    // Lipschitz: 4,000 pairs at distances from 1e-4 to 0.3.
    std::vector<double> x(8000), y(8000), z(8000), f(8000);
    for (size_t k = 0; k < 4000; ++k) {
      const Vec3 a = inBox();
      const Vec3 dir = direction();
      const double h = std::pow(10.0, logStep(rng));
      const Vec3 b = a + dir * h;
      x[2 * k] = a.x, y[2 * k] = a.y, z[2 * k] = a.z, x[2 * k + 1] = b.x, y[2 * k + 1] = b.y, z[2 * k + 1] = b.z;
    }
    p.eval(x.data(), y.data(), z.data(), x.size(), f.data(), ws);
    for (size_t k = 0; k < 4000; ++k) {
      const Vec3 a(x[2 * k], y[2 * k], z[2 * k]), b(x[2 * k + 1], y[2 * k + 1], z[2 * k + 1]);
      const double d = glm::length(a - b);
      ASSERT_LE(std::abs(f[2 * k] - f[2 * k + 1]), L * d * (1 + 1e-9) + 1e-12)
          << "between (" << a.x << ", " << a.y << ", " << a.z << ") and (" << b.x << ", " << b.y << ", " << b.z
          << "), L " << L << ": " << json;
      ++pairs;
    }
    // Ray casts from a sphere around the box through random points of it, against 3,000 samples.
    const Vec3 c = box.center();
    const double R = 0.5 * glm::length(box.max - box.min);
    std::vector<query::QueryRay> qs(60);
    for (auto& q : qs) {
      q.origin = c + direction() * (1.5 * R);
      const Vec3 target = inBox();
      q.direction = glm::normalize(target - q.origin);
      q.maxDistance = 3 * R;
    }
    const std::vector<query::RayHit> hs = query::raycast(p, qs);
    const size_t n = 3000;
    std::vector<double> sx(n), sy(n), sz(n), sf(n);
    for (size_t r = 0; r < qs.size(); ++r) {
      const query::QueryRay& q = qs[r];
      std::ostringstream ray;
      ray.precision(17);
      ray << "ray from (" << q.origin.x << ", " << q.origin.y << ", " << q.origin.z << ") along (" << q.direction.x
          << ", " << q.direction.y << ", " << q.direction.z << "): " << json;
      for (size_t k = 0; k < n; ++k) {
        const Vec3 pt = q.origin + q.direction * (q.maxDistance * double(k) / double(n - 1));
        sx[k] = pt.x, sy[k] = pt.y, sz[k] = pt.z;
      }
      p.eval(sx.data(), sy.data(), sz.data(), n, sf.data(), ws);
      double first = INFINITY;
      for (size_t k = 0; k < n; ++k)
        if (sf[k] < 0) {
          first = q.maxDistance * double(k) / double(n - 1);
          break;
        }
      ++rays;
      const query::RayHit& h = hs[r];
      if (sf[0] < 0) {
        EXPECT_TRUE(h.inside && h.status == query::Status::Hit && h.distance == 0.0) << ray.str();
      }
      if (sf[0] > 1e-6) {
        EXPECT_FALSE(h.inside) << ray.str();
      }
      if (h.status == query::Status::Miss) {
        ASSERT_EQ(first, INFINITY) << "reported a miss, but enters at " << first << ": " << ray.str();
      } else {  // a hit, or unknown: proven clear up to distance
        ASSERT_LE(h.distance, first + 1e-9) << ray.str();
      }
      if (h.status == query::Status::Hit) {
        ++hits;
        EXPECT_LT(glm::length(h.point - (q.origin + h.distance * q.direction)), 1e-9 * (1 + h.distance)) << ray.str();
        double fx = h.point.x, fy = h.point.y, fz = h.point.z, fp = 0;
        p.eval(&fx, &fy, &fz, 1, &fp, ws);
        EXPECT_LE(fp / L, 1e-8) << "the hit point is off the surface: " << ray.str();
      }
    }
  }
  std::printf("[ random   ] %d trees compiled of 80, %zu Lipschitz pairs, %zu rays (%zu hits)\n", compiled, pairs, rays, hits);
  EXPECT_GE(compiled, 60);
  EXPECT_GT(hits, rays / 4);
  EXPECT_LT(hits, rays);
}
