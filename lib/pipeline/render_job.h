#pragma once
// Rendering as one library call: a scene (sphere, enhanced or segment tracing of its SDF, or
// OpenVDB ray tracing of its sampled level set) or a .vdb level set to a PNG image.
#include <optional>
#include <string>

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

}  // namespace sdfkit
