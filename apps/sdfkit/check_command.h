#pragma once
// `sdfkit check A [B]`: measures scenes, level sets and meshes against each other
// (docs/validation.md). Free of CLI parsing: main.cpp fills CheckArgs.
#include <cstdint>
#include <optional>
#include <string>

namespace sdfkit::app {

struct CheckArgs {
  std::string a;                     ///< scene (.json), level set (.vdb) or mesh (.glb .gltf .obj .ply .stl .off)
  std::string b;                     ///< same kinds; empty: topology report of the mesh A only
  size_t samples = 100000;           ///< points per measured direction (and in the band)
  uint64_t seed = 1;
  std::string band;                  ///< band half width: "" (default), "0.02" (world) or "3vox"
  std::string maxError;              ///< "" (no gate), "0.01" (world) or "0.5vox"
  std::optional<double> voxelSize;   ///< voxel size for the figures in voxels
  std::optional<int> resolution;     ///< or: voxel size as `sdfkit mesh --resolution N` derives it from the scene
  bool selfIntersections = true;     ///< count self-intersecting triangle pairs
  int threads = 0;
  bool json = false;
};

/// Returns 0 when the measurements were made (and are within --max-error), 1 when the
/// Hausdorff estimate exceeds --max-error. Throws sdfkit::Error on bad input (exit code 2).
int runCheck(const CheckArgs& args);

}  // namespace sdfkit::app
