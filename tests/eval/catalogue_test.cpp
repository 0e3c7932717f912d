// The SDF catalogue, table-driven: every node of docs/scene-format.md gets every check.
//
// For each entry (a node JSON snippet, whether it is exact, its Lipschitz constant computed
// here independently of the compiler, points known inside / outside):
//  - exact() and lipschitz() report the declared class and constant;
//  - Lipschitz: |f(a) - f(b)| <= L |a - b| on random near and far pairs;
//  - never overshoots: the open ball of radius |f(p)| / L around p holds no point of the other
//    sign (dense random samples in the ball, plus samples along the gradient), also for centres
//    close to the surface (the Mandelbulb's estimator: a bounded rate, see the test);
//  - exact nodes: eikonal |grad f| = 1 almost everywhere, and the projection p - f(p) grad f(p)
//    lands on the surface (f = 0 within 1e-4 relative). With the empty ball of radius |f(p)|
//    this pins the true distance to |f(p)|: an independent check that needs no second formula;
//  - analytic (forward-mode) gradients match central differences away from kinks;
//  - sign at the listed interior and exterior points; no NaN anywhere (origin, axes, random);
//  - float and double paths agree; the material path tags the node's material;
//  - the AVX2 and generic batch kernels give bitwise the same float and double values.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "core/error.h"
#include "eval/dual.h"
#include "eval/noise.h"
#include "eval/program.h"
#include "sdf/scene.h"
#include "catalogue.h"

using namespace sdfkit;
using sdfkit::test::Entry;
using sdfkit::test::catalogue;
using sdfkit::test::O;

namespace {

std::vector<Vec3> randomPoints(size_t n, double extent, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-extent, extent);
  std::vector<Vec3> pts(n);
  for (auto& p : pts) p = Vec3(u(rng), u(rng), u(rng));
  return pts;
}

/// q lies on the other side of the surface from a point whose value is f (a probe that an empty
/// ball of radius |f| / L must not find).
bool otherSide(double f, double fq) { return (f > 0 && fq <= 0) || (f < 0 && fq >= 0); }

class Catalogue : public ::testing::TestWithParam<Entry> {};

TEST_P(Catalogue, DeclaredClassAndConstant) {
  const Entry& e = GetParam();
  auto p = eval::compile(sdfkit::test::parseEntry(e.json, e.name));
  EXPECT_EQ(p.exact(), e.exact);
  EXPECT_NEAR(p.lipschitz(), e.L, 1e-9 * e.L);
}

TEST_P(Catalogue, LipschitzOnRandomPairs) {
  const Entry& e = GetParam();
  auto p = eval::compile(sdfkit::test::parseEntry(e.json, e.name));
  auto a = randomPoints(6000, e.extent, 21), b = randomPoints(6000, e.extent, 22);
  for (size_t i = 0; i < 600; ++i) a[i] *= 30.0;  // far from the surface too
  std::mt19937 rng(23);
  std::normal_distribution<double> g(0.0, 0.03);
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    Vec3 q = i % 2 ? b[i] : a[i] + Vec3(g(rng), g(rng), g(rng));
    double dist = glm::length(a[i] - q);
    if (dist == 0) continue;
    worst = std::max(worst, std::abs(p.distance(a[i]) - p.distance(q)) / dist);
  }
  EXPECT_LE(worst, p.lipschitz() * (1 + 1e-9)) << "measured slope " << worst;
}

TEST_P(Catalogue, NeverOvershoots) {
  const Entry& e = GetParam();
  auto p = eval::compile(sdfkit::test::parseEntry(e.json, e.name));
  const double L = p.lipschitz();
  std::mt19937 rng(31);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int bad = 0;
  auto centres = randomPoints(300, e.extent, 32), far = randomPoints(60, 40 * e.extent, 33);
  centres.insert(centres.end(), far.begin(), far.end());
  for (const Vec3& c : centres) {
    double f = p.distance(c);
    double r = std::abs(f) / L * (1 - 1e-6);
    if (r < 1e-6 || (e.exteriorOnly && f < 0)) continue;
    Vec3 grad = p.analyticGradient(c);
    for (int s = 0; s < 96; ++s) {
      Vec3 dir;
      if (s < 8 && glm::length(grad) > 0) dir = -std::copysign(1.0, f) * glm::normalize(grad);
      else dir = glm::normalize(Vec3(g(rng), g(rng), g(rng)));
      double t = s < 8 ? r * (0.9 + 0.0125 * s) : r * std::cbrt(u(rng));
      double fq = p.distance(c + t * dir);
      if (otherSide(f, fq)) {
        if (++bad < 4) ADD_FAILURE() << e.name << ": f(" << c.x << "," << c.y << "," << c.z << ") = " << f
                                     << " but f = " << fq << " at distance " << t;
      }
    }
  }
  EXPECT_EQ(bad, 0);
}

