// Sequences of frames along a camera path, with temporal reuse (render_job.h).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/process.h"
#include "eval/interval.h"
#include "pipeline/render_job.h"
#include "render/camera_path.h"

namespace sdfkit {

namespace {

using Json = nlohmann::json;

[[noreturn]] void pathError(const std::string& source, const std::string& where, const std::string& what) {
  throw Error(ErrorKind::InvalidInput, source + ": " + where + ": " + what);
}

Vec3 readVec3(const Json& j, const std::string& source, const std::string& where) {
  if (!j.is_array() || j.size() != 3) pathError(source, where, "expected three numbers [x, y, z]");
  Vec3 v;
  for (int a = 0; a < 3; ++a) {
    if (!j[size_t(a)].is_number()) pathError(source, where, "expected three numbers [x, y, z]");
    v[a] = j[size_t(a)].get<double>();
    if (!std::isfinite(v[a])) pathError(source, where, "expected finite numbers");
  }
  return v;
}

/// The position of the single integer conversion of a frame pattern: {start, length}, or
/// {npos, 0} when there is none. Throws about "output" for anything else.
std::pair<size_t, size_t> findConversion(const std::string& pattern) {
  size_t at = std::string::npos, len = 0;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') continue;
    if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
      ++i;
      continue;
    }
    size_t j = i + 1;
    if (j < pattern.size() && pattern[j] == '0') ++j;
    while (j < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[j]))) ++j;
    if (j >= pattern.size() || pattern[j] != 'd' || j - i > 4)
      throwOptionError("output", pattern + ": expected one frame number conversion such as %d or %04d, got '" +
                                     pattern.substr(i, std::min<size_t>(j + 1, pattern.size()) - i) + "'");
    if (at != std::string::npos)
      throwOptionError("output", pattern + ": expected one frame number conversion (%d, %04d), found more than one");
    at = i;
    len = j + 1 - i;
    i = j;
  }
  return {at, len};
}

/// What both renderers of a sequence share: the tracer, the cameras, the field.
struct Frames {
  render::RenderOptions options;
  std::vector<render::Camera> cameras;
  render::SceneFrame frame;
};

std::vector<render::Camera> camerasFor(const SequenceSettings& s, const render::Camera& base, const Aabb& bounds) {
  if (!s.path.empty()) return render::interpolateCameras(s.path, s.frames);
  render::Camera start = s.render.camera ? render::parseCamera(*s.render.camera, base) : base;
  start.validate();
  Vec3 centre = bounds.finite() && !bounds.empty() ? bounds.center() : start.target;
  return render::orbitCameras(start, centre, s.orbitDegrees.value_or(0.0), s.frames);
}

/// Channel differences and hit mismatches of a frame against its no-reuse render.
void compareFrames(const render::RenderResult& a, const render::SurfaceBuffer& ha, const render::RenderResult& b,
                   const render::SurfaceBuffer& hb, FrameReport& f) {
  f.baseline = b.stats;
  int worst = 0;
  size_t within = 0;
  const size_t n = a.image.rgba.size() / 4;
  for (size_t i = 0; i < n; ++i) {
    int d = 0;
    for (int c = 0; c < 4; ++c) d = std::max(d, std::abs(int(a.image.rgba[4 * i + size_t(c)]) - int(b.image.rgba[4 * i + size_t(c)])));
    worst = std::max(worst, d);
    within += d <= 1;
  }
  f.maxDifference = worst;
  f.fractionWithin1 = n ? double(within) / double(n) : 1.0;
  f.hitMismatches = 0;
  for (size_t i = 0; i < ha.hit.size() && i < hb.hit.size(); ++i) f.hitMismatches += ha.hit[i] != hb.hit[i];
}

/// The loop over frames: render(options, reuse) renders one frame.
template <typename RenderFn>
SequenceReport runFrames(const SequenceSettings& s, const Frames& fr, bool canReuse, RenderFn&& renderFrame,
                         const std::function<void(int, const render::RenderResult&)>& onFrame) {
  SequenceReport rep;
  rep.options = fr.options;
  rep.options.camera = fr.cameras.front();
  rep.reuse = s.reuse && canReuse;
  render::SurfaceBuffer prev, cur, base;
  for (int i = 0; i < int(fr.cameras.size()); ++i) {
    render::RenderOptions opt = fr.options;
    opt.camera = fr.cameras[size_t(i)];
    render::FrameReuse reuse;
    reuse.previous = rep.reuse && i > 0 ? &prev : nullptr;
    reuse.keep = rep.reuse || s.compare ? &cur : nullptr;
    render::RenderResult result = renderFrame(opt, reuse);
    FrameReport f;
    f.camera = opt.camera;
    f.stats = result.stats;
    const double rays = double(std::max<uint64_t>(1, result.stats.rays));
    f.reusedFraction = double(result.stats.reusedRays) / rays;
    f.missFraction = double(result.stats.certifiedMisses) / rays;
    if (s.compare) {
      render::FrameReuse none;
      none.keep = &base;
      render::RenderResult b = renderFrame(opt, none);
      compareFrames(result, cur, b, base, f);
    }
    rep.frames.push_back(f);
    if (onFrame) onFrame(i, result);
    std::swap(prev, cur);
  }
  return rep;
}

}  // namespace

