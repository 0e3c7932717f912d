// Ray marching and level-set ray tracing: closed-form hits and normals, sky on a miss,
// scene vs sampled level set, tracer comparisons, determinism, camera parsing, PNGs.
#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <random>
#include <tbb/task_arena.h>

#include "core/error.h"
#include "eval/interval.h"
#include "eval/program.h"
#include "grid/level_set.h"
#include "random_scenes.h"
#include "render/camera.h"
#include "render/detail.h"
#include "render/image.h"
#include "render/tracer.h"
#include "sdf/scene.h"
#include "test_util.h"

using namespace sdfkit;
using render::TracerKind;

namespace {

eval::Program prog(const std::string& json) { return eval::compile(sdf::parseScene(json, "t.json")); }

/// Closed-form first hit of a ray with the sphere |p| = r, or -1.
double sphereHit(const Vec3& o, const Vec3& d, double r) {
  double b = glm::dot(o, d), c = glm::dot(o, o) - r * r, disc = b * b - c;
  if (disc < 0) return -1;
  return -b - std::sqrt(disc);
}

render::RayHit traceWith(TracerKind k, const eval::Program& p, const render::Ray& ray, const render::MarchOptions& mo) {
  auto ws = p.workspace();
  eval::LocalBounds lb(p);
  switch (k) {
    case TracerKind::Enhanced: return render::traceEnhanced(p, ray, mo, ws);
    case TracerKind::Segment: return render::traceSegment(p, ray, mo, ws, lb);
    default: return render::traceSphere(p, ray, mo, ws);
  }
}

grid::LevelSet sampleScene(const sdf::Scene& scene, const eval::Program& p, int resolution) {
  return grid::sample(p, grid::sampleOptionsFor(p, scene.bounds, std::nullopt, resolution));
}

double maskIoU(const render::Image& a, const render::Image& b) {
  size_t inter = 0, uni = 0;
  for (size_t i = 3; i < a.rgba.size(); i += 4) {
    bool x = a.rgba[i] >= 128, y = b.rgba[i] >= 128;
    inter += x && y;
    uni += x || y;
  }
  return uni ? double(inter) / double(uni) : 1.0;
}

render::RenderOptions maskOptions(const sdf::Scene& scene, TracerKind tracer, int size = 256) {
  render::RenderOptions o;
  o.width = o.height = size;
  o.camera = render::Camera::fromScene(*scene.camera);
  o.tracer = tracer;
  o.transparent = true;
  return o;
}

render::SceneFrame frameOf(const sdf::Scene& scene, const eval::Program& p) {
  render::SceneFrame f;
  f.bounds = scene.bounds ? *scene.bounds : p.bounds();
  return f;
}

}  // namespace

TEST(Tracers, SphereHitDistanceMatchesTheClosedForm) {
  const double r = 0.7;
  auto p = prog(R"({"type": "sphere", "radius": 0.7})");
  render::MarchOptions mo;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.5 * r, 0.5 * r);
  for (TracerKind k : {TracerKind::Sphere, TracerKind::Enhanced, TracerKind::Segment}) {
    for (int i = 0; i < 200; ++i) {
      Vec3 o(u(rng), u(rng), 3.0);
      render::Ray ray{o, Vec3(0, 0, -1), 0.0, 10.0, 1e-3};
      ASSERT_TRUE(render::clipRay(ray, p.bounds()));
      render::RayHit h = traceWith(k, p, ray, mo);
      double tStar = sphereHit(o, ray.direction, r);
      ASSERT_TRUE(h.hit) << render::tracerName(k);
      // stop when f < eps * footprint * t; |df/dt| >= cos(incidence) >= sqrt(1 - 2 * 0.5^2)
      double tol = mo.epsilon * ray.footprint * tStar / std::sqrt(0.5) + 1e-12;
      EXPECT_NEAR(h.t, tStar, tol) << render::tracerName(k);
      EXPECT_GE(h.steps, 1);
    }
  }
}

TEST(Tracers, LevelSetHitDistanceMatchesTheClosedForm) {
  sdf::Scene scene = sdf::parseScene(R"({"type": "sphere", "radius": 0.7})", "t.json");
  auto p = eval::compile(scene);
  grid::SampleOptions so;
  so.voxelSize = 0.01;
  so.boundsWS = p.bounds().expanded(0.1);
  grid::LevelSet ls = grid::sample(p, so);
  for (double x : {0.0, 0.1, -0.2, 0.3}) {
    Vec3 o(x, 0.05, 3.0);
    render::Ray ray{o, Vec3(0, 0, -1), 0.0, 10.0, 1e-3};
    render::RayHit h = render::traceLevelSet(ls, ray);
    ASSERT_TRUE(h.hit);
    EXPECT_NEAR(h.t, sphereHit(o, ray.direction, 0.7), 0.5 * so.voxelSize);
    EXPECT_GT(h.steps, 0);
  }
  render::Ray miss{Vec3(2, 2, 3), Vec3(0, 0, -1), 0.0, 10.0, 1e-3};
  EXPECT_FALSE(render::traceLevelSet(ls, miss).hit);
}

