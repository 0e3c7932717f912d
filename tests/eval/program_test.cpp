#include <gtest/gtest.h>

#include <random>

#include "eval/program.h"
#include "sdf/scene.h"
#include "test_util.h"

using namespace sdfkit;

static eval::Program prog(const std::string& json) { return eval::compile(sdf::parseScene(json, "t.json")); }

static std::vector<Vec3> randomPoints(size_t n, double extent, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-extent, extent);
  std::vector<Vec3> pts(n);
  for (auto& p : pts) p = Vec3(u(rng), u(rng), u(rng));
  return pts;
}

static double exactBox(const Vec3& p, const Vec3& b) {
  Vec3 q = glm::abs(p) - b;
  return glm::length(glm::max(q, Vec3(0.0))) + std::min(std::max(q.x, std::max(q.y, q.z)), 0.0);
}

TEST(Primitives, SphereAndBoxMatchClosedForms) {
  auto s = prog(R"({"type": "sphere", "radius": 0.7})");
  auto b = prog(R"({"type": "box", "half_extents": [0.3, 0.5, 0.9]})");
  for (const Vec3& p : randomPoints(2000, 2.0, 1)) {
    EXPECT_NEAR(s.distance(p), glm::length(p) - 0.7, 1e-12);
    EXPECT_NEAR(b.distance(p), exactBox(p, Vec3(0.3, 0.5, 0.9)), 1e-12);
  }
}

TEST(Primitives, TorusCapsuleCylinderPlaneRoundBox) {
  auto t = prog(R"({"type": "torus", "major_radius": 1, "minor_radius": 0.25})");
  EXPECT_NEAR(t.distance(Vec3(1, 0, 0)), -0.25, 1e-12);
  EXPECT_NEAR(t.distance(Vec3(0, 0, 0)), 0.75, 1e-12);
  EXPECT_NEAR(t.distance(Vec3(0, 0, 1.5)), 0.25, 1e-12);  // xz plane
  auto c = prog(R"({"type": "capsule", "a": [0, 0, 0], "b": [2, 0, 0], "radius": 0.5})");
  EXPECT_NEAR(c.distance(Vec3(1, 1, 0)), 0.5, 1e-12);
  EXPECT_NEAR(c.distance(Vec3(3, 0, 0)), 0.5, 1e-12);
  auto cy = prog(R"({"type": "cylinder", "radius": 0.5, "half_height": 1})");
  EXPECT_NEAR(cy.distance(Vec3(0, 2, 0)), 1.0, 1e-12);
  EXPECT_NEAR(cy.distance(Vec3(1, 0, 0)), 0.5, 1e-12);
  EXPECT_NEAR(cy.distance(Vec3(1.5, 2, 0)), std::sqrt(2.0), 1e-12);
  auto pl = prog(R"({"type": "plane", "normal": [0, 1, 0], "offset": 0.5})");
  EXPECT_NEAR(pl.distance(Vec3(3, 1, -2)), 1.5, 1e-12);
  auto rb = prog(R"({"type": "round_box", "half_extents": [1, 1, 1], "radius": 0.2})");
  EXPECT_NEAR(rb.distance(Vec3(2, 0, 0)), 1.0, 1e-12);
  EXPECT_NEAR(rb.distance(Vec3(2, 2, 2)), std::sqrt(3.0) * 1.2 - 0.2, 1e-12);
}

TEST(Transforms, TranslateMovesTheChild) {
  auto p = prog(R"({"type": "translate", "offset": [1, 2, 3], "child": {"type": "sphere", "radius": 0.5}})");
  EXPECT_NEAR(p.distance(Vec3(1, 2, 3)), -0.5, 1e-12);
  EXPECT_NEAR(p.bounds().min.x, 0.5, 1e-12);
  EXPECT_NEAR(p.bounds().max.z, 3.5, 1e-12);
}

