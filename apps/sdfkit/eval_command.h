#pragma once
// sdfkit eval: distances (and gradients, materials) at given or random points. No CLI11 here.
#include <cstdint>
#include <iosfwd>
#include <string>

namespace sdfkit::app {

struct EvalArgs {
  std::string input;          ///< scene file (.json) or mesh file
  std::string points;         ///< file of "x y z" / "x,y,z" lines, "-" for stdin; empty with random > 0
  uint64_t random = 0;        ///< number of random points in the scene's bounds (instead of --points)
  uint64_t seed = 1;          ///< seed of the random points
  bool gradient = false;      ///< add the analytic gradient
  bool material = false;      ///< add the dominant material name
  std::string format = "csv";  ///< csv | json
  double nearSurface = 0.0;    ///< with random: share nearFraction of the points near the surface, offsets N(0, s^2)
  double nearFraction = 0.5;
  std::string output;          ///< with random: write the training set (.csv or .npy) here instead of stdout
};

/// Prints one line per point (csv: header then x,y,z,d[,gx,gy,gz][,material]; json: one object
/// per line). Throws Error(InvalidInput) naming the line of a bad point.
int runEval(const EvalArgs& args, std::istream& stdinStream, std::ostream& out);

}  // namespace sdfkit::app