TEST(Tracers, NormalsMatchTheAnalyticNormal) {
  auto sphere = prog(R"({"type": "translate", "offset": [0.2, -0.1, 0.3], "child": {"type": "sphere", "radius": 0.7}})");
  auto ws = sphere.workspace();
  std::mt19937 rng(5);
  std::normal_distribution<double> g;
  for (int i = 0; i < 100; ++i) {
    Vec3 n = glm::normalize(Vec3(g(rng), g(rng), g(rng)));
    Vec3 p = Vec3(0.2, -0.1, 0.3) + 0.7 * n;
    EXPECT_GT(glm::dot(render::programNormal(sphere, p, 1e-4, ws), n), 1.0 - 1e-12);
  }
  // Smooth blends, boxes, tori, capsules, mirrors and scales: the forward-mode normal agrees
  // with central differences of the evaluator wherever the field is smooth.
  sdf::Scene scene = sdf::loadSceneFile(test::scenePath("showcase.json"));
  auto show = eval::compile(scene);
  auto ws2 = show.workspace();
  render::Camera cam = render::Camera::fromScene(*scene.camera);
  int checked = 0;
  for (int y = 8; y < 64; y += 3)
    for (int x = 8; x < 64; x += 3) {
      render::Ray r = cam.ray(x + 0.5, y + 0.5, 72, 72);
      if (!render::clipRay(r, show.bounds())) continue;
      render::RayHit h = render::traceSphere(show, r, render::MarchOptions{}, ws2);
      if (!h.hit) continue;
      Vec3 p = r.origin + h.t * r.direction;
      Vec3 fd = show.gradient(p, 1e-5);
      if (std::abs(glm::length(fd) - 1.0) > 0.05) continue;  // near a crease: no unique normal
      EXPECT_GT(glm::dot(render::programNormal(show, p, 1e-4, ws2), glm::normalize(fd)), 0.999) << x << "," << y;
      ++checked;
    }
  EXPECT_GT(checked, 50);
}

TEST(Render, AMissingRayReturnsSky) {
  auto p = prog(R"({"type": "sphere", "radius": 0.5})");
  render::RenderOptions o;
  o.width = 16;
  o.height = 12;
  o.camera.eye = Vec3(0, 0, 3);
  o.camera.target = Vec3(0, 4, 8);  // looking away from the sphere, above the horizon
  o.shadows = o.ao = true;
  render::SceneFrame f;
  f.bounds = p.bounds();
  render::RenderResult r = render::renderProgram(p, f, o);
  EXPECT_EQ(r.stats.hits, 0u);
  for (int y = 0; y < o.height; ++y)
    for (int x = 0; x < o.width; ++x) {
      Vec3 sky = render::skyColor(o.camera.ray(x + 0.5, y + 0.5, o.width, o.height).direction);
      const uint8_t* px = r.image.at(x, y);
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(px[c], render::linearToSrgb8(sky[c]), 1) << x << "," << y;
      EXPECT_EQ(px[3], 255);
    }
  o.transparent = true;
  render::RenderResult t = render::renderProgram(p, f, o);
  for (size_t i = 3; i < t.image.rgba.size(); i += 4) EXPECT_EQ(t.image.rgba[i], 0);
}

TEST(Render, SceneAndItsSampledLevelSetAgree) {
  for (const char* name : {"csg.json", "blob.json", "showcase.json", "materials.json"}) {
    sdf::Scene scene = sdf::loadSceneFile(test::scenePath(name));
    auto p = eval::compile(scene);
    grid::LevelSet ls = sampleScene(scene, p, 256);
    render::RenderResult a = render::renderProgram(p, frameOf(scene, p), maskOptions(scene, TracerKind::Sphere));
    render::RenderResult b = render::renderLevelSet(ls, frameOf(scene, p), maskOptions(scene, TracerKind::Vdb), &p);
    double iou = maskIoU(a.image, b.image);
    std::printf("[ IoU      ] %s sphere vs vdb (resolution 256): %.4f\n", name, iou);
    EXPECT_GE(iou, 0.98) << name;
    EXPECT_GT(a.stats.hits, 1000u);
  }
}