std::vector<render::Camera> parseCameraPath(const std::string& text, const std::string& source) {
  Json j;
  try {
    j = Json::parse(text);
  } catch (const Json::parse_error& e) {
    throw Error(ErrorKind::InvalidInput, source + ": byte " + std::to_string(e.byte) + ": expected JSON (" + e.what() + ")");
  }
  std::string prefix;
  if (j.is_object()) {
    if (!j.contains("cameras")) pathError(source, "(root)", "expected a list of cameras or an object with \"cameras\"");
    j = j["cameras"];
    prefix = "cameras";
  }
  if (!j.is_array() || j.empty()) pathError(source, prefix.empty() ? "(root)" : prefix, "expected a non-empty list of cameras");
  std::vector<render::Camera> keys;
  for (size_t i = 0; i < j.size(); ++i) {
    const std::string at = prefix + "[" + std::to_string(i) + "]";
    const Json& c = j[i];
    if (!c.is_object()) pathError(source, at, "expected a camera {\"eye\": [x,y,z], \"target\": [x,y,z], ...}");
    for (auto it = c.begin(); it != c.end(); ++it)
      if (it.key() != "eye" && it.key() != "target" && it.key() != "up" && it.key() != "fov")
        pathError(source, at + "." + it.key(), "unknown key; expected eye, target, up, fov");
    if (!c.contains("eye") || !c.contains("target")) pathError(source, at, "expected \"eye\" and \"target\"");
    render::Camera k;
    k.eye = readVec3(c["eye"], source, at + ".eye");
    k.target = readVec3(c["target"], source, at + ".target");
    if (c.contains("up")) k.up = readVec3(c["up"], source, at + ".up");
    if (c.contains("fov")) {
      if (!c["fov"].is_number()) pathError(source, at + ".fov", "expected a number of degrees");
      k.fovDegrees = c["fov"].get<double>();
    }
    try {
      k.validate();
    } catch (const Error& e) {
      pathError(source, at, e.what());
    }
    keys.push_back(k);
  }
  return keys;
}

std::vector<render::Camera> readCameraPath(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorKind::Io, path + ": cannot read the camera path");
  std::stringstream ss;
  ss << in.rdbuf();
  return parseCameraPath(ss.str(), path);
}

std::string framePath(const std::string& pattern, int frame, int frames) {
  auto [at, len] = findConversion(pattern);
  if (at == std::string::npos) {
    if (frames > 1)
      throwOptionError("output", pattern + ": expected a frame pattern with %d (e.g. frames/%04d.png) for " +
                                     std::to_string(frames) + " frames");
    std::string out;
    for (size_t i = 0; i < pattern.size(); ++i) {  // "%%" -> "%"
      out += pattern[i];
      if (pattern[i] == '%' && i + 1 < pattern.size() && pattern[i + 1] == '%') ++i;
    }
    return out;
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, pattern.substr(at, len).c_str(), frame);
  std::string out;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (i == at) {
      out += buf;
      i += len - 1;
      continue;
    }
    out += pattern[i];
    if (pattern[i] == '%' && i + 1 < pattern.size() && pattern[i + 1] == '%') ++i;
  }
  return out;
}

void validateSequenceSettings(const SequenceSettings& s) {
  validateRenderSettings(s.render);
  if (s.frames < 1 || s.frames > 100000) throwOptionError("frames", "expected an integer in [1, 100000]");
  if (s.orbitDegrees && !s.path.empty()) throwOptionError("orbit", "expected either an orbit or a path, not both");
  if (s.orbitDegrees) render::checkOrbitDegrees(*s.orbitDegrees);
  if (!s.path.empty() && s.render.camera) throwOptionError("camera", "does not combine with a path (the path gives the cameras)");
  if (s.frames > 1 && !s.orbitDegrees && s.path.empty())
    throwOptionError("frames", std::to_string(s.frames) + " frames need a camera path: an orbit (degrees per frame) or a path of cameras");
  if (s.frames > 1 && !s.render.heatmap.empty()) throwOptionError("heatmap", "is written for single frames only");
}

