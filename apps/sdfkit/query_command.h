#pragma once
// sdfkit query: closest points, ray casts, sphere sweeps and shape casts (pipeline/query_job.h).
// No CLI11 here.
#include <optional>
#include <string>

namespace sdfkit::app {

struct QueryArgs {
  std::string input;   ///< the static scene (.json)
  std::string kind;    ///< closest | raycast | sweep | shape-cast
  std::string other;   ///< shape-cast: the moving shape's scene (.json)
  std::string points, rays, sweeps, paths;  ///< query files (CSV)
  std::optional<double> sphere;             ///< sweep: radius (with from, to)
  std::string from, to;                     ///< "x,y,z"
  std::string rotation;                     ///< shape-cast: "ax,ay,az,degrees" at time 1
  std::string output;  ///< empty: stdout; else written atomically
  bool json = false;
  int threads = 0;
  std::optional<double> tolerance;
  std::optional<int> maxSteps;
  std::optional<double> timeTolerance;
  std::optional<size_t> maxCells;
  bool localBounds = false;
  bool stats = false;  ///< a summary line on stderr
};

int runQuery(const QueryArgs& args);

}  // namespace sdfkit::app