// The same promise close to the surface, where a distance estimate is most likely to overshoot
// (NeverOvershoots' centres are mostly far from it): 1,500 centres with 0 < |f| < 0.05 extent,
// 24 random probes in each empty ball. The Mandelbulb's estimator is an empirical bound that does
// overshoot there (docs/scene-format.md: 494 of 512,000 probes at the defaults); its rate is held
// below 0.3 % so that a change that makes it worse is seen.
TEST_P(Catalogue, NeverOvershootsNearTheSurface) {
  const Entry& e = GetParam();
  auto p = eval::compile(sdfkit::test::parseEntry(e.json, e.name));
  const double L = p.lipschitz();
  std::mt19937 rng(61);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3> centres;
  for (unsigned seed = 62; centres.size() < 1500 && seed < 62 + 40; ++seed)
    for (const Vec3& c : randomPoints(20000, e.extent, seed)) {
      const double f = p.distance(c);
      if (std::abs(f) > 1e-6 * e.extent && std::abs(f) < 0.05 * e.extent && !(e.exteriorOnly && f < 0)) centres.push_back(c);
      if (centres.size() >= 1500) break;
    }
  ASSERT_GE(centres.size(), 200u) << e.name << ": too few points near the surface";
  size_t bad = 0, probes = 0;
  for (const Vec3& c : centres) {
    const double f = p.distance(c), r = std::abs(f) / L * (1 - 1e-6);
    for (int s = 0; s < 24; ++s) {
      const double x = g(rng), y = g(rng), z = g(rng);
      const double t = r * std::cbrt(u(rng));
      const double fq = p.distance(c + t * glm::normalize(Vec3(x, y, z)));
      ++probes;
      if (otherSide(f, fq)) ++bad;
    }
  }
  if (std::string(e.name) == "mandelbulb") {
    std::printf("[ estimate ] mandelbulb: %zu of %zu probes near the surface overshoot\n", bad, probes);
    EXPECT_LT(double(bad), 0.003 * double(probes));
  } else {
    EXPECT_EQ(bad, 0u) << e.name << ": " << bad << " of " << probes << " probes";
  }
}

TEST_P(Catalogue, ExactNodesAreTheDistance) {
  const Entry& e = GetParam();
  if (!e.exact) GTEST_SKIP() << "bound";
  auto p = eval::compile(sdfkit::test::parseEntry(e.json, e.name));
  int eikonal = 0, projected = 0, total = 0;
  for (const Vec3& c : randomPoints(2000, e.extent, 41)) {
    double f = p.distance(c);
    Vec3 g = p.analyticGradient(c);
    ++total;
    if (std::abs(glm::length(g) - 1.0) > 1e-6) continue;
    ++eikonal;
    Vec3 q = c - f * g;
    if (std::abs(p.distance(q)) <= 1e-4 * std::max(1.0, std::abs(f))) ++projected;
  }
  EXPECT_GE(eikonal, 0.95 * total) << "|grad f| = 1 almost everywhere";
  EXPECT_GE(projected, 0.97 * eikonal) << "p - f grad f lands on the surface";
}

TEST_P(Catalogue, AnalyticGradientMatchesCentralDifferences) {
  const Entry& e = GetParam();
  auto p = eval::compile(sdfkit::test::parseEntry(e.json, e.name));
  int compared = 0, total = 0;
  for (const Vec3& c : randomPoints(1000, e.extent, 51)) {
    ++total;
    Vec3 ga = p.analyticGradient(c);
    ASSERT_TRUE(std::isfinite(ga.x) && std::isfinite(ga.y) && std::isfinite(ga.z)) << e.name;
    Vec3 g1 = p.gradient(c, 1e-6), g2 = p.gradient(c, 2e-6);
    double scale = std::max(1.0, glm::length(g1));
    if (glm::length(g1 - g2) > 1e-5 * scale) continue;  // a kink within the stencil
    ++compared;
    EXPECT_LE(glm::length(ga - g1), e.gradTol * scale) << e.name << " at " << c.x << "," << c.y << "," << c.z;
  }
  EXPECT_GE(compared, e.minCompared * total);
}