TEST(Transforms, RotateIsRightHanded) {
  // A box long in x, rotated +90 degrees about z, becomes long in y.
  auto p = prog(R"({"type": "rotate", "axis": [0, 0, 1], "degrees": 90, "child": {"type": "box", "half_extents": [2, 0.1, 0.1]}})");
  EXPECT_LT(p.distance(Vec3(0, 1.9, 0)), 0.0);
  EXPECT_GT(p.distance(Vec3(1.9, 0, 0)), 1.0);
  EXPECT_NEAR(p.bounds().max.y, 2.0, 1e-9);
  // +90 about z maps +x to +y: a sphere at +x lands at +y.
  auto q = prog(R"({"type": "rotate", "axis": [0, 0, 1], "degrees": 90, "child": {"type": "translate", "offset": [1, 0, 0], "child": {"type": "sphere", "radius": 0.1}}})");
  EXPECT_NEAR(q.distance(Vec3(0, 1, 0)), -0.1, 1e-9);
}

TEST(Transforms, UniformScaleScalesDistanceBack) {
  auto p = prog(R"({"type": "scale", "factor": 2, "child": {"type": "sphere", "radius": 1}})");
  EXPECT_NEAR(p.distance(Vec3(3, 0, 0)), 1.0, 1e-12);
  EXPECT_NEAR(p.distance(Vec3(0, 0, 0)), -2.0, 1e-12);
  EXPECT_NEAR(p.bounds().max.x, 2.0, 1e-12);
}

TEST(Transforms, NestedChainsFoldToOneAffine) {
  auto p = prog(R"({"type": "translate", "offset": [1, 0, 0], "child": {"type": "rotate", "axis": [0, 1, 0], "degrees": 90,
      "child": {"type": "scale", "factor": 0.5, "child": {"type": "translate", "offset": [0, 0, 2], "child": {"type": "sphere", "radius": 1}}}}})");
  // sphere of radius 0.5 at scale*(0,0,2) = (0,0,1), rotated +90 about y -> (1,0,0), then +1 in x -> (2,0,0)
  EXPECT_NEAR(p.distance(Vec3(2, 0, 0)), -0.5, 1e-12);
  EXPECT_NEAR(p.distance(Vec3(3, 0, 0)), 0.5, 1e-12);
  size_t affines = 0;
  for (const auto& in : p.code()) affines += in.op == eval::Op::Affine || in.op == eval::Op::Translate;
  EXPECT_EQ(affines, 1u);
}

TEST(Transforms, PureTranslationsCompileToTranslate) {
  auto p = prog(R"({"type": "translate", "offset": [1, 2, 3], "child": {"type": "translate", "offset": [0, 0, -1], "child": {"type": "sphere", "radius": 1}}})");
  ASSERT_GE(p.code().size(), 2u);
  EXPECT_EQ(p.code()[0].op, eval::Op::Translate);
  EXPECT_NEAR(p.distance(Vec3(1, 2, 2)), -1.0, 1e-12);
  EXPECT_NEAR(p.distance(Vec3(1, 2, 4)), 1.0, 1e-12);
  EXPECT_NEAR(p.analyticGradient(Vec3(1, 2, 4)).z, 1.0, 1e-12);
}

TEST(Transforms, MirrorReflectsThePositiveSide) {
  auto p = prog(R"({"type": "mirror", "axes": "x", "child": {"type": "translate", "offset": [1, 0, 0], "child": {"type": "sphere", "radius": 0.25}}})");
  EXPECT_NEAR(p.distance(Vec3(-1, 0, 0)), -0.25, 1e-12);
  EXPECT_NEAR(p.distance(Vec3(1, 0, 0)), -0.25, 1e-12);
  EXPECT_NEAR(p.bounds().min.x, -1.25, 1e-12);
}

static double smin(double a, double b, double k) {
  double h = std::clamp(0.5 + 0.5 * (b - a) / k, 0.0, 1.0);
  return b + (a - b) * h - k * h * (1 - h);
}

