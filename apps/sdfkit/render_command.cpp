#include "render_command.h"

#include <tbb/global_control.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/process.h"
#include "eval/program.h"
#include "grid/level_set.h"
#include "render/camera.h"
#include "render/image.h"
#include "render/tracer.h"
#include "sdf/scene.h"

namespace sdfkit::app {

using Json = nlohmann::ordered_json;

namespace {

bool hasExtension(const std::string& s, const std::string& ext) {
  if (s.size() < ext.size()) return false;
  std::string tail = s.substr(s.size() - ext.size());
  for (char& c : tail) c = char(std::tolower(static_cast<unsigned char>(c)));
  return tail == ext;
}

void checkArgs(const RenderArgs& a) {
  auto bad = [](const std::string& m) { throw Error(ErrorKind::InvalidInput, m); };
  if (a.threads < 0) bad("--threads: expected a number >= 0 (0 = all cores)");
  if (!hasExtension(a.output, ".png")) bad(a.output + ": expected an output path ending in .png");
  if (!a.heatmap.empty() && !hasExtension(a.heatmap, ".png")) bad(a.heatmap + ": expected a heatmap path ending in .png");
  if (a.width < 1 || a.width > 16384) bad("--width: expected an integer in [1, 16384]");
  if (a.height < 1 || a.height > 16384) bad("--height: expected an integer in [1, 16384]");
  if (a.maxSteps < 1 || a.maxSteps > 1000000) bad("--max-steps: expected an integer in [1, 1000000]");
  if (!(a.epsilon > 0) || !std::isfinite(a.epsilon)) bad("--epsilon: expected a positive number (hit threshold in pixel footprints)");
  if (!(a.omega >= 1.0 && a.omega < 2.0)) bad("--omega: expected a number in [1, 2)");
  if (a.samples < 1 || a.samples > 8) bad("--samples: expected an integer in [1, 8]");
  if (!(a.heatmapMax >= 0) || !std::isfinite(a.heatmapMax)) bad("--heatmap-max: expected a number >= 0");
  if (!(a.res.halfWidthOr(3.0) >= 1.0) || !(a.res.halfWidthOr(3.0) <= 64.0)) bad("--half-width: expected a number of voxels in [1, 64]");
}

}  // namespace

int runRender(const RenderArgs& a) {
  Stopwatch total;
  checkArgs(a);
  std::unique_ptr<tbb::global_control> threads;
  if (a.threads > 0)
    threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, size_t(a.threads));
  checkWritableTarget(a.output);
  if (!a.heatmap.empty()) checkWritableTarget(a.heatmap);

  render::RenderOptions opt;
  opt.width = a.width;
  opt.height = a.height;
  opt.march.maxSteps = a.maxSteps;
  opt.march.epsilon = a.epsilon;
  opt.march.omega = a.omega;
  opt.samples = a.samples;
  opt.shadows = a.shadows;
  opt.pruneRegions = !a.noPrune;
  opt.ao = a.ao;
  opt.transparent = a.transparent;
  opt.floor = !a.noFloor;
  const double aspect = double(a.width) / double(a.height);

  const bool vdbInput = hasExtension(a.input, ".vdb");
  opt.tracer = a.tracer ? render::parseTracer(*a.tracer) : (vdbInput ? render::TracerKind::Vdb : render::TracerKind::Sphere);
  if (vdbInput && opt.tracer != render::TracerKind::Vdb)
    throw Error(ErrorKind::InvalidInput, "--tracer " + *a.tracer + ": a .vdb level set is rendered with --tracer vdb");