TEST(Render, EnhancedTakesFewerStepsForTheSameImage) {
  // Smooth scenes (smooth unions: the field is a distance bound, rays graze blended
  // surfaces). Trace evaluations a ray, the cone pre-pass's included. Measured reductions are in
  // docs/rendering.md.
  for (const char* name : {"blob.json", "materials.json"}) {
    sdf::Scene scene = sdf::loadSceneFile(test::scenePath(name));
    auto p = eval::compile(scene);
    render::RenderResult s = render::renderProgram(p, frameOf(scene, p), maskOptions(scene, TracerKind::Sphere));
    render::RenderResult e = render::renderProgram(p, frameOf(scene, p), maskOptions(scene, TracerKind::Enhanced));
    double iou = maskIoU(s.image, e.image);
    const double evS = double(s.stats.traceEvaluations) / double(s.stats.rays), evE = double(e.stats.traceEvaluations) / double(e.stats.rays);
    double gain = 1.0 - evE / evS;
    std::printf("[ enhanced ] %s: evaluations a ray %.3f -> %.3f (%.1f%% fewer), IoU %.4f\n", name, evS, evE, 100 * gain, iou);
    EXPECT_GE(iou, 0.99) << name;
    // 69.5 % (blob) and 51.3 % (materials) with the cone pre-pass; 19.1 % and 20.1 % without it
    EXPECT_GE(gain, 0.30) << name;
    EXPECT_LE(e.stats.maxSteps, s.stats.maxSteps) << name;
  }
}

// Issue 17's target: on smooth scenes the enhanced tracer takes at least 30 % fewer trace
// evaluations a ray than sphere tracing (the cone pre-pass's own evaluations counted), with the
// same hits pixel for pixel and nearly the same colours. Adaptive omega alone (cones off) is
// checked as well: it saves 17.7 % to 22.9 % of the steps (docs/rendering.md).
TEST(Render, EnhancedSavesStepsWithTheSameHitsOnSmoothScenes) {
  const std::pair<const char*, std::string> scenes[] = {
      {"tilted torus", R"({"camera": {"eye": [0, 1.2, 3.5], "target": [0, 0, 0], "fov": 40}, "sdf": {"type": "rotate",
        "axis": [1, 0, 0.3], "degrees": 35, "child": {"type": "torus", "major_radius": 0.8, "minor_radius": 0.3}}})"},
      {"sphere", R"({"camera": {"eye": [0, 0.5, 3], "target": [0, 0, 0], "fov": 40}, "sdf": {"type": "sphere", "radius": 0.8}})"},
      {"blob", test::readFile(test::scenePath("blob.json"))}};
  auto perRay = [](const render::RenderResult& r) { return double(r.stats.traceEvaluations) / double(r.stats.rays); };
  for (const auto& [name, json] : scenes) {
    sdf::Scene scene = sdf::parseScene(json, name);
    auto p = eval::compile(scene);
    render::RenderResult s = render::renderProgram(p, frameOf(scene, p), maskOptions(scene, TracerKind::Sphere));
    render::RenderOptions withoutCones = maskOptions(scene, TracerKind::Enhanced);
    withoutCones.march.cones = false;
    render::RenderResult w = render::renderProgram(p, frameOf(scene, p), withoutCones);
    render::RenderResult e = render::renderProgram(p, frameOf(scene, p), maskOptions(scene, TracerKind::Enhanced));
    const size_t n = s.image.rgba.size() / 4;
    for (const render::RenderResult* x : {&w, &e}) {
      size_t maskDiff = 0, within = 0;
      for (size_t i = 0; i < n; ++i) {
        maskDiff += s.image.rgba[4 * i + 3] != x->image.rgba[4 * i + 3];
        int d = 0;
        for (int c = 0; c < 3; ++c)
          d = std::max(d, std::abs(int(s.image.rgba[4 * i + size_t(c)]) - int(x->image.rgba[4 * i + size_t(c)])));
        within += d <= 1;
      }
      EXPECT_EQ(maskDiff, 0u) << name;
      EXPECT_EQ(x->stats.hits, s.stats.hits) << name;
      EXPECT_GE(double(within) / double(n), 0.995) << name;
      std::printf("[ enhanced ] %s, cones %s: evaluations a ray %.3f -> %.3f (%.1f%% fewer; cone pre-pass %.3f), "
                  "mean steps %.3f -> %.3f, hit mask differences %zu, colours within 1/255 %.4f\n",
                  name, x == &e ? "on" : "off", perRay(s), perRay(*x), 100 * (1 - perRay(*x) / perRay(s)),
                  double(x->stats.coneEvaluations) / double(x->stats.rays), s.stats.meanSteps(), x->stats.meanSteps(),
                  maskDiff, double(within) / double(n));
    }
    EXPECT_EQ(w.stats.coneEvaluations, 0u);
    EXPECT_EQ(s.stats.coneEvaluations, 0u);  // sphere tracing stays Hart's unless asked
    // adaptive omega alone: 17.7 % (torus) to 22.9 % (sphere)
    EXPECT_GE(1 - perRay(w) / perRay(s), 0.17) << name;
    // with the cone pre-pass (the enhanced tracer's default): the issue's 30 %
    EXPECT_GE(1 - perRay(e) / perRay(s), 0.30) << name;
  }
}

