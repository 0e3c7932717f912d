// Custom nodes (sdf/custom.h): functions given by code mesh, sample, render and evaluate like
// catalogue nodes, are called in wide batches, and report their errors unchanged.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <random>

#include "core/error.h"
#include "mesh_expect.h"
#include "pipeline/pipeline.h"
#include "pipeline/render_job.h"
#include "sdf/builder.h"
#include "test_util.h"

using namespace sdfkit;

namespace {

constexpr double kPi = 3.14159265358979323846;

/// A sphere of radius r as code; counts its calls and the largest batch.
struct CountingSphere final : sdf::CustomFunction {
  explicit CountingSphere(double r) : r(r) {}
  double r;
  mutable std::atomic<uint64_t> calls{0}, points{0}, largest{0};
  void evaluate(const double* x, const double* y, const double* z, size_t n, double* out) const override {
    calls++;
    points += n;
    uint64_t seen = largest.load();
    while (n > seen && !largest.compare_exchange_weak(seen, n)) {
    }
    for (size_t i = 0; i < n; ++i) out[i] = std::sqrt(x[i] * x[i] + y[i] * y[i] + z[i] * z[i]) - r;
  }
};

/// Fails on its `after`-th call (from whichever thread makes it).
struct FailsLater final : sdf::CustomFunction {
  explicit FailsLater(uint64_t after) : after(after) {}
  uint64_t after;
  mutable std::atomic<uint64_t> calls{0};
  void evaluate(const double* x, const double* y, const double* z, size_t n, double* out) const override {
    if (++calls >= after) throw Error(ErrorKind::InvalidInput, "my function: failed on call " + std::to_string(after));
    for (size_t i = 0; i < n; ++i) out[i] = std::sqrt(x[i] * x[i] + y[i] * y[i] + z[i] * z[i]) - 0.8;
  }
};

struct Throwing final : sdf::CustomFunction {
  void evaluate(const double*, const double*, const double*, size_t, double*) const override {
    throw Error(ErrorKind::InvalidInput, "my function: out of coffee");
  }
};

std::vector<Vec3> randomPoints(size_t n, double extent, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-extent, extent);
  std::vector<Vec3> p(n);
  for (Vec3& q : p) q = Vec3(u(rng), u(rng), u(rng));
  return p;
}

}  // namespace

TEST(Custom, EvaluatesLikeTheCatalogueNodeThroughTransformsAndBooleans) {
  auto fn = std::make_shared<CountingSphere>(0.5);
  using namespace sdf;
  Scene custom = makeScene((sdf::custom(fn, Aabb{Vec3(-0.5), Vec3(0.5)}, 1.0, "ball").translate({0.3, 0, 0}) | box(Vec3(0.3)))
                               .rotate({0, 1, 0}, 30));
  Scene catalogue = makeScene((sphere(0.5).translate({0.3, 0, 0}) | box(Vec3(0.3))).rotate({0, 1, 0}, 30));
  const eval::Program a = eval::compile(custom), b = eval::compile(catalogue);
  const std::vector<Vec3> pts = randomPoints(40000, 1.2, 7);
  std::vector<double> x(pts.size()), y(pts.size()), z(pts.size()), da(pts.size()), db(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) x[i] = pts[i].x, y[i] = pts[i].y, z[i] = pts[i].z;
  eval::Workspace ws = a.workspace();
  fn->calls = 0;
  a.eval(x.data(), y.data(), z.data(), pts.size(), da.data(), ws);
  b.eval(x.data(), y.data(), z.data(), pts.size(), db.data(), ws);
  for (size_t i = 0; i < pts.size(); ++i) ASSERT_NEAR(da[i], db[i], 1e-12) << i;
  // wide batches: 40,000 points in ceil(40000 / 16384) = 3 calls, not 157 of 256
  EXPECT_EQ(fn->calls.load(), 3u);
  EXPECT_EQ(fn->largest.load(), eval::Program::kWideBatch);
  // float path: the function runs in double, the result is rounded once
  std::vector<float> xf(x.begin(), x.end()), yf(y.begin(), y.end()), zf(z.begin(), z.end()), df(pts.size());
  a.eval(xf.data(), yf.data(), zf.data(), pts.size(), df.data(), ws);
  for (size_t i = 0; i < pts.size(); ++i) ASSERT_NEAR(df[i], db[i], 2e-6) << i;
  // gradients: central differences in the function's frame, chained through the rotation
  std::vector<Vec3> ga(pts.size()), gb(pts.size());
  std::vector<double> dd(pts.size());
  a.analyticGradients(pts.data(), pts.size(), dd.data(), ga.data(), ws);
  b.analyticGradients(pts.data(), pts.size(), dd.data(), gb.data(), ws);
  for (size_t i = 0; i < pts.size(); ++i) ASSERT_LT(glm::length(ga[i] - gb[i]), 1e-6) << i;
  // the declared box, moved by the transforms, joins the box's bounds; the program is a bound
  EXPECT_FALSE(a.exact());
  EXPECT_TRUE(a.hasCustom());
  EXPECT_NEAR(a.bounds().max.y, 0.5, 1e-12);
  EXPECT_EQ(a.lipschitz(), 1.0);
}