TEST(Combinators, CsgAndSmoothFollowTheNotes) {
  const char* kids = R"("children": [{"type": "sphere", "radius": 1}, {"type": "translate", "offset": [1.2, 0, 0], "child": {"type": "sphere", "radius": 0.8}},
                                      {"type": "translate", "offset": [0, 0.9, 0], "child": {"type": "sphere", "radius": 0.5}}])";
  auto u = prog(std::string(R"({"type": "union", )") + kids + "}");
  auto i = prog(std::string(R"({"type": "intersection", )") + kids + "}");
  auto d = prog(std::string(R"({"type": "difference", )") + kids + "}");
  auto su = prog(std::string(R"({"type": "smooth_union", "k": 0.3, )") + kids + "}");
  auto si = prog(std::string(R"({"type": "smooth_intersection", "k": 0.3, )") + kids + "}");
  auto sd = prog(std::string(R"({"type": "smooth_difference", "k": 0.3, )") + kids + "}");
  for (const Vec3& p : randomPoints(2000, 2.5, 7)) {
    double a = glm::length(p) - 1, b = glm::length(p - Vec3(1.2, 0, 0)) - 0.8, c = glm::length(p - Vec3(0, 0.9, 0)) - 0.5;
    EXPECT_NEAR(u.distance(p), std::min({a, b, c}), 1e-12);
    EXPECT_NEAR(i.distance(p), std::max({a, b, c}), 1e-12);
    EXPECT_NEAR(d.distance(p), std::max({a, -b, -c}), 1e-12);
    EXPECT_NEAR(su.distance(p), smin(smin(a, b, 0.3), c, 0.3), 1e-12);  // n-ary: left fold
    EXPECT_NEAR(si.distance(p), -smin(smin(-a, -b, 0.3), -c, 0.3), 1e-12);
    EXPECT_NEAR(sd.distance(p), -smin(-(-smin(-a, b, 0.3)), c, 0.3), 1e-12);
  }
}

TEST(Batch, FloatAndDoubleBatchesAgreeWithPointwise) {
  auto p = eval::compile(sdf::loadSceneFile(test::scenePath("showcase.json")));
  auto pts = randomPoints(1000, 2.5, 3);
  std::vector<float> xf, yf, zf, df(pts.size());
  std::vector<double> xd, yd, zd, dd(pts.size());
  for (auto& q : pts) {
    xf.push_back(float(q.x)); yf.push_back(float(q.y)); zf.push_back(float(q.z));
    xd.push_back(q.x); yd.push_back(q.y); zd.push_back(q.z);
  }
  auto ws = p.workspace();
  p.eval(xf.data(), yf.data(), zf.data(), pts.size(), df.data(), ws);
  p.eval(xd.data(), yd.data(), zd.data(), pts.size(), dd.data(), ws);
  for (size_t i = 0; i < pts.size(); ++i) {
    EXPECT_DOUBLE_EQ(dd[i], p.distance(pts[i]));
    EXPECT_NEAR(df[i], dd[i], 2e-6);
  }
}

TEST(Properties, LipschitzBoundHoldsOnExampleScenes) {
  for (const std::string& name : test::catalogueScenes()) {
    auto p = eval::compile(sdf::loadSceneFile(test::scenePath(name)));
    auto a = randomPoints(5000, 2.5, 11), b = randomPoints(5000, 2.5, 12);
    std::mt19937 rng(5);
    std::normal_distribution<double> g(0.0, 0.05);
    for (size_t i = 0; i < a.size(); ++i) {
      Vec3 q = i % 2 ? b[i] : a[i] + Vec3(g(rng), g(rng), g(rng));  // far and near pairs
      double lhs = std::abs(p.distance(a[i]) - p.distance(q));
      EXPECT_LE(lhs, p.lipschitz() * glm::length(a[i] - q) + 1e-12) << name;
    }
  }
}

