// render: flags -> RenderSettings -> sdfkit::renderToFile -> printed report.
#include "render_command.h"

#include <cstdio>
#include <iostream>

#include "output_path.h"
#include "pipeline/render_job.h"

namespace sdfkit::app {

int runRender(const RenderArgs& a) {
  refuseOutputOverInput({a.output, a.heatmap}, {a.input});
  RenderSettings s;
  render::RenderOptions& opt = s.options;
  opt.width = a.width;
  opt.height = a.height;
  opt.march.maxSteps = a.maxSteps;
  opt.march.epsilon = a.epsilon;
  opt.march.omega = a.omega;
  if (a.cones != 0) opt.march.cones = a.cones > 0;
  opt.samples = a.samples;
  opt.shadows = a.shadows;
  opt.pruneRegions = !a.noPrune;
  opt.ao = a.ao;
  opt.transparent = a.transparent;
  opt.floor = !a.noFloor;
  s.camera = a.camera;
  if (a.tracer) s.tracer = render::parseTracer(*a.tracer);
  s.sampling.voxelSize = a.res.voxelSize;
  s.sampling.resolution = a.res.resolution;
  s.sampling.halfWidth = a.res.halfWidthOr(3.0);
  s.heatmap = a.heatmap;
  s.heatmapMax = a.heatmapMax;
  s.threads = a.threads;
  if (a.frames != 1 || a.orbit || a.path || a.compare) {
    SequenceSettings q;
    q.render = s;
    q.frames = a.frames;
    q.orbitDegrees = a.orbit;
    if (a.path) q.path = readCameraPath(*a.path);
    q.reuse = a.reuse;
    q.compare = a.compare;
    validateSequenceSettings(q);
    SequenceReport r = renderSequenceToFiles(a.input, a.output, q);
    if (a.json) {
      std::cout << toJson(r) << "\n";
      return 0;
    }
    uint64_t evals = 0, reused = 0, rays = 0;
    for (const FrameReport& f : r.frames) evals += f.stats.traceEvaluations, reused += f.stats.reusedRays, rays += f.stats.rays;
    std::printf("wrote %zu frames (%s ... %s): %dx%d, %s tracer, reuse %s, %.1f%% of rays reused, %llu trace evaluations, %.3f s\n",
                r.frames.size(), r.frames.front().output.c_str(), r.frames.back().output.c_str(), a.width, a.height,
                render::tracerName(r.options.tracer), r.reuse ? "on" : "off", rays ? 100.0 * double(reused) / double(rays) : 0.0,
                (unsigned long long)evals, r.totalSeconds);
    if (!r.reuseNote.empty()) std::printf("note: %s\n", r.reuseNote.c_str());
    return 0;
  }
  RenderReport r = renderToFile(a.input, a.output, s);
  if (a.json) {
    std::cout << toJson(r) << "\n";
    return 0;
  }
  const render::TraceStats& st = r.stats;
  std::printf("wrote %s: %dx%d, %s tracer, %llu rays, %llu hits, %.2f mean steps (max %llu), %llu SDF evaluations, %.3f s (%.2f Mrays/s)\n",
              a.output.c_str(), a.width, a.height, render::tracerName(r.options.tracer), (unsigned long long)st.rays,
              (unsigned long long)st.hits, st.meanSteps(), (unsigned long long)st.maxSteps,
              (unsigned long long)st.sdfEvaluations(), st.seconds, st.mraysPerSecond());
  return 0;
}

}  // namespace sdfkit::app