// Regression: a relaxed step that left the bounds ended the ray as a miss without checking the
// part between the last sphere and the exit, and skipped the bore of csg.json seen from this eye.
TEST(Tracers, EnhancedChecksTheEndOfTheRay) {
  sdf::Scene scene = sdf::loadSceneFile(test::scenePath("csg.json"));
  auto p = eval::compile(scene);
  render::Camera cam;
  cam.eye = Vec3(3.3565455600467535, 1.8, 0.5775828107989562);
  cam.target = Vec3(0.0);
  cam.fovDegrees = 40;
  render::Ray ray = cam.ray(81.5, 61.5, 128, 128);
  ASSERT_TRUE(render::clipRay(ray, *scene.bounds));
  render::MarchOptions mo;
  render::RayHit s = traceWith(TracerKind::Sphere, p, ray, mo), e = traceWith(TracerKind::Enhanced, p, ray, mo);
  ASSERT_TRUE(s.hit);
  EXPECT_TRUE(e.hit);
  EXPECT_NEAR(e.t, s.t, 2 * mo.epsilon * ray.footprint * s.t);
}

TEST(Render, SegmentNeedsFewerEvaluationsOnTheBlob) {
  sdf::Scene scene = sdf::loadSceneFile(test::scenePath("blob.json"));
  auto p = eval::compile(scene);
  render::RenderResult s = render::renderProgram(p, frameOf(scene, p), maskOptions(scene, TracerKind::Sphere));
  render::RenderResult g = render::renderProgram(p, frameOf(scene, p), maskOptions(scene, TracerKind::Segment));
  std::printf("[ segment  ] blob: trace evaluations %llu -> %llu, IoU %.4f\n",
              (unsigned long long)s.stats.traceEvaluations, (unsigned long long)g.stats.traceEvaluations,
              maskIoU(s.image, g.image));
  EXPECT_LT(g.stats.traceEvaluations, s.stats.traceEvaluations);
  EXPECT_EQ(g.stats.traceEvaluations, g.stats.steps);  // one evaluation per step
  EXPECT_EQ(g.stats.lipschitzQueries + g.stats.hits, g.stats.steps);  // a query per step that did not hit
  EXPECT_GE(maskIoU(s.image, g.image), 0.99);
}

TEST(LocalBounds, BoundValuesAndSlopesOnSegments) {
  for (const std::string& name : test::catalogueScenes()) {
    sdf::Scene scene = sdf::loadSceneFile(test::scenePath(name));
    auto p = eval::compile(scene);
    eval::LocalBounds lb(p);
    // Scenes made only of the ops LocalBounds knows get local bounds; others (e.g. gyroid.json)
    // fall back to the global Lipschitz bound, which the checks below must also accept.
    if (name == "showcase.json" || name == "csg.json" || name == "blob.json" || name == "materials.json") {
      EXPECT_TRUE(lb.complete()) << name;
    }
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-1.5, 1.5), len(0.0, 0.6);
    std::normal_distribution<double> g;
    for (int i = 0; i < 300; ++i) {
      Vec3 a(u(rng), u(rng), u(rng));
      Vec3 d = glm::normalize(Vec3(g(rng), g(rng), g(rng)));
      double L = len(rng);
      eval::LocalBound b = lb.segment(a, a + L * d);
      ASSERT_LE(b.lipschitz, p.lipschitz() + 1e-12);
      double prev = p.distance(a);
      const int n = 64;
      for (int k = 0; k <= n; ++k) {
        double t = L * k / n;
        double f = p.distance(a + t * d);
        EXPECT_GE(f, b.lo - 1e-9) << name;
        EXPECT_LE(f, b.hi + 1e-9) << name;
        if (k > 0) {
          EXPECT_LE(std::abs(f - prev), b.lipschitz * L / n + 1e-9) << name << " segment " << i;
        }
        prev = f;
      }
    }
    // boxes
    for (int i = 0; i < 100; ++i) {
      Vec3 c(u(rng), u(rng), u(rng));
      double h = len(rng) * 0.5;
      eval::LocalBound b = lb.box(Aabb{c - Vec3(h), c + Vec3(h)});
      for (int k = 0; k < 20; ++k) {
        Vec3 q = c + h * Vec3(u(rng), u(rng), u(rng)) / 1.5;
        double f = p.distance(q);
        EXPECT_GE(f, b.lo - 1e-9);
        EXPECT_LE(f, b.hi + 1e-9);
      }
    }
  }
}

TEST(LocalBounds, GrazingRaysGetSmallBounds) {
  auto p = prog(R"({"type": "sphere", "radius": 1})");
  eval::LocalBounds lb(p);
  // a segment tangent to the sphere, centred on the contact point: |df/dt| <= s / sqrt(s^2 + 1)
  eval::LocalBound b = lb.segment(Vec3(-0.1, 1.0, 0.0), Vec3(0.1, 1.0, 0.0));
  EXPECT_NEAR(b.lipschitz, 0.1 / std::sqrt(0.01 + 1.0), 1e-9);
  EXPECT_NEAR(b.lo, 0.0, 1e-9);
  // head-on: the bound is 1
  EXPECT_NEAR(lb.segment(Vec3(0, 0, 3), Vec3(0, 0, 2)).lipschitz, 1.0, 1e-12);
}