SequenceReport renderSequence(const Scene& scene, const SequenceSettings& s,
                              const std::function<void(int, const render::RenderResult&)>& onFrame) {
  validateSequenceSettings(s);
  Stopwatch total;
  ThreadLimit limit(s.render.threads);
  Frames fr;
  fr.options = s.render.options;
  fr.options.tracer = s.render.tracer.value_or(render::TracerKind::Sphere);
  eval::Program program = eval::compile(scene);
  fr.frame.bounds = scene.bounds ? *scene.bounds : program.bounds();
  const double aspect = double(fr.options.width) / double(fr.options.height);
  render::Camera base = scene.camera ? render::Camera::fromScene(*scene.camera) : render::frameBounds(fr.frame.bounds, aspect);
  fr.cameras = camerasFor(s, base, fr.frame.bounds);
  SequenceReport rep;
  const bool certifiable = eval::LocalBounds(program).complete();
  if (fr.options.tracer == render::TracerKind::Vdb) {
    Stopwatch clock;
    grid::SampleOptions so;
    try {
      so = grid::sampleOptionsFor(program, scene.bounds, s.render.sampling.voxelSize, s.render.sampling.resolution,
                                  s.render.sampling.halfWidth);
    } catch (const Error& e) {
      throw e.inFile(scene.sourceName);
    }
    grid::LevelSet ls = grid::sample(program, so);
    const double sampleSeconds = clock.seconds();
    if (!fr.frame.bounds.finite()) fr.frame.bounds = so.boundsWS;
    rep = runFrames(s, fr, certifiable, [&](const render::RenderOptions& opt, render::FrameReuse reuse) {
      reuse.certifier = &program;
      reuse.voxelSize = so.voxelSize;
      return render::renderLevelSet(ls, fr.frame, opt, &program, reuse);
    }, onFrame);
    rep.sampleSeconds = sampleSeconds;
    rep.voxelSize = so.voxelSize;
  } else {
    rep = runFrames(s, fr, certifiable, [&](const render::RenderOptions& opt, const render::FrameReuse& reuse) {
      return render::renderProgram(program, fr.frame, opt, reuse);
    }, onFrame);
  }
  if (s.reuse && !certifiable)
    rep.reuseNote = "the scene holds nodes that eval::LocalBounds does not bound: no skipped segment can be certified, "
                    "every ray is marched";
  rep.totalSeconds = total.seconds();
  return rep;
}

SequenceReport renderSequence(const grid::LevelSet& ls, const SequenceSettings& s,
                              const std::function<void(int, const render::RenderResult&)>& onFrame) {
  validateSequenceSettings(s);
  Stopwatch total;
  ThreadLimit limit(s.render.threads);
  Frames fr;
  fr.options = s.render.options;
  fr.options.tracer = s.render.tracer.value_or(render::TracerKind::Vdb);
  if (fr.options.tracer != render::TracerKind::Vdb)
    throwOptionError("tracer", std::string(render::tracerName(fr.options.tracer)) + ": a level set is rendered with the vdb tracer");
  Aabb b = ls.activeBoundsWS();
  if (!b.empty()) b = Aabb{b.min + Vec3(ls.background()), b.max - Vec3(ls.background())};
  const double aspect = double(fr.options.width) / double(fr.options.height);
  fr.cameras = camerasFor(s, render::frameBounds(b, aspect), b);
  SequenceReport rep = runFrames(s, fr, false, [&](const render::RenderOptions& opt, const render::FrameReuse& reuse) {
    return render::renderLevelSet(ls, fr.frame, opt, nullptr, reuse);
  }, onFrame);
  if (s.reuse) rep.reuseNote = "a level set file has no program to certify skipped segments: every ray is marched";
  rep.voxelSize = ls.voxelSize();
  rep.totalSeconds = total.seconds();
  return rep;
}