TEST_P(Catalogue, SignAndNoNaN) {
  const Entry& e = GetParam();
  auto p = eval::compile(sdfkit::test::parseEntry(e.json, e.name));
  for (const Vec3& q : e.inside) EXPECT_LT(p.distance(q), 0.0) << e.name << " inside " << q.x << "," << q.y << "," << q.z;
  for (const Vec3& q : e.outside) EXPECT_GT(p.distance(q), 0.0) << e.name << " outside " << q.x << "," << q.y << "," << q.z;
  std::vector<Vec3> special{O, Vec3(1e-30, 0, 0), Vec3(0, 1, 0), Vec3(0, -1, 0), Vec3(1, 0, 0), Vec3(0, 0, 1), Vec3(1e6, -1e6, 3e5)};
  for (const Vec3& q : special) {
    EXPECT_FALSE(std::isnan(p.distance(q))) << e.name;
    Vec3 g = p.analyticGradient(q);
    EXPECT_FALSE(std::isnan(g.x) || std::isnan(g.y) || std::isnan(g.z)) << e.name;
  }
  // interior points are inside the node bounds
  for (const Vec3& q : e.inside)
    for (int k = 0; k < 3; ++k) {
      EXPECT_GE(q[k], p.bounds().min[k]);
      EXPECT_LE(q[k], p.bounds().max[k]);
    }
}

TEST_P(Catalogue, FloatDoubleAndMaterialPathsAgree) {
  const Entry& e = GetParam();
  sdf::Scene scene = sdfkit::test::parseEntry(R"({"materials": {"m": {"base_color": [0.2, 0.4, 0.6]}}, "sdf": )" +
                                                  e.json.substr(0, e.json.size() - 1) + R"(, "material": "m"}})",
                                              e.name);
  auto p = eval::compile(scene);
  auto pts = randomPoints(700, e.extent, 61);
  std::vector<float> xf, yf, zf, df(pts.size());
  std::vector<double> xd, yd, zd, dd(pts.size()), dm(pts.size());
  std::vector<int32_t> mat(pts.size());
  std::vector<eval::MaterialSample> ms(pts.size());
  for (auto& q : pts) {
    xf.push_back(float(q.x)); yf.push_back(float(q.y)); zf.push_back(float(q.z));
    xd.push_back(q.x); yd.push_back(q.y); zd.push_back(q.z);
  }
  auto ws = p.workspace();
  p.eval(xf.data(), yf.data(), zf.data(), pts.size(), df.data(), ws);
  p.eval(xd.data(), yd.data(), zd.data(), pts.size(), dd.data(), ws, mat.data());
  p.evalMaterials(xd.data(), yd.data(), zd.data(), pts.size(), dm.data(), ms.data(), ws);
  int far = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    EXPECT_DOUBLE_EQ(dd[i], p.distance(pts[i]));
    EXPECT_DOUBLE_EQ(dm[i], dd[i]);
    // float inputs are rounded: allow that rounding times L, and a little for fractals
    if (std::abs(df[i] - dd[i]) > 1e-4 * (1 + std::abs(dd[i])) * p.lipschitz()) ++far;
    EXPECT_EQ(mat[i], 1);
    EXPECT_NEAR(ms[i].baseColor.y, 0.4, 1e-12);
  }
  EXPECT_LE(far, int(pts.size() / 100)) << "float and double paths disagree";
}

INSTANTIATE_TEST_SUITE_P(Nodes, Catalogue, ::testing::ValuesIn(catalogue()),
                         [](const ::testing::TestParamInfo<Entry>& i) { return std::string(i.param.name); });

TEST(Noise, BoundsUsedByTheCompilerHold) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-40, 40);
  double maxV = 0, maxG = 0;
  for (int i = 0; i < 200000; ++i) {
    eval::Dual x(u(rng), 1, 0, 0), y(u(rng), 0, 1, 0), z(u(rng), 0, 0, 1);
    eval::Dual n = eval::noise::gradientNoise(x, y, z, i % 3);
    maxV = std::max(maxV, std::abs(n.v));
    maxG = std::max(maxG, std::sqrt(n.gx * n.gx + n.gy * n.gy + n.gz * n.gz));
  }
  EXPECT_LE(maxV, eval::noise::kNoiseMax);
  EXPECT_LE(maxG, eval::noise::kNoiseLipschitz);
  EXPECT_GT(maxG, 1.0);  // the noise is not trivially flat
}

