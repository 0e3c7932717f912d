// Sequences (render_job.h): camera paths in closed form, frame patterns and camera-path errors,
// and temporal reuse against the same frames rendered without it (the issue's 36-frame orbits
// of 10 degrees per frame around csg.json and showcase.json).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/error.h"
#include "pipeline/render_job.h"
#include "render/camera_path.h"
#include "test_util.h"

using namespace sdfkit;

namespace {
constexpr double kPi = 3.14159265358979323846;

SequenceSettings orbit(int frames, double degrees, int size, render::TracerKind tracer = render::TracerKind::Sphere) {
  SequenceSettings s;
  s.render.options.width = s.render.options.height = size;
  s.render.tracer = tracer;
  s.frames = frames;
  s.orbitDegrees = degrees;
  s.compare = true;
  return s;
}

struct ReuseCut {
  double mean = 0.0;   ///< trace evaluations per frame after the first, no reuse / reuse
  double worst = 0.0;  ///< the smallest ratio of one frame
};

/// Checks every frame against its no-reuse render; returns the ratios of trace evaluations
/// (no reuse / reuse) after the first frame.
ReuseCut checkAgainstBaseline(const SequenceReport& r, const std::string& name) {
  double worst = 1e300, sumBase = 0, sumReuse = 0;
  double minWithin = 1.0, maxReused = 0.0;
  for (size_t i = 0; i < r.frames.size(); ++i) {
    const FrameReport& f = r.frames[i];
    EXPECT_TRUE(f.baseline.has_value());
    if (!f.baseline) continue;
    EXPECT_EQ(f.hitMismatches, 0u) << name << " frame " << i;
    EXPECT_EQ(f.stats.hits, f.baseline->hits) << name << " frame " << i;
    EXPECT_GE(f.fractionWithin1, 0.999) << name << " frame " << i << " (largest difference " << f.maxDifference << ")";
    minWithin = std::min(minWithin, f.fractionWithin1);
    if (i == 0) {  // nothing to reuse yet: the same render
      EXPECT_EQ(f.stats.traceEvaluations, f.baseline->traceEvaluations) << name;
      EXPECT_EQ(f.maxDifference, 0) << name;
      continue;
    }
    EXPECT_LE(f.stats.traceEvaluations, f.baseline->traceEvaluations) << name << " frame " << i;
    worst = std::min(worst, double(f.baseline->traceEvaluations) / double(f.stats.traceEvaluations));
    sumBase += double(f.baseline->traceEvaluations);
    sumReuse += double(f.stats.traceEvaluations);
    maxReused = std::max(maxReused, f.reusedFraction);
  }
  std::printf("[ reuse    ] %s: %zu frames, trace evaluations per frame cut %.2fx (smallest %.2fx), "
              "%.1f%% of rays reused at most, pixels within 1/255 >= %.4f\n",
              name.c_str(), r.frames.size(), sumBase / sumReuse, worst, 100 * maxReused, minWithin);
  EXPECT_GT(maxReused, 0.1) << name;
  return ReuseCut{sumBase / sumReuse, worst};
}
}  // namespace

TEST(CameraPath, OrbitTurnsAboutTheVerticalAxisThroughTheCentre) {
  render::Camera start;
  start.eye = Vec3(3, 1, 0.5);
  start.target = Vec3(0.2, 0.1, 0);
  const Vec3 centre(0.5, -0.2, 0.25);
  std::vector<render::Camera> cams = render::orbitCameras(start, centre, 10.0, 37);
  ASSERT_EQ(cams.size(), 37u);
  for (size_t i = 0; i < cams.size(); ++i) {
    const Vec3 a = start.eye - centre, b = cams[i].eye - centre;
    EXPECT_NEAR(b.y, a.y, 1e-12);
    EXPECT_NEAR(glm::length(Vec3(b.x, 0, b.z)), glm::length(Vec3(a.x, 0, a.z)), 1e-12);
    const double angle = std::atan2(a.z, a.x) - std::atan2(b.z, b.x);  // counter-clockwise from above
    EXPECT_NEAR(std::remainder(angle - double(i) * 10.0 * kPi / 180.0, 2 * kPi), 0.0, 1e-12) << i;
    EXPECT_NEAR(glm::length(cams[i].target - cams[i].eye), glm::length(start.target - start.eye), 1e-12);
  }
  EXPECT_NEAR(glm::length(cams[36].eye - start.eye), 0.0, 1e-12);  // 360 degrees: back at the start
}