TEST(Render, SameBytesWhateverTheThreadCount) {
  sdf::Scene scene = sdf::loadSceneFile(test::scenePath("showcase.json"));
  auto p = eval::compile(scene);
  for (TracerKind tracer : {TracerKind::Segment, TracerKind::Enhanced}) {  // enhanced: with the cone pre-pass
    render::RenderOptions o = maskOptions(scene, tracer, 96);
    o.transparent = false;
    o.shadows = o.ao = true;
    o.samples = 2;
    o.tileSize = 8;
    std::string first;
    render::TraceStats st0;
    for (int threads : {1, 2, 4}) {
      tbb::task_arena arena(threads);
      render::RenderResult r;
      arena.execute([&] { r = render::renderProgram(p, frameOf(scene, p), o); });
      std::string png = render::encodePng(r.image, false);
      if (first.empty()) {
        first = png;
        st0 = r.stats;
      }
      EXPECT_EQ(png, first) << threads << " threads";
      EXPECT_EQ(r.stats.steps, st0.steps);
      EXPECT_EQ(r.stats.sdfEvaluations(), st0.sdfEvaluations());
      EXPECT_EQ(r.stats.coneEvaluations, st0.coneEvaluations);
    }
  }
}

TEST(Camera, ParsesSpecsAndNamesWhatWasExpected) {
  render::Camera base;
  render::Camera c = render::parseCamera("eye=1,2,3:target=0,0.5,0:fov=30", base);
  EXPECT_EQ(c.eye, Vec3(1, 2, 3));
  EXPECT_EQ(c.target, Vec3(0, 0.5, 0));
  EXPECT_EQ(c.up, base.up);
  EXPECT_EQ(c.fovDegrees, 30.0);
  for (const char* bad : {"eye=1,2", "eye=1,2,x", "fov=200", "pos=1,2,3", "eye", "eye=0,0,0:target=0,0,0",
                          "up=0,1,0:eye=0,5,0:target=0,0,0", ""}) {
    try {
      render::parseCamera(bad, base);
      ADD_FAILURE() << bad;
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::InvalidInput);
      // library errors name the option, never a command-line flag
      EXPECT_EQ(e.option(), "camera");
      EXPECT_EQ(std::string(e.what()).rfind("camera: ", 0), 0u) << e.what();
    }
  }
  // worldFromCamera maps camera -z to the view direction, +y towards up
  glm::dmat4 m = c.worldFromCamera();
  Vec3 fwd = -Vec3(m[2]);
  EXPECT_NEAR(glm::dot(fwd, glm::normalize(c.target - c.eye)), 1.0, 1e-12);
  EXPECT_GT(Vec3(m[1]).y, 0.0);
  // framing: the box's bounding sphere is inside the view
  Aabb box{Vec3(-1, 0, -2), Vec3(3, 1, 0)};
  render::Camera f = render::frameBounds(box, 16.0 / 9.0, 40);
  double dist = glm::length(f.eye - box.center());
  EXPECT_GE(std::asin(0.5 * glm::length(box.size()) / dist), 0.0);
  EXPECT_LE(std::asin(0.5 * glm::length(box.size()) / dist), 20.0 * 3.14159265358979 / 180.0);
}

TEST(Image, PngRoundTripsAndHeatmapHasALegend) {
  render::Image img(5, 3);
  for (size_t i = 0; i < img.rgba.size(); ++i) img.rgba[i] = uint8_t(i * 7);
  std::string png = render::encodePng(img, true);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  std::vector<float> v(64 * 32);
  for (size_t i = 0; i < v.size(); ++i) v[i] = float(i % 64);
  render::Image h = render::heatmapImage(v, 64, 32, 63, "steps");
  EXPECT_EQ(h.width, 64);
  EXPECT_GT(h.height, 32);
  uint8_t lo[3], hi[3];
  render::viridis(0.0, lo);
  render::viridis(1.0, hi);
  EXPECT_EQ(h.at(0, 0)[0], lo[0]);
  EXPECT_EQ(h.at(63, 0)[1], hi[1]);
  EXPECT_EQ(render::linearToSrgb8(0.0), 0);
  EXPECT_EQ(render::linearToSrgb8(1.0), 255);
  EXPECT_EQ(render::linearToSrgb8(0.2158), 128);  // sRGB 128 is linear 0.2158
}