TEST(Custom, DeclaredLipschitzBoundIsTheProgramsAndTooSmallBoxesAreRefused) {
  auto fn = std::make_shared<CountingSphere>(0.5);
  Scene s = sdf::makeScene(sdf::custom(fn, Aabb{Vec3(-1), Vec3(1)}, 2.5, "f"));
  EXPECT_EQ(eval::compile(s).lipschitz(), 2.5);
  try {
    sdf::makeScene(sdf::custom(fn, Aabb{Vec3(1), Vec3(-1)}, 1.0, "f"), sdf::SceneOptions{});
    ADD_FAILURE() << "an empty box was accepted";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "builder: /sdf/max: expected a box: every component of \"max\" larger than that of \"min\"");
  }
}

TEST(Custom, SceneFilesWithoutTheFunctionAreRefusedByName) {
  const std::string text = R"({"sdf": {"type": "custom", "function": "python:1:f"}})";
  try {
    parseScene(text, "f.json");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::InvalidInput);
    EXPECT_STREQ(e.what(),
                 "f.json: /sdf/function: custom function \"python:1:f\" is not available: custom nodes hold code "
                 "(Python's sdfkit.custom) and can only be evaluated by the program that defined them");
  }
  try {
    sdf::parseScene(text, "f.json", [](const std::string&) { return nullptr; });
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "f.json: /sdf/function: unknown custom function \"python:1:f\"");
  }
  try {
    parseScene(R"({"sdf": {"type": "custom"}})", "g.json");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "g.json: /sdf: missing member \"function\" (the name of a custom function)");
  }
}

TEST(Custom, SamplesInWideBatchesAndMeshesClosedToTheSphereVolume) {
  auto fn = std::make_shared<CountingSphere>(0.8);
  const Scene scene = sdf::makeScene(sdf::custom(fn, Aabb{Vec3(-0.8), Vec3(0.8)}, 1.0, "ball"));
  const double exact = 4.0 / 3.0 * kPi * 0.8 * 0.8 * 0.8;
  // the sampler batches 64 leaves per call: a few hundred points per call at least (per leaf it
  // would be 8, 64 and 512)
  SampleOptions so;
  so.resolution = 128;
  const Sampled sampled = sample(scene, so);
  EXPECT_GT(sampled.report.stats.activeVoxels, 100000u);
  EXPECT_GT(fn->points.load() / fn->calls.load(), 2000u) << fn->calls.load() << " calls, " << fn->points.load() << " points";
  for (MeshMethod method : {MeshMethod::DualContouring, MeshMethod::MarchingCubes, MeshMethod::Vdb}) {
    SCOPED_TRACE(methodName(method));
    MeshOptions o;
    o.method = method;
    o.resolution = 96;
    o.topology = true;
    MeshResult r = meshScene(scene, o);
    sdfkit::test::expectClosedManifoldOutward(r.mesh, methodName(method));
    EXPECT_NEAR(r.report.topology->signedVolume, exact, 0.01 * exact);
  }
}

TEST(Custom, AnErrorInTheFunctionStopsTheJobWithItsMessage) {
  // (Failing on the first call; AnErrorInAWorkerThreadMidJob... fails halfway through a job.)
  const Scene scene = sdf::makeScene(sdf::custom(std::make_shared<Throwing>(), Aabb{Vec3(-1), Vec3(1)}, 1.0, "t"));
  MeshOptions o;
  o.resolution = 32;
  try {
    meshScene(scene, o);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "my function: out of coffee");
  }
}

