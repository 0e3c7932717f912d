// Rendering as library calls (render_job.h).
#include "pipeline/render_job.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/process.h"

namespace sdfkit {

namespace {

render::Camera chooseCamera(const RenderSettings& s, const render::Camera& base) {
  render::Camera c = s.camera ? render::parseCamera(*s.camera, base) : base;
  c.validate();
  return c;
}

}  // namespace

void validateRenderSettings(const RenderSettings& s) {
  const render::RenderOptions& o = s.options;
  if (s.threads < 0) throwOptionError("threads", "expected a number >= 0 (0 = all cores)");
  if (!s.heatmap.empty() && !hasExtension(s.heatmap, ".png"))
    throw Error(ErrorKind::InvalidInput, s.heatmap + ": expected a heatmap path ending in .png");
  if (o.width < 1 || o.width > 16384) throwOptionError("width", "expected an integer in [1, 16384]");
  if (o.height < 1 || o.height > 16384) throwOptionError("height", "expected an integer in [1, 16384]");
  if (o.march.maxSteps < 1 || o.march.maxSteps > 1000000) throwOptionError("max_steps", "expected an integer in [1, 1000000]");
  if (!(o.march.epsilon > 0) || !std::isfinite(o.march.epsilon))
    throwOptionError("epsilon", "expected a positive number (hit threshold in pixel footprints)");
  if (!(o.march.omega >= 1.0 && o.march.omega < 2.0)) throwOptionError("omega", "expected a number in [1, 2)");
  if (o.samples < 1 || o.samples > 8) throwOptionError("samples", "expected an integer in [1, 8]");
  if (!(s.heatmapMax >= 0) || !std::isfinite(s.heatmapMax)) throwOptionError("heatmap_max", "expected a number >= 0");
  if (!(s.sampling.halfWidth >= 1.0) || !(s.sampling.halfWidth <= 64.0))
    throwOptionError("half_width", "expected a number of voxels in [1, 64]");
}

render::RenderResult renderScene(const Scene& scene, const RenderSettings& s, RenderReport* report) {
  validateRenderSettings(s);
  ThreadLimit limit(s.threads);
  RenderReport local;
  RenderReport& r = report ? *report : local;
  render::RenderOptions opt = s.options;
  opt.tracer = s.tracer.value_or(render::TracerKind::Sphere);
  eval::Program program = eval::compile(scene);
  render::SceneFrame frame;
  frame.bounds = scene.bounds ? *scene.bounds : program.bounds();
  const double aspect = double(opt.width) / double(opt.height);
  render::Camera base = scene.camera ? render::Camera::fromScene(*scene.camera) : render::frameBounds(frame.bounds, aspect);
  opt.camera = chooseCamera(s, base);
  render::RenderResult result;
  if (opt.tracer == render::TracerKind::Vdb) {
    Stopwatch clock;
    grid::SampleOptions so;
    try {
      so = grid::sampleOptionsFor(program, scene.bounds, s.sampling.voxelSize, s.sampling.resolution, s.sampling.halfWidth);
    } catch (const Error& e) {
      throw e.inFile(scene.sourceName);
    }
    grid::LevelSet ls = grid::sample(program, so);
    r.sampleSeconds = clock.seconds();
    r.voxelSize = so.voxelSize;
    if (!frame.bounds.finite()) frame.bounds = so.boundsWS;
    result = render::renderLevelSet(ls, frame, opt, &program);
  } else {
    result = render::renderProgram(program, frame, opt);
  }
  r.options = opt;
  r.stats = result.stats;
  return result;
}

render::RenderResult renderLevelSet(const grid::LevelSet& ls, const RenderSettings& s, RenderReport* report) {
  validateRenderSettings(s);
  ThreadLimit limit(s.threads);
  RenderReport local;
  RenderReport& r = report ? *report : local;
  render::RenderOptions opt = s.options;
  opt.tracer = s.tracer.value_or(render::TracerKind::Vdb);
  if (opt.tracer != render::TracerKind::Vdb)
    throwOptionError("tracer", std::string(render::tracerName(opt.tracer)) +
                                   ": a level set is rendered with the vdb tracer");
  Aabb b = ls.activeBoundsWS();
  if (!b.empty()) b = Aabb{b.min + Vec3(ls.background()), b.max - Vec3(ls.background())};
  const double aspect = double(opt.width) / double(opt.height);
  opt.camera = chooseCamera(s, render::frameBounds(b, aspect));
  r.voxelSize = ls.voxelSize();
  render::SceneFrame frame;  // bounds from the level set
  render::RenderResult result = render::renderLevelSet(ls, frame, opt);
  r.options = opt;
  r.stats = result.stats;
  return result;
}

RenderReport renderToFile(const std::string& inputPath, const std::string& outputPath, const RenderSettings& s) {
  Stopwatch total;
  validateRenderSettings(s);
  if (!hasExtension(outputPath, ".png"))
    throw Error(ErrorKind::InvalidInput, outputPath + ": expected an output path ending in .png");
  checkWritableTarget(outputPath);
  if (!s.heatmap.empty()) checkWritableTarget(s.heatmap);
  if (isLevelSetPath(inputPath) && s.tracer && *s.tracer != render::TracerKind::Vdb)
    throwOptionError("tracer", std::string(render::tracerName(*s.tracer)) + ": a level set is rendered with the vdb tracer");
  const char* sampling = s.sampling.voxelSize ? "voxel_size" : s.sampling.resolution ? "resolution" : nullptr;
  if (sampling && isLevelSetPath(inputPath))
    throwOptionError(sampling, "does not apply to a level set input (the level set has its own voxel size)");
  if (sampling && !(s.tracer && *s.tracer == render::TracerKind::Vdb))
    throwOptionError(sampling, "applies to tracer vdb only (it samples the scene into a level set); the other tracers "
                               "evaluate the SDF itself");
  RenderReport r;
  r.output = outputPath;
  r.heatmap = s.heatmap;
  render::RenderResult result = isLevelSetPath(inputPath) ? renderLevelSet(grid::readVdb(inputPath), s, &r)
                                                          : renderScene(loadScene(inputPath), s, &r);
  render::writePng(result.image, outputPath, r.options.transparent);
  if (!s.heatmap.empty()) {
    double top = s.heatmapMax;
    if (!(top > 0)) {
      for (float v : result.steps) top = std::max(top, double(v));
      top = std::max(1.0, std::ceil(top));
    }
    r.heatmapMax = top;
    render::Image heat = render::heatmapImage(result.steps, r.options.width, r.options.height, top, "steps");
    render::writePng(heat, s.heatmap, false);
  }
  r.totalSeconds = total.seconds();
  return r;
}

std::string toJson(const RenderReport& r) {
  using Json = nlohmann::ordered_json;
  const render::TraceStats& st = r.stats;
  const render::Camera& c = r.options.camera;
  Json report{{"output", r.output},
              {"tracer", render::tracerName(r.options.tracer)},
              {"width", r.options.width},
              {"height", r.options.height},
              {"samples", r.options.samples},
              {"rays", st.rays},
              {"hits", st.hits},
              {"mean_steps", st.meanSteps()},
              {"max_steps", st.maxSteps},
              {"sdf_evaluations", st.sdfEvaluations()},
              {"trace_evaluations", st.traceEvaluations},
              {"shading_evaluations", st.shadingEvaluations},
              {"lipschitz_queries", st.lipschitzQueries},
              {"cones", render::usesCones(r.options.tracer, r.options.march)},
              {"cone_evaluations", st.coneEvaluations},
              {"region_instructions", st.regionInstructions},
              {"seconds", st.seconds},
              {"mrays_per_s", st.mraysPerSecond()},
              {"camera", Json{{"eye", {c.eye.x, c.eye.y, c.eye.z}},
                              {"target", {c.target.x, c.target.y, c.target.z}},
                              {"up", {c.up.x, c.up.y, c.up.z}},
                              {"fov", c.fovDegrees}}},
              {"heatmap", r.heatmap.empty() ? Json(nullptr) : Json(r.heatmap)},
              {"heatmap_max", r.heatmap.empty() ? Json(nullptr) : Json(r.heatmapMax)},
              {"voxel_size", r.voxelSize && *r.voxelSize > 0 ? Json(*r.voxelSize) : Json(nullptr)},
              {"sample_seconds", r.sampleSeconds},
              {"total_seconds", r.totalSeconds}};
  return report.dump(2);
}

}  // namespace sdfkit