// Region pruning (long programs evaluated per 16^3 cell of the bounds, eval::LeafPrograms) must
// change the cost only: the city (28,000 instructions) renders to the same bytes with and
// without it, for the sphere and enhanced tracers, with shadows and AO.
TEST(Render, RegionPruningGivesTheSameImage) {
  sdf::Scene scene = sdf::loadSceneFile(test::scenePath("city.json"));
  eval::Program p = eval::compile(scene);
  ASSERT_GT(p.code().size(), 1000u);
  for (TracerKind tracer : {TracerKind::Sphere, TracerKind::Enhanced}) {
    render::RenderOptions o = maskOptions(scene, tracer, 72);
    o.width = 96;
    o.transparent = false;
    o.shadows = o.ao = true;
    o.pruneRegions = true;
    render::RenderResult pruned = render::renderProgram(p, frameOf(scene, p), o);
    o.pruneRegions = false;
    render::RenderResult whole = render::renderProgram(p, frameOf(scene, p), o);
    EXPECT_EQ(pruned.image.rgba, whole.image.rgba);
    EXPECT_EQ(pruned.steps, whole.steps);
    EXPECT_GT(whole.stats.hits, whole.stats.rays / 4);  // the view is mostly city, not sky
    EXPECT_EQ(pruned.stats.hits, whole.stats.hits);
    // Pruning really ran: the regions' programs are a small part of the whole one.
    EXPECT_GT(pruned.stats.regionInstructions, 0.0);
    EXPECT_LT(pruned.stats.regionInstructions, 0.1 * double(p.code().size()));
    EXPECT_EQ(whole.stats.regionInstructions, 0.0);
  }
}

// The sRGB table (linearToSrgb8) gives the transfer function's byte for every input: on 2 M
// random values, on every value within 64 ULPs of each of its 255 thresholds, and at the ends.
TEST(Srgb, TableEqualsTheTransferFunction) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < 2000000; ++i) {
    const double x = i % 2 ? u(rng) : std::pow(u(rng), 3.0);  // dense near 0 too
    ASSERT_EQ(render::linearToSrgb8(x), render::linearToSrgb8Reference(x)) << x;
  }
  size_t near = 0;
  for (int k = 1; k <= 255; ++k) {
    // the threshold of byte k: the first x whose byte is k, found here by scanning from below
    double lo = 0.0, hi = 1.0;
    for (int it = 0; it < 200; ++it) {
      const double mid = 0.5 * (lo + hi);
      (render::linearToSrgb8Reference(mid) >= k ? hi : lo) = mid;
    }
    double x = hi;
    for (int s = 0; s < 64; ++s) x = std::nextafter(x, 0.0);
    for (int s = 0; s < 128; ++s, x = std::nextafter(x, 2.0), ++near)
      ASSERT_EQ(render::linearToSrgb8(x), render::linearToSrgb8Reference(x)) << "byte " << k << " x " << x;
  }
  EXPECT_EQ(near, 255u * 128u);
  for (double x : {-1.0, -0.0, 0.0, 1e-300, 0.0031308, 0.5, 1.0, 2.0, 1e300})
    EXPECT_EQ(render::linearToSrgb8(x), render::linearToSrgb8Reference(x)) << x;
  EXPECT_EQ(render::linearToSrgb8(std::nan("")), render::linearToSrgb8Reference(std::nan("")));
}