  render::RenderResult result;
  double sampleSeconds = 0.0, voxelSize = 0.0;
  if (vdbInput) {
    grid::LevelSet ls = grid::readVdb(a.input);
    Aabb b = ls.activeBoundsWS();
    if (!b.empty()) b = Aabb{b.min + Vec3(ls.background()), b.max - Vec3(ls.background())};
    render::Camera base = render::frameBounds(b, aspect);
    opt.camera = a.camera ? render::parseCamera(*a.camera, base) : base;
    opt.camera.validate();
    voxelSize = ls.voxelSize();
    render::SceneFrame frame;  // bounds from the level set
    result = render::renderLevelSet(ls, frame, opt);
  } else {
    sdf::Scene scene = sdf::loadSceneFile(a.input);
    eval::Program program = eval::compile(scene);
    render::SceneFrame frame;
    frame.bounds = scene.bounds ? *scene.bounds : program.bounds();
    render::Camera base = scene.camera ? render::Camera::fromScene(*scene.camera) : render::frameBounds(frame.bounds, aspect);
    opt.camera = a.camera ? render::parseCamera(*a.camera, base) : base;
    opt.camera.validate();
    if (opt.tracer == render::TracerKind::Vdb) {
      Stopwatch clock;
      grid::SampleOptions so = grid::sampleOptionsFor(program, scene.bounds, a.res.voxelSize, a.res.resolution, a.res.halfWidthOr(3.0));
      grid::LevelSet ls = grid::sample(program, so);
      sampleSeconds = clock.seconds();
      voxelSize = so.voxelSize;
      if (!frame.bounds.finite()) frame.bounds = so.boundsWS;
      result = render::renderLevelSet(ls, frame, opt, &program);
    } else {
      result = render::renderProgram(program, frame, opt);
    }
  }

  render::writePng(result.image, a.output, a.transparent);
  double heatTop = 0.0;
  if (!a.heatmap.empty()) {
    heatTop = a.heatmapMax;
    if (!(heatTop > 0)) {
      for (float s : result.steps) heatTop = std::max(heatTop, double(s));
      heatTop = std::max(1.0, std::ceil(heatTop));
    }
    render::Image heat = render::heatmapImage(result.steps, a.width, a.height, heatTop, "steps");
    render::writePng(heat, a.heatmap, false);
  }

  const render::TraceStats& st = result.stats;
  if (a.json) {
    Json report{{"output", a.output},
                {"tracer", render::tracerName(opt.tracer)},
                {"width", a.width},
                {"height", a.height},
                {"samples", a.samples},
                {"rays", st.rays},
                {"hits", st.hits},
                {"mean_steps", st.meanSteps()},
                {"max_steps", st.maxSteps},
                {"sdf_evaluations", st.sdfEvaluations()},
                {"trace_evaluations", st.traceEvaluations},
                {"shading_evaluations", st.shadingEvaluations},
                {"lipschitz_queries", st.lipschitzQueries},
                {"region_instructions", st.regionInstructions},
                {"seconds", st.seconds},
                {"mrays_per_s", st.mraysPerSecond()},
                {"camera", Json{{"eye", {opt.camera.eye.x, opt.camera.eye.y, opt.camera.eye.z}},
                                {"target", {opt.camera.target.x, opt.camera.target.y, opt.camera.target.z}},
                                {"up", {opt.camera.up.x, opt.camera.up.y, opt.camera.up.z}},
                                {"fov", opt.camera.fovDegrees}}},
                {"heatmap", a.heatmap.empty() ? Json(nullptr) : Json(a.heatmap)},
                {"heatmap_max", a.heatmap.empty() ? Json(nullptr) : Json(heatTop)},
                {"voxel_size", voxelSize > 0 ? Json(voxelSize) : Json(nullptr)},
                {"sample_seconds", sampleSeconds},
                {"total_seconds", total.seconds()}};
    std::cout << report.dump(2) << "\n";
  } else {
    std::printf("wrote %s: %dx%d, %s tracer, %llu rays, %llu hits, %.2f mean steps (max %llu), %llu SDF evaluations, %.3f s (%.2f Mrays/s)\n",
                a.output.c_str(), a.width, a.height, render::tracerName(opt.tracer), (unsigned long long)st.rays,
                (unsigned long long)st.hits, st.meanSteps(), (unsigned long long)st.maxSteps,
                (unsigned long long)st.sdfEvaluations(), st.seconds, st.mraysPerSecond());
  }
  return 0;
}

}  // namespace sdfkit::app
