#pragma once
// Validation as one library call: distances (both ways, Hausdorff, signed band) and topology
// between scenes, level sets and meshes, measured with CGAL (validate/validate.h).
#include <cstdint>
#include <optional>
#include <string>

#include "pipeline/pipeline.h"
#include "validate/validate.h"

namespace sdfkit {

struct CheckOptions {
  size_t samples = 100000;          ///< "samples": points per measured direction, in [1, 1e8]
  uint64_t seed = 1;                ///< "seed"
  std::optional<Length> band;       ///< "band": half width of the signed comparison (> 0)
  std::optional<Length> maxError;   ///< "max_error": the check fails above this Hausdorff distance
  std::optional<double> voxelSize;  ///< "voxel_size": for figures in voxels
  std::optional<int> resolution;    ///< "resolution": voxel size as meshing at N derives it from the scene
  bool selfIntersections = true;    ///< "self_intersections": count intersecting triangle pairs
  int threads = 0;                  ///< "threads"
  sdf::CustomResolver functions;    ///< custom functions of scene inputs (sdf/custom.h); none by default
};

/// One loaded input of a check.
struct CheckInput {
  enum class Kind { Scene, LevelSet, Mesh };
  Kind kind = Kind::Mesh;
  std::string path;
  bool exact = false;               ///< scene: exact SDF
  double lipschitz = 1.0;           ///< scene
  bool clippedToBounds = false;     ///< scene: has bounds
  double voxelSize = 0.0;           ///< level set
  double background = 0.0;          ///< level set
  uint64_t activeVoxels = 0;        ///< level set
  size_t triangles = 0, vertices = 0;  ///< mesh
  const char* kindName() const;     ///< "scene", "level_set" or "mesh"
};

struct CheckReport {
  CheckInput a;
  std::optional<CheckInput> b;
  CheckOptions options;
  std::optional<double> voxelSize;
  std::string voxelSource;                          ///< "option", "resolution", "level_set" or ""
  std::optional<validate::Comparison> comparison;   ///< with two inputs
  std::optional<validate::TopologyReport> topologyA, topologyB;  ///< of mesh inputs
  std::optional<double> limitWS;                    ///< max_error in world units
  bool passed = true;                               ///< Hausdorff within max_error (or no limit)
  double loadSeconds = 0.0, topologySeconds = 0.0, distanceSeconds = 0.0, totalSeconds = 0.0;
};

/// Measures `pathA` against `pathB` (or only the topology of mesh `pathA` when pathB is empty).
CheckReport check(const std::string& pathA, const std::string& pathB, const CheckOptions& options = {});

/// `maxErrorGiven` is the limit as the user wrote it (e.g. "0.5vox"), echoed in the report.
std::string toJson(const CheckReport& report, const std::string& maxErrorGiven);

}  // namespace sdfkit