// The cone pre-pass's certificate (docs/rendering.md, "Cone pre-pass"): no point of a ray before
// the start its cone gave it is within the hit threshold, so no tracer could have hit there.
// Random scene trees (no Mandelbulb: its L is empirical), tiles of perspective rays from random
// eyes (with supersampling) and bundles of parallel rays with spread-out origins, at three
// thresholds; every ray is checked at 501 points of the skipped part, its end included.
TEST(Cones, NoPointBeforeAConeStartIsWithinTheHitThreshold) {
  test::RandomScenes scenes(23, /*fractals=*/false);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  auto direction = [&] {
    const double x = g(rng), y = g(rng), z = g(rng);
    return glm::normalize(Vec3(x, y, z));
  };
  size_t trees = 0, rays = 0, advanced = 0, clear = 0, points = 0, violations = 0;
  uint64_t evaluations = 0;
  double skipped = 0.0, segment = 0.0;
  for (int i = 0; i < 60; ++i) {
    const std::string json = scenes.next();
    sdf::Scene scene;
    std::optional<eval::Program> compiled;
    try {
      scene = sdf::parseScene(json, "random.json");
      compiled.emplace(eval::compile(scene));
    } catch (const Error&) {
      continue;
    }
    const eval::Program& p = *compiled;
    const Aabb box = scene.bounds ? *scene.bounds : p.bounds();
    if (box.empty() || !box.finite()) continue;
    ++trees;
    auto ws = p.workspace();
    const double L = p.lipschitz() > 0 ? p.lipschitz() : 1.0;
    const Vec3 centre = box.center();
    const double radius = 0.5 * glm::length(box.size());
    const render::detail::FieldFn field = [&](const double* x, const double* y, const double* z, size_t n, double* d) {
      p.eval(x, y, z, n, d, ws);
    };
    for (int view = 0; view < 6; ++view) {
      render::MarchOptions mo;
      mo.epsilon = view % 3 == 0 ? 0.25 : (view % 3 == 1 ? 2.0 : 0.02);
      std::vector<render::Ray> tile;
      if (view < 4) {  // a 16 x 16 tile (view 3: 2 x 2 samples of an 8 x 8 tile) of a 256 x 256 image
        render::Camera cam;
        cam.eye = centre + direction() * (radius * (1.2 + 2.0 * unit(rng)));
        cam.target = centre + (box.size() * Vec3(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5));
        cam.fovDegrees = 20.0 + 50.0 * unit(rng);
        const int S = view == 3 ? 2 : 1, size = 256 * S, x0 = int(unit(rng) * (size - 16)), y0 = int(unit(rng) * (size - 16));
        for (int y = y0; y < y0 + 16; ++y)
          for (int x = x0; x < x0 + 16; ++x) tile.push_back(cam.ray(x + 0.5, y + 0.5, size, size));
      } else {  // parallel rays, origins on a grid across the box
        const Vec3 w = direction(), a = glm::normalize(glm::cross(w, std::abs(w.y) < 0.9 ? Vec3(0, 1, 0) : Vec3(1, 0, 0)));
        const Vec3 b = glm::cross(w, a);
        const double h = radius * (view == 4 ? 0.01 : 0.1);
        const Vec3 o = centre - w * (2.0 * radius) + (a + b) * (radius * (unit(rng) - 0.5));
        for (int y = 0; y < 12; ++y)
          for (int x = 0; x < 12; ++x) {
            render::Ray r;
            r.origin = o + a * (h * x) + b * (h * y);
            r.direction = w;
            r.tMax = 4.0 * radius;
            r.footprint = 0.002;
            tile.push_back(r);
          }
      }
      for (render::Ray& r : tile)
        if (!render::clipRay(r, box)) r.tMin = 1.0, r.tMax = 0.0;
      std::vector<double> start;
      render::detail::coneStarts(tile, mo, 1.0 / L, field, start, &evaluations);
      ASSERT_EQ(start.size(), tile.size());
      for (size_t k = 0; k < tile.size(); ++k) {
        const render::Ray& r = tile[k];
        if (!(r.tMin <= r.tMax)) continue;
        ++rays;
        ASSERT_GE(start[k], r.tMin);
        segment += r.tMax - r.tMin;
        if (!(start[k] > r.tMin)) continue;
        ++advanced;
        clear += start[k] > r.tMax;
        const double t1 = std::min(start[k], r.tMax);
        skipped += t1 - r.tMin;
        // 301 points evenly spaced, 100 in the last 2 % (where the last cone's bound is tight)
        // and 100 at random
        std::vector<double> xs, ys, zs, ds, ts;
        for (int j = 0; j <= 500; ++j) {
          const double f = j <= 300 ? j / 300.0 : (j <= 400 ? 1.0 - 0.02 * (j - 300) / 100.0 : unit(rng));
          const double t = r.tMin + (t1 - r.tMin) * f;
          const Vec3 q = r.origin + t * r.direction;
          xs.push_back(q.x), ys.push_back(q.y), zs.push_back(q.z), ts.push_back(t);
        }
        ds.resize(xs.size());
        p.eval(xs.data(), ys.data(), zs.data(), xs.size(), ds.data(), ws);
        for (size_t j = 0; j < ds.size(); ++j) {
          ++points;
          const double thr = std::max(mo.epsilon * r.footprint * ts[j], mo.minEpsilon);
          if (!(ds[j] / L >= thr * (1.0 - 1e-9))) {
            if (++violations <= 5)
              ADD_FAILURE() << json << "\nview " << view << " ray " << k << " t " << ts[j] << " f/L " << ds[j] / L << " < " << thr
                            << " (start " << start[k] << ", segment " << r.tMin << " .. " << r.tMax << ")";
          }
        }
      }
    }
  }
  std::printf("[ cones    ] %zu trees, %zu rays: %zu started later (%zu proved clear), %.1f%% of their length skipped, "
              "%.3f evaluations a ray; %zu points checked, %zu within the threshold\n",
              trees, rays, advanced, clear, 100.0 * skipped / segment, double(evaluations) / double(rays), points, violations);
  EXPECT_EQ(violations, 0u);
  EXPECT_GE(trees, 40u);
  EXPECT_GT(double(advanced), 0.5 * double(rays));  // the pre-pass does something
}