SequenceReport renderSequenceToFiles(const std::string& inputPath, const std::string& pattern, const SequenceSettings& s) {
  Stopwatch total;
  validateSequenceSettings(s);
  const std::string first = framePath(pattern, 0, s.frames);  // checks the pattern
  if (!hasExtension(first, ".png")) throw Error(ErrorKind::InvalidInput, pattern + ": expected an output path ending in .png");
  checkWritableTarget(first);
  {  // every folder the frames go to, before any work
    std::string lastFolder = first.substr(0, first.find_last_of('/') + 1);
    for (int i = 1; i < s.frames; ++i) {
      const std::string f = framePath(pattern, i, s.frames);
      const std::string folder = f.substr(0, f.find_last_of('/') + 1);
      if (folder != lastFolder) checkWritableTarget(f), lastFolder = folder;
    }
  }
  if (isLevelSetPath(inputPath) && s.render.tracer && *s.render.tracer != render::TracerKind::Vdb)
    throwOptionError("tracer", std::string(render::tracerName(*s.render.tracer)) + ": a level set is rendered with the vdb tracer");
  const char* sampling = s.render.sampling.voxelSize ? "voxel_size" : s.render.sampling.resolution ? "resolution" : nullptr;
  if (sampling && isLevelSetPath(inputPath))
    throwOptionError(sampling, "does not apply to a level set input (the level set has its own voxel size)");
  if (sampling && !(s.render.tracer && *s.render.tracer == render::TracerKind::Vdb))
    throwOptionError(sampling, "applies to tracer vdb only (it samples the scene into a level set)");
  std::vector<std::string> outputs;
  bool transparent = s.render.options.transparent;
  auto write = [&](int i, const render::RenderResult& r) {
    outputs.push_back(framePath(pattern, i, s.frames));
    render::writePng(r.image, outputs.back(), transparent);
  };
  SequenceReport rep = isLevelSetPath(inputPath) ? renderSequence(grid::readVdb(inputPath), s, write)
                                                 : renderSequence(loadScene(inputPath), s, write);
  for (size_t i = 0; i < rep.frames.size() && i < outputs.size(); ++i) rep.frames[i].output = outputs[i];
  rep.totalSeconds = total.seconds();
  return rep;
}

std::string toJson(const SequenceReport& r) {
  using OJson = nlohmann::ordered_json;
  auto stats = [](const render::TraceStats& st) {
    return OJson{{"hits", st.hits},
                 {"mean_steps", st.meanSteps()},
                 {"trace_evaluations", st.traceEvaluations},
                 {"shading_evaluations", st.shadingEvaluations},
                 {"seconds", st.seconds}};
  };
  OJson frames = OJson::array();
  uint64_t evalsReuse = 0, evalsBase = 0, queries = 0;
  double worstWithin = 1.0;
  int worstDiff = 0;
  uint64_t mismatches = 0;
  for (const FrameReport& f : r.frames) {
    OJson j{{"output", f.output},
            {"eye", {f.camera.eye.x, f.camera.eye.y, f.camera.eye.z}},
            {"target", {f.camera.target.x, f.camera.target.y, f.camera.target.z}},
            {"trace_evaluations", f.stats.traceEvaluations},
            {"mean_steps", f.stats.meanSteps()},
            {"hits", f.stats.hits},
            {"reused_fraction", f.reusedFraction},
            {"certified_miss_fraction", f.missFraction},
            {"reuse_queries", f.stats.reuseQueries},
            {"cone_evaluations", f.stats.coneEvaluations},
            {"seconds", f.stats.seconds}};
    evalsReuse += f.stats.traceEvaluations;
    queries += f.stats.reuseQueries;
    if (f.baseline) {
      j["no_reuse"] = stats(*f.baseline);
      j["max_difference"] = f.maxDifference;
      j["fraction_within_1"] = f.fractionWithin1;
      j["hit_mismatches"] = f.hitMismatches;
      evalsBase += f.baseline->traceEvaluations;
      worstWithin = std::min(worstWithin, f.fractionWithin1);
      worstDiff = std::max(worstDiff, f.maxDifference);
      mismatches += f.hitMismatches;
    }
    frames.push_back(j);
  }
  const bool compared = !r.frames.empty() && r.frames.front().baseline.has_value();
  OJson report{{"tracer", render::tracerName(r.options.tracer)},
               {"width", r.options.width},
               {"height", r.options.height},
               {"samples", r.options.samples},
               {"frames", r.frames.size()},
               {"reuse", r.reuse},
               {"reuse_note", r.reuseNote.empty() ? OJson(nullptr) : OJson(r.reuseNote)},
               {"trace_evaluations", evalsReuse},
               {"reuse_queries", queries},
               {"no_reuse_trace_evaluations", compared ? OJson(evalsBase) : OJson(nullptr)},
               {"max_difference", compared ? OJson(worstDiff) : OJson(nullptr)},
               {"min_fraction_within_1", compared ? OJson(worstWithin) : OJson(nullptr)},
               {"hit_mismatches", compared ? OJson(mismatches) : OJson(nullptr)},
               {"voxel_size", r.voxelSize ? OJson(*r.voxelSize) : OJson(nullptr)},
               {"sample_seconds", r.sampleSeconds},
               {"total_seconds", r.totalSeconds},
               {"per_frame", frames}};
  return report.dump(2);
}

}  // namespace sdfkit