TEST(Properties, NodeBoundsContainTheInterior) {
  for (const std::string& name : test::catalogueScenes()) {
    auto p = eval::compile(sdf::loadSceneFile(test::scenePath(name)));
    ASSERT_TRUE(p.bounds().finite()) << name;
    int inside = 0;
    // Points in the bounds grown by half their size on every side (and in [-3, 3]^3).
    const Aabb b = p.bounds();
    std::vector<Vec3> pts = randomPoints(10000, 3.0, 13);
    for (const Vec3& u : randomPoints(10000, 1.0, 14)) pts.push_back(b.center() + u * b.size());
    for (const Vec3& q : pts) {
      if (p.distance(q) <= 0) {
        ++inside;
        for (int k = 0; k < 3; ++k) {
          EXPECT_GE(q[k], p.bounds().min[k]) << name;
          EXPECT_LE(q[k], p.bounds().max[k]) << name;
        }
      }
    }
    EXPECT_GT(inside, 50) << name;
  }
}

TEST(Gradient, MatchesAnalyticNormal) {
  auto s = prog(R"({"type": "translate", "offset": [0.3, 0, 0], "child": {"type": "sphere", "radius": 1}})");
  for (const Vec3& p : randomPoints(200, 2.0, 17)) {
    Vec3 expected = glm::normalize(p - Vec3(0.3, 0, 0));
    Vec3 g = s.gradient(p);
    EXPECT_NEAR(glm::length(g - expected), 0.0, 1e-6);
  }
}

TEST(Materials, DominantMaterialTravelsWithDistance) {
  sdf::Scene scene = sdf::loadSceneFile(test::scenePath("materials.json"));
  auto p = eval::compile(scene);
  auto idx = [&](const std::string& n) {
    for (size_t i = 0; i < scene.materials.size(); ++i)
      if (scene.materials[i].name == n) return int(i);
    return -1;
  };
  EXPECT_EQ(p.material(Vec3(-1.1, 0.5, 0)), idx("red"));     // top of the red sphere
  EXPECT_EQ(p.material(Vec3(-0.4, 0.4, 0)), idx("green"));   // top of the green sphere
  EXPECT_EQ(p.material(Vec3(1.35, -0.2, 0)), idx("blue"));   // +x face of the box
  EXPECT_EQ(p.material(Vec3(0.9, 0.45, 0.45) - 0.35 * glm::normalize(Vec3(1, 1, 1))), idx("red"));  // the cut takes the cutter's material
}

TEST(Counting, EvaluationsAreCounted) {
  auto p = prog(R"({"type": "sphere"})");
  p.resetEvaluationCount();
  std::vector<double> x(1000, 0.0), d(1000);
  auto ws = p.workspace();
  p.eval(x.data(), x.data(), x.data(), x.size(), d.data(), ws);
  EXPECT_EQ(p.evaluationCount(), 1000u);
}

TEST(Materials, SmoothUnionBlendsParametersWithH) {
  sdf::Scene scene = sdf::loadSceneFile(test::scenePath("materials.json"));
  auto p = eval::compile(scene);
  // Far from the blend: pure colours.
  auto red = p.materialSample(Vec3(-1.6, 0, 0));
  EXPECT_NEAR(red.baseColor.x, 0.9, 1e-12);
  EXPECT_NEAR(red.baseColor.y, 0.15, 1e-12);
  // In the blend region: h from the two sphere distances, colour = mix(green, red, h).
  Vec3 q(-0.72, 0.3, 0.0);
  double a = glm::length(q - Vec3(-1.1, 0, 0)) - 0.5, b = glm::length(q - Vec3(-0.4, 0, 0)) - 0.4;
  double h = std::clamp(0.5 + 0.5 * (b - a) / 0.25, 0.0, 1.0);
  ASSERT_GT(h, 0.05);
  ASSERT_LT(h, 0.95);
  auto m = p.materialSample(q);
  EXPECT_NEAR(m.baseColor.x, 0.15 + (0.9 - 0.15) * h, 1e-9);
  EXPECT_NEAR(m.baseColor.y, 0.8 + (0.15 - 0.8) * h, 1e-9);
  EXPECT_EQ(m.dominant, h >= 0.5 ? 1 : 2);
}