TEST(Catalogue, RepeatRejectsChildrenLargerThanTheCell) {
  try {
    eval::compile(sdf::parseScene(R"({"type": "repeat", "spacing": [0.5, 1, 1], "child": {"type": "sphere", "radius": 0.3}})", "r.json"));
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("exceed the repetition cell"), std::string::npos) << e.what();
  }
}

TEST(Catalogue, ClosedFormSpotChecks) {
  auto prog = [](const std::string& j) { return eval::compile(sdf::parseScene(j, "t")); };
  // octahedron: the face distance is |x+y+z - s| / sqrt(3) near the face centre
  EXPECT_NEAR(prog(R"({"type": "octahedron", "radius": 1})").distance(Vec3(1, 1, 1)), 2 / std::sqrt(3.0), 1e-12);
  // xor of two overlapping spheres is hollow where they overlap
  auto x = prog(R"({"type": "xor", "children": [{"type": "sphere", "radius": 1}, {"type": "translate", "offset": [1, 0, 0], "child": {"type": "sphere", "radius": 1}}]})");
  EXPECT_GT(x.distance(Vec3(0.5, 0, 0)), 0.0);
  EXPECT_LT(x.distance(Vec3(-0.5, 0, 0)), 0.0);
  // exponential smin of equal operands lowers the field by exactly k
  auto e = prog(R"({"type": "smooth_union", "k": 0.2, "blend": "exponential", "children": [{"type": "sphere"}, {"type": "sphere"}]})");
  EXPECT_NEAR(e.distance(Vec3(2, 0, 0)), 1.0 - 0.2, 1e-12);
  // chamfer union of two planes at right angles cuts the corner at 45 degrees
  auto c = prog(R"({"type": "chamfer_union", "radius": 0.2, "children": [{"type": "plane", "normal": [1, 0, 0]}, {"type": "plane", "normal": [0, 1, 0]}]})");
  EXPECT_NEAR(c.distance(Vec3(0.3, 0.3, 0)), (0.6 - 0.2) * std::sqrt(0.5), 1e-12);
  // a revolved circle is a torus
  auto r = prog(R"({"type": "revolve", "offset": 1, "child": {"type": "circle", "radius": 0.25}})");
  EXPECT_NEAR(r.distance(Vec3(0, 0.3, 1.2)), std::sqrt(0.04 + 0.09) - 0.25, 1e-12);
}

}  // namespace

TEST_P(Catalogue, Avx2AndGenericKernelsAreBitwiseIdentical) {
  const Entry& e = GetParam();
  auto p = eval::compile(sdfkit::test::parseEntry(e.json, e.name));
  if (!eval::setKernelIsa(eval::KernelIsa::Avx2)) GTEST_SKIP() << "no AVX2 on this CPU";
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> u(-e.extent, e.extent);
  const size_t n = 2000;
  std::vector<float> xf(n), yf(n), zf(n), f[2];
  std::vector<double> xd(n), yd(n), zd(n), d[2];
  for (size_t i = 0; i < n; ++i) {
    xd[i] = u(rng); yd[i] = u(rng); zd[i] = u(rng);
    if (i % 16 == 0) xd[i] = yd[i] = zd[i] = 0.0;  // the origin and the axes: ties and zeros
    if (i % 16 == 1) yd[i] = zd[i] = 0.0;
    xf[i] = float(xd[i]); yf[i] = float(yd[i]); zf[i] = float(zd[i]);
  }
  auto ws = p.workspace();
  const eval::KernelIsa isas[2] = {eval::KernelIsa::Generic, eval::KernelIsa::Avx2};
  for (int v = 0; v < 2; ++v) {
    ASSERT_TRUE(eval::setKernelIsa(isas[v]));
    f[v].resize(n); d[v].resize(n);
    p.eval(xf.data(), yf.data(), zf.data(), n, f[v].data(), ws);
    p.eval(xd.data(), yd.data(), zd.data(), n, d[v].data(), ws);
  }
  eval::setKernelIsa(eval::KernelIsa::Auto);
  int badF = 0, badD = 0;
  for (size_t i = 0; i < n; ++i) {
    badF += std::memcmp(&f[0][i], &f[1][i], sizeof(float)) != 0;
    badD += std::memcmp(&d[0][i], &d[1][i], sizeof(double)) != 0;
  }
  EXPECT_EQ(badF, 0) << "float values differ between the AVX2 and generic kernels";
  EXPECT_EQ(badD, 0) << "double values differ between the AVX2 and generic kernels";
}