TEST(CameraPath, KeysAreInterpolatedLinearly) {
  render::Camera a, b, c;
  a.eye = Vec3(0, 0, 5), a.fovDegrees = 40, a.up = Vec3(0, 1, 0);
  b.eye = Vec3(5, 0, 0), b.fovDegrees = 60, b.target = Vec3(1, 0, 0), b.up = Vec3(0, 0, 1);
  c.eye = Vec3(0, 5, 5), c.fovDegrees = 40;
  std::vector<render::Camera> cams = render::interpolateCameras({a, b, c}, 5);
  ASSERT_EQ(cams.size(), 5u);
  EXPECT_NEAR(glm::length(cams[0].eye - a.eye), 0, 1e-12);
  EXPECT_NEAR(glm::length(cams[1].eye - Vec3(2.5, 0, 2.5)), 0, 1e-12);
  EXPECT_NEAR(cams[1].fovDegrees, 50, 1e-12);
  // every field half way: the target, and the up vector (the camera normalises it)
  EXPECT_NEAR(glm::length(cams[1].target - 0.5 * (a.target + b.target)), 0, 1e-12);
  EXPECT_NEAR(glm::length(glm::normalize(cams[1].up) - glm::normalize(Vec3(0, 0.5, 0.5))), 0, 1e-12);
  EXPECT_NEAR(glm::length(cams[2].up - b.up), 0, 1e-12);
  EXPECT_NEAR(glm::length(cams[2].eye - b.eye), 0, 1e-12);
  EXPECT_NEAR(glm::length(cams[4].eye - c.eye), 0, 1e-12);
  EXPECT_EQ(render::interpolateCameras({a}, 3).size(), 3u);
  EXPECT_THROW(render::interpolateCameras({}, 3), Error);
}

TEST(CameraPath, FilesNameWhatIsWrongAndWhere) {
  auto keys = parseCameraPath(R"([{"eye": [0, 0, 5], "target": [0, 0, 0]}, {"eye": [5, 0, 0], "target": [0, 0, 0], "fov": 30}])", "p.json");
  ASSERT_EQ(keys.size(), 2u);
  EXPECT_EQ(keys[1].fovDegrees, 30);
  EXPECT_EQ(parseCameraPath(R"({"cameras": [{"eye": [0, 0, 5], "target": [0, 0, 0]}]})", "p.json").size(), 1u);
  struct Case {
    const char* json;
    const char* message;
  } cases[] = {
      {"[", "p.json: byte"},
      {"[]", "p.json: (root): expected a non-empty list of cameras"},
      {R"([{"eye": [0, 0, 5], "target": [0, 0, 0]}, {"eye": [1, 2], "target": [0, 0, 0]}])", "p.json: [1].eye: expected three numbers"},
      {R"([{"eye": [0, 0, 5], "target": [0, 0, 0], "zoom": 2}])", "p.json: [0].zoom: unknown key"},
      {R"({"cameras": [{"eye": [0, 0, 0], "target": [0, 0, 0]}]})", "p.json: cameras[0]: camera: eye and target are the same point"},
  };
  for (const Case& c : cases) {
    try {
      parseCameraPath(c.json, "p.json");
      ADD_FAILURE() << c.json;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(c.message), std::string::npos) << e.what();
    }
  }
}

TEST(Sequence, FramePatterns) {
  EXPECT_EQ(framePath("frames/%04d.png", 7, 36), "frames/0007.png");
  EXPECT_EQ(framePath("f%d.png", 12, 36), "f12.png");
  EXPECT_EQ(framePath("100%%_%03d.png", 5, 36), "100%_005.png");
  EXPECT_EQ(framePath("one.png", 0, 1), "one.png");
  for (const char* bad : {"frames.png", "a%s.png", "%d_%d.png", "%x.png"}) {
    try {
      framePath(bad, 0, 3);
      ADD_FAILURE() << bad;
    } catch (const Error& e) {
      EXPECT_EQ(e.option(), "output") << bad;
    }
  }
}