// What the pre-pass cannot certify it leaves alone: rays that start behind their origin (the
// certificate needs s >= 0), rays that missed the bounds, NaN and negative field values; a field
// that is +inf everywhere proves every ray clear.
TEST(Cones, LeaveWhatTheyCannotCertify) {
  render::Camera cam;
  cam.eye = Vec3(0, 0, 3);
  std::vector<render::Ray> tile;
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) {
      render::Ray r = cam.ray(x + 0.5, y + 0.5, 64, 64);
      r.tMin = 1.0, r.tMax = 5.0;
      tile.push_back(r);
    }
  tile[3].tMin = -0.5;               // behind the origin
  tile[5].tMin = 6.0;                // missed the bounds (tMin > tMax)
  tile[7].origin.x = std::nan("");  // not a ray
  render::MarchOptions mo;
  auto constant = [](double v) {
    return render::detail::FieldFn([v](const double*, const double*, const double*, size_t n, double* d) {
      for (size_t i = 0; i < n; ++i) d[i] = v;
    });
  };
  std::vector<double> start;
  uint64_t evaluations = 0;
  for (double v : {std::nan(""), -1.0, 0.0}) {
    render::detail::coneStarts(tile, mo, 1.0, constant(v), start, &evaluations);
    for (size_t i = 0; i < tile.size(); ++i) EXPECT_EQ(start[i], tile[i].tMin) << v << " ray " << i;
  }
  render::detail::coneStarts(tile, mo, 1.0, constant(std::numeric_limits<double>::infinity()), start, &evaluations);
  for (size_t i = 0; i < tile.size(); ++i) {
    if (i == 3 || i == 5 || i == 7)
      EXPECT_EQ(start[i], tile[i].tMin) << i;
    else
      EXPECT_GT(start[i], tile[i].tMax) << i;  // proved clear
  }
  // the plane z = -1 (f = z + 1, exact): every ray moves most of the way towards its crossing and
  // stops in front of it by at least the hit threshold
  auto plane = render::detail::FieldFn([](const double*, const double*, const double* z, size_t n, double* d) {
    for (size_t i = 0; i < n; ++i) d[i] = z[i] + 1.0;
  });
  render::detail::coneStarts(tile, mo, 1.0, plane, start, &evaluations);
  for (size_t i : {0, 1, 2, 4, 6, 8, 63}) {
    const render::Ray& r = tile[i];
    const double hit = (r.origin.z + 1.0) / -r.direction.z;  // where the ray crosses the plane
    EXPECT_LT(start[i], hit - mo.epsilon * r.footprint * hit * 0.999) << i;
    EXPECT_GT(start[i], r.tMin + 0.5 * (hit - r.tMin)) << i;
  }
}

// The pre-pass is reentrant: a field may run parallel work (a mesh node's distances) during which
// the waiting thread takes another tile's pre-pass, on this thread, inside this call. Here the
// field itself runs a second tile's pre-pass at every batch; both results equal those of the
// calls made one after the other.
TEST(Cones, ANestedCallLeavesTheOuterOneAlone) {
  auto p = prog(R"({"type": "smooth_union", "k": 0.2, "children": [{"type": "sphere", "radius": 0.6},
    {"type": "translate", "offset": [0.5, 0.2, 0], "child": {"type": "box", "half_extents": [0.25, 0.2, 0.2]}}]})");
  auto ws = p.workspace();
  const Aabb box = p.bounds();
  render::Camera cam;
  cam.eye = Vec3(0.4, 0.8, 3.0);
  auto tileAt = [&](int x0, int y0) {
    std::vector<render::Ray> t;
    for (int y = y0; y < y0 + 16; ++y)
      for (int x = x0; x < x0 + 16; ++x) {
        render::Ray r = cam.ray(x + 0.5, y + 0.5, 64, 64);
        if (!render::clipRay(r, box)) r.tMin = 1.0, r.tMax = 0.0;
        t.push_back(r);
      }
    return t;
  };
  const std::vector<render::Ray> a = tileAt(16, 16), b = tileAt(32, 24);
  const double invL = 1.0 / p.lipschitz();
  render::MarchOptions mo;
  const render::detail::FieldFn plain = [&](const double* x, const double* y, const double* z, size_t n, double* d) {
    p.eval(x, y, z, n, d, ws);
  };
  std::vector<double> startA, startB, nestedA, nestedB;
  uint64_t ev = 0, evNested = 0;
  render::detail::coneStarts(a, mo, invL, plain, startA, &ev);
  render::detail::coneStarts(b, mo, invL, plain, startB, &ev);
  int nestings = 0;
  const render::detail::FieldFn nesting = [&](const double* x, const double* y, const double* z, size_t n, double* d) {
    uint64_t unused = 0;
    render::detail::coneStarts(b, mo, invL, plain, nestedB, &unused);
    ++nestings;
    EXPECT_EQ(nestedB, startB);
    std::vector<double> xs(x, x + n), ys(y, y + n), zs(z, z + n);  // the outer batch, after the nested call
    p.eval(xs.data(), ys.data(), zs.data(), n, d, ws);
  };
  render::detail::coneStarts(a, mo, invL, nesting, nestedA, &evNested);
  EXPECT_GT(nestings, 3);
  EXPECT_EQ(nestedA, startA);
  size_t moved = 0, valid = 0;
  for (size_t i = 0; i < a.size(); ++i) valid += a[i].tMin <= a[i].tMax, moved += startA[i] > a[i].tMin;
  EXPECT_GT(valid, 0u);
  EXPECT_GE(moved, valid / 4);  // measured 128 of 256: the node bounds are tight, many rays enter near the surface
}

