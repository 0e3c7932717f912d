#pragma once
// Rendering as one library call: a scene (sphere, enhanced or segment tracing of its SDF, or
// OpenVDB ray tracing of its sampled level set) or a .vdb level set to a PNG image.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/pipeline.h"
#include "render/camera.h"
#include "render/image.h"
#include "render/tracer.h"

namespace sdfkit {

struct RenderSettings {
  /// Image size, tracer, marching, shading. `options.camera` is ignored: the camera is the
  /// scene's (else one framing the bounds), with `camera` applied over it.
  render::RenderOptions options;
  /// "camera": overrides over the default camera, "eye=x,y,z:target=x,y,z:up=x,y,z:fov=deg".
  std::optional<std::string> camera;
  /// "tracer"; default: sphere for scenes, vdb for level sets (which only the vdb tracer draws).
  std::optional<render::TracerKind> tracer;
  /// How a scene is sampled for the vdb tracer.
  SampleOptions sampling;
  std::string heatmap;       ///< "heatmap": also write the per-pixel step count (.png)
  double heatmapMax = 0.0;   ///< "heatmap_max": top of its scale in steps (0: the image's maximum)
  int threads = 0;           ///< "threads": 0 = all cores
};

struct RenderReport {
  std::string output;
  render::RenderOptions options;  ///< as rendered (camera and tracer resolved)
  render::TraceStats stats;
  std::string heatmap;
  double heatmapMax = 0.0;        ///< as used
  std::optional<double> voxelSize;
  double sampleSeconds = 0.0, totalSeconds = 0.0;
};

/// Checks the settings; throws Error about the first bad option.
void validateRenderSettings(const RenderSettings& settings);

/// Renders a scene (or, with the vdb tracer, its sampled level set).
render::RenderResult renderScene(const Scene& scene, const RenderSettings& settings, RenderReport* report = nullptr);
/// Renders a level set with OpenVDB's ray intersector.
render::RenderResult renderLevelSet(const grid::LevelSet& levelSet, const RenderSettings& settings,
                                    RenderReport* report = nullptr);
/// Scene (.json) or level set (.vdb) file -> PNG (and heatmap), written atomically. Fails
/// before any work when an output cannot be written.
RenderReport renderToFile(const std::string& inputPath, const std::string& outputPath, const RenderSettings& settings);

std::string toJson(const RenderReport& report);

// ---------------------------------------------------------------------------------------------
// Sequences (docs/rendering.md, "Sequences"): frames along a camera path, with temporal reuse.

struct SequenceSettings {
  /// Per-frame settings. `render.camera` applies over the scene's camera (or the one framing the
  /// bounds) to give the start of an orbit; it does not combine with a path.
  RenderSettings render;
  int frames = 1;                          ///< "frames", in [1, 100000]
  std::optional<double> orbitDegrees;      ///< "orbit": degrees per frame about the bounds' centre (+y axis)
  std::vector<render::Camera> path;        ///< "path": key cameras (linear interpolation); exclusive with orbit
  bool reuse = true;                       ///< "reuse": start rays at the previous frame's reprojected depth
  bool compare = false;                    ///< "compare": also render every frame without reuse and report the differences
};

struct FrameReport {
  std::string output;           ///< the file written (renderSequenceToFiles)
  render::Camera camera;
  render::TraceStats stats;     ///< as rendered (with reuse when on)
  double reusedFraction = 0.0;  ///< rays started at the reprojected depth, over all rays
  double missFraction = 0.0;    ///< rays certified to miss, over all rays
  /// With compare: the frame rendered without reuse, and how the two images differ.
  std::optional<render::TraceStats> baseline;
  int maxDifference = 0;            ///< largest difference of a channel (0..255)
  double fractionWithin1 = 1.0;     ///< pixels whose channels all differ by at most 1
  uint64_t hitMismatches = 0;       ///< rays that hit in one render and missed in the other
};

struct SequenceReport {
  render::RenderOptions options;  ///< as rendered (tracer resolved; camera of the first frame)
  bool reuse = false;             ///< reuse requested and possible
  std::string reuseNote;          ///< why reuse is off when it was asked for
  std::vector<FrameReport> frames;
  std::optional<double> voxelSize;
  double sampleSeconds = 0.0, totalSeconds = 0.0;
};

/// Reads a camera path: a JSON list of cameras, or an object {"cameras": [...]}, each
/// {"eye": [x,y,z], "target": [x,y,z], "up": [x,y,z] (default +y), "fov": degrees (default 45)}.
/// Throws Error naming the file and the JSON path of what is wrong.
std::vector<render::Camera> readCameraPath(const std::string& path);
/// Parses the same from JSON text; `sourceName` prefixes errors.
std::vector<render::Camera> parseCameraPath(const std::string& jsonText, const std::string& sourceName);

/// The file of frame i for a printf-style pattern with one integer conversion (%d, %04d, ...;
/// "%%" is a literal %). Throws Error(InvalidInput) about "output" when the pattern has no or
/// more than one conversion, or another conversion; a pattern without one is allowed only for
/// a single frame (then it is the path).
std::string framePath(const std::string& pattern, int frame, int frames);

/// Checks the settings; throws Error about the first bad option.
void validateSequenceSettings(const SequenceSettings& settings);

/// Renders the frames of a scene; onFrame(i, result) is called for each frame in order.
SequenceReport renderSequence(const Scene& scene, const SequenceSettings& settings,
                              const std::function<void(int, const render::RenderResult&)>& onFrame);
/// Renders the frames of a level set (no reuse: no program certifies skipped segments).
SequenceReport renderSequence(const grid::LevelSet& levelSet, const SequenceSettings& settings,
                              const std::function<void(int, const render::RenderResult&)>& onFrame);
/// Scene (.json) or level set (.vdb) -> one PNG per frame (framePath), each written atomically.
/// Every option and the output folder are checked before any work.
SequenceReport renderSequenceToFiles(const std::string& inputPath, const std::string& pattern,
                                     const SequenceSettings& settings);

std::string toJson(const SequenceReport& report);

}  // namespace sdfkit
