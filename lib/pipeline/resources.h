#pragma once
// Resource limits: what a job will need, estimated before anything large is allocated, and the
// refusal of a job above the memory limit (ErrorKind::Resources, exit code 3 on the command line).
//
// The estimate (docs/reliability.md has its measured accuracy): a narrow band's active voxels
// grow with the surface area over the voxel size squared, so two coarse sampling passes of the
// same scene and band (64 and 128 voxels along the longest axis of the job's bounds) give the
// count and its growth; the count is extrapolated to the job's voxel size with the measured
// exponent, clamped to [2, 3] (2 for a resolved surface, up to 3 while thin features are still
// appearing). Triangles, leaves and peak memory follow from per-element costs measured on the
// example scenes (biased to overestimate). A job whose dense box is too small to matter skips
// the passes (the bound from the box alone fits).
//
// Thread safety: the functions may run concurrently.
#include <cstdint>
#include <optional>
#include <string>

#include "eval/program.h"
#include "grid/level_set.h"
#include "pipeline/pipeline.h"
#include "sdf/scene.h"

namespace sdfkit {

/// What a job is estimated to need.
struct ResourceEstimate {
  uint64_t activeVoxels = 0;  ///< narrow-band voxels of the grid
  uint64_t leaves = 0;        ///< 8^3 leaf nodes of the grid
  uint64_t triangles = 0;     ///< of the mesh (0 for a sampling job)
  double peakBytes = 0.0;     ///< peak resident memory of the process
  double voxelSize = 0.0;     ///< of the job
  bool coarsePasses = false;  ///< from the coarse passes (false: the bound of the dense box)
  /// The voxel size (world units) at which the estimate falls to the limit it was checked
  /// against, and the resolution along the longest axis that it corresponds to; 0 when unknown.
  double fittingVoxelSize = 0.0;
  int fittingResolution = 0;
};

/// 75% of the machine's physical memory, in bytes (the default "max_memory").
uint64_t defaultMaxMemory();

/// Estimates a mesh job of the scene (runs the coarse passes on a copy of the program, whose
/// evaluation counter is not touched). Throws Error about options as meshScene() does.
ResourceEstimate estimateMesh(const Scene& scene, const eval::Program& program, const MeshOptions& options);
/// Estimates a sampling job of the scene.
ResourceEstimate estimateSample(const Scene& scene, const eval::Program& program, const SampleOptions& options);
/// Estimates meshing a level set that is already in memory.
ResourceEstimate estimateMesh(const grid::LevelSet& levelSet, const MeshOptions& options);

/// Throws Error(ErrorKind::Resources) naming `what` (the input file, or "the job") with the
/// estimate, the limit and the voxel size that would fit, when estimate.peakBytes > limit.
void refuseAbove(const ResourceEstimate& estimate, uint64_t limit, const std::string& what);

/// "1.5 GB" (powers of 1024, as --max-memory reads them).
std::string formatBytes(double bytes);

}  // namespace sdfkit
