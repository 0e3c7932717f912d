#pragma once
// `sdfkit render`: ray marching of scenes and ray tracing of level sets (no CLI parsing).
#include <optional>
#include <string>

#include "commands.h"

namespace sdfkit::app {

struct RenderArgs {
  std::string input;   ///< scene (.json) or level set (.vdb)
  std::string output;  ///< .png
  int width = 640;
  int height = 360;
  std::optional<std::string> camera;  ///< "eye=x,y,z:target=x,y,z:up=x,y,z:fov=deg"
  std::optional<std::string> tracer;  ///< sphere | enhanced | segment | vdb (default: sphere, vdb for .vdb)
  int maxSteps = 256;
  double epsilon = 0.25;
  double omega = 1.6;
  int cones = 0;  ///< --cones (> 0) / --no-cones (< 0); 0: the tracer's default (on for enhanced)
  int samples = 1;
  bool shadows = false;
  bool ao = false;
  bool transparent = false;
  bool noFloor = false;
  bool noPrune = false;  ///< evaluate the whole program everywhere (baseline for region pruning)
  std::string heatmap;       ///< optional per-pixel step count image (.png)
  double heatmapMax = 0.0;   ///< top of the heatmap's colour scale (0: the image's maximum)
  ResolutionArgs res;        ///< --tracer vdb on a scene: how to sample it
  int threads = 0;
  bool json = false;
  int frames = 1;                     ///< sequences: number of frames
  std::optional<double> orbit;        ///< degrees per frame about the bounds' centre
  std::optional<std::string> path;    ///< cameras JSON
  bool reuse = true;                  ///< temporal reuse (--no-reuse: the baseline)
  bool compare = false;               ///< also render without reuse and report the differences
};

int runRender(const RenderArgs& args);

}  // namespace sdfkit::app