TEST(Custom, RendersLikeTheCatalogueSphere) {
  auto fn = std::make_shared<CountingSphere>(0.8);
  const Scene custom = sdf::makeScene(sdf::custom(fn, Aabb{Vec3(-0.8), Vec3(0.8)}, 1.0, "ball"));
  const Scene catalogue = sdf::makeScene(sdf::sphere(0.8));
  RenderSettings s;
  s.options.width = 64;
  s.options.height = 48;
  RenderReport ra, rb;
  const render::RenderResult a = renderScene(custom, s, &ra), b = renderScene(catalogue, s, &rb);
  ASSERT_EQ(a.image.rgba.size(), b.image.rgba.size());
  // footprint normals of the custom function (central differences in double) against the
  // sphere's analytic ones: the same picture up to shading rounding
  size_t far = 0;
  for (size_t i = 0; i < a.image.rgba.size(); ++i) far += std::abs(int(a.image.rgba[i]) - int(b.image.rgba[i])) > 8 ? 1 : 0;
  EXPECT_GT(fn->calls.load(), 0u);
  EXPECT_LE(far, a.image.rgba.size() / 200) << "channels differing by more than 8/255";
}

TEST(Custom, AnErrorInAWorkerThreadMidJobReachesTheCallerUnchanged) {
  for (MeshMethod method : {MeshMethod::DualContouring, MeshMethod::MarchingCubes, MeshMethod::Vdb}) {
    SCOPED_TRACE(methodName(method));
    auto fn = std::make_shared<FailsLater>(40);
    const Scene scene = sdf::makeScene(sdf::custom(fn, Aabb{Vec3(-0.8), Vec3(0.8)}, 1.0, "late"));
    MeshOptions o;
    o.method = method;
    o.resolution = 128;
    o.threads = 2;
    try {
      meshScene(scene, o);
      ADD_FAILURE() << "no error";
    } catch (const Error& e) {
      EXPECT_STREQ(e.what(), "my function: failed on call 40");
    }
  }
}

TEST(Custom, TwoFunctionsAndOneUsedTwiceEvaluateAsTheirCatalogueNodes) {
  using namespace sdf;
  auto a = std::make_shared<CountingSphere>(0.5), b = std::make_shared<CountingSphere>(0.3);
  Shape ca = custom(a, Aabb{Vec3(-0.5), Vec3(0.5)}, 1.0, "a"), cb = custom(b, Aabb{Vec3(-0.3), Vec3(0.3)}, 1.0, "b");
  Scene withCustom = makeScene(smoothUnion(ca.translate({0.4, 0, 0}), cb, 0.1) | ca.translate({-0.6, 0, 0}));
  Scene catalogue = makeScene(smoothUnion(sphere(0.5).translate({0.4, 0, 0}), sphere(0.3), 0.1) |
                              sphere(0.5).translate({-0.6, 0, 0}));
  const eval::Program p = eval::compile(withCustom), q = eval::compile(catalogue);
  EXPECT_EQ(p.customFunctions().size(), 2u);  // one entry per function, however often it is used
  for (const Vec3& x : randomPoints(2000, 1.5, 3)) ASSERT_NEAR(p.distance(x), q.distance(x), 1e-12);
  // and a name given to two different functions is refused
  try {
    makeScene(custom(a, Aabb{Vec3(-1), Vec3(1)}, 1.0, "f") | custom(b, Aabb{Vec3(-1), Vec3(1)}, 1.0, "f"));
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "builder: two custom functions are named \"f\" (give each its own name)");
  }
}

TEST(Custom, GroupedLeavesHoldTheValuesOfTheFunctionAtEveryVoxel) {
  // The sampler evaluates custom programs 64 leaves at a time (evaluateLeafGroup): every voxel
  // near the surface holds the float value of the program at its centre, as per-leaf sampling
  // gives it.
  auto fn = std::make_shared<CountingSphere>(0.8);
  sdf::SceneOptions big;
  big.bounds = Aabb{Vec3(-1.5), Vec3(1.5)};
  const Scene scene = sdf::makeScene(sdf::custom(fn, Aabb{Vec3(-0.8), Vec3(0.8)}, 1.0, "ball"), big);
  const eval::Program program = eval::compile(scene);
  SampleOptions so;
  so.voxelSize = 0.025;
  const Sampled s = sample(scene, program, so);
  const double h = s.levelSet.voxelSize();
  eval::Workspace ws = program.workspace();
  size_t compared = 0;
  for (int i = -40; i <= 40; ++i)
    for (int j = -40; j <= 40; ++j)
      for (int k = -40; k <= 40; ++k) {
        const Vec3 p(i * h, j * h, k * h);
        if (std::abs(glm::length(p) - 0.8) > 1.5 * h) continue;
        const float x = float(p.x), y = float(p.y), z = float(p.z);
        float d = 0;
        program.eval(&x, &y, &z, 1, &d, ws);
        ASSERT_NEAR(s.levelSet.sampleWS(p), d, 1e-6) << i << " " << j << " " << k;
        ++compared;
      }
  EXPECT_GT(compared, 10000u);
}