TEST(Sequence, SettingsAreChecked) {
  SequenceSettings s = orbit(3, 10, 16);
  s.orbitDegrees.reset();
  EXPECT_THROW(validateSequenceSettings(s), Error);  // frames without a path
  s = orbit(3, 10, 16);
  s.path = {render::Camera{}};
  EXPECT_THROW(validateSequenceSettings(s), Error);  // orbit and path
  s = orbit(0, 10, 16);
  EXPECT_THROW(validateSequenceSettings(s), Error);
}

// The issue's test: 36 frames, 10 degrees per frame, around csg.json and showcase.json.
TEST(Sequence, ReuseMatchesTheNoReuseFramesOnOrbits) {
  for (const char* name : {"csg.json", "showcase.json"}) {
    Scene scene = loadScene(test::scenePath(name));
    SequenceReport r = renderSequence(scene, orbit(36, 10.0, 128), nullptr);
    ASSERT_EQ(r.frames.size(), 36u);
    EXPECT_TRUE(r.reuse);
    const ReuseCut cut = checkAgainstBaseline(r, name);
    // The issue's 2x per frame after the first: measured 2.10x (csg) and 2.31x (showcase) on
    // average, 1.94x and 2.01x at the worst frame (docs/rendering.md).
    EXPECT_GE(cut.mean, 2.0) << name;
    EXPECT_GE(cut.worst, 1.9) << name;
  }
}

TEST(Sequence, ReuseWithTheEnhancedTracerAndSupersampling) {
  Scene scene = loadScene(test::scenePath("showcase.json"));
  SequenceSettings s = orbit(6, 10.0, 64, render::TracerKind::Enhanced);
  s.render.options.samples = 2;
  checkAgainstBaseline(renderSequence(scene, s, nullptr), "showcase enhanced 2x2");
}

TEST(Sequence, ReuseWithTheLevelSetTracer) {
  Scene scene = loadScene(test::scenePath("csg.json"));
  SequenceSettings s = orbit(6, 10.0, 96, render::TracerKind::Vdb);
  s.render.sampling.resolution = 128;
  SequenceReport r = renderSequence(scene, s, nullptr);
  EXPECT_TRUE(r.voxelSize.has_value());
  for (size_t i = 0; i < r.frames.size(); ++i) {
    EXPECT_EQ(r.frames[i].hitMismatches, 0u) << i;
    EXPECT_GE(r.frames[i].fractionWithin1, 0.999) << i;
    EXPECT_LE(r.frames[i].stats.traceEvaluations, r.frames[i].baseline->traceEvaluations) << i;
  }
  EXPECT_GT(r.frames[1].reusedFraction + r.frames[1].missFraction, 0.1);
}

TEST(Sequence, NoReuseRendersEveryFrameAsASingleRenderWould) {
  Scene scene = loadScene(test::scenePath("csg.json"));
  SequenceSettings s = orbit(3, 15.0, 48);
  s.reuse = false;
  s.compare = false;
  std::vector<render::Image> frames;
  SequenceReport r = renderSequence(scene, s, [&](int, const render::RenderResult& f) { frames.push_back(f.image); });
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_FALSE(r.reuse);
  for (size_t i = 0; i < 3; ++i) {
    RenderSettings one = s.render;
    const render::Camera& c = r.frames[i].camera;
    char spec[256];
    std::snprintf(spec, sizeof spec, "eye=%.17g,%.17g,%.17g:target=%.17g,%.17g,%.17g", c.eye.x, c.eye.y, c.eye.z,
                  c.target.x, c.target.y, c.target.z);
    one.camera = spec;
    render::RenderResult single = renderScene(scene, one);
    EXPECT_EQ(single.image.rgba, frames[i].rgba) << i;
    EXPECT_EQ(r.frames[i].stats.reusedRays + r.frames[i].stats.certifiedMisses, 0u);
  }
}

TEST(Sequence, SameFramesWhateverTheThreadCount) {
  Scene scene = loadScene(test::scenePath("showcase.json"));
  SequenceSettings s = orbit(3, 10.0, 64);
  s.compare = false;
  std::vector<std::vector<uint8_t>> a, b;
  s.render.threads = 1;
  renderSequence(scene, s, [&](int, const render::RenderResult& f) { a.push_back(f.image.rgba); });
  s.render.threads = 2;
  renderSequence(scene, s, [&](int, const render::RenderResult& f) { b.push_back(f.image.rgba); });
  EXPECT_EQ(a, b);
}

