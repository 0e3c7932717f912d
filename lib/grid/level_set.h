#pragma once
// Sampling an SDF program into a sparse narrow-band level set (an OpenVDB FloatGrid of
// class GRID_LEVEL_SET, kept behind this interface), and .vdb files.
//
// Guarantees of sample():
//  - every voxel whose centre is within half_width voxels of the surface (|d| < band,
//    band = half_width * voxel_size) is active and holds the SDF value at its centre;
//  - every other voxel is inactive and holds +background or -background with the sign
//    of the SDF (inside regions are stored as negative tiles, not flood-filled guesses);
//  - the field is clipped to the sampling bounds (max(d, box(bounds))), so the zero
//    surface is always closed, even for scenes that reach beyond the bounds;
//  - the result does not depend on the number of threads.
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "core/math.h"
#include "core/versions.h"
#include "eval/program.h"

namespace sdfkit::grid {

/// A box of voxel indices, both ends included; voxel (i, j, k) has its centre at (i, j, k) * voxel size.
struct IndexBox {
  std::array<int, 3> min{}, max{};
};

struct SampleOptions {
  double voxelSize = 0.0;   ///< world units; > 0
  double halfWidth = 3.0;   ///< narrow-band half width in voxels
  Aabb boundsWS;            ///< sampling bounds, world space, finite
  bool dense = false;       ///< baseline mode: evaluate every voxel of the bounds (benchmarks, tests)
  bool prune = true;        ///< specialise large programs per 128^3 block and per leaf (eval/prune.h)
  std::string gridName = "sdf";
  /// Tiles: sample only the nodes that overlap this index box (the grid of the whole bounds,
  /// restricted). Leaves stay whole, so the grid covers the box rounded out to leaves, and every
  /// leaf it has holds the same values as in the unrestricted grid (all decisions use global
  /// voxel coordinates and the whole bounds' clip). Unset: the whole bounds.
  std::optional<IndexBox> restrictIndex;
};

struct SampleStats {
  uint64_t sdfEvaluations = 0;  ///< point evaluations made (block centres + voxels)
  uint64_t leafNodes = 0;       ///< leaves kept in the grid
  uint64_t leavesEvaluated = 0; ///< leaves whose 512 voxels were evaluated
  uint64_t insideTiles = 0;     ///< interior tiles written (all levels)
  uint64_t activeVoxels = 0;
  uint64_t denseVoxels = 0;     ///< voxels of the index box (--dense evaluates the whole leaves over it: more)
  double meanInstructionsPerLeaf = 0.0;  ///< after pruning (0 when pruning was not used)
  double seconds = 0.0;
};

/// A sparse level set. Cheap to copy (shared, immutable after creation).
class LevelSet {
 public:
  struct Impl;
  LevelSet();
  explicit LevelSet(std::shared_ptr<Impl> impl);

  double voxelSize() const;
  double background() const;
  uint64_t activeVoxelCount() const;
  uint64_t leafCount() const;
  size_t memoryBytes() const;
  /// World-space box of the active voxels' centres.
  Aabb activeBoundsWS() const;
  /// Trilinearly interpolated value at a world-space point (thread-safe, slow path).
  double sampleWS(const Vec3& pointWS) const;
  /// Trilinearly interpolated values at n world-space points (one cached accessor per
  /// call: much faster than n sampleWS() calls). Thread-safe; out[i] depends only on p[i].
  void sampleWS(const Vec3* pointsWS, size_t n, double* out) const;
  std::string name() const;

  const std::shared_ptr<Impl>& impl() const { return impl_; }

 private:
  std::shared_ptr<Impl> impl_;
};

/// Sparse sampling (see guarantees above). Work follows the surface: OpenVDB's node
/// hierarchy (4096^3 -> 128^3 -> 8^3 voxels) is descended from the bounds and a node is
/// skipped when |d(centre)| / L exceeds its half-diagonal plus the band.
LevelSet sample(const eval::Program& program, const SampleOptions& options, SampleStats* stats = nullptr);

/// Voxel size from either a voxel size or a resolution (cells along the longest axis of
/// `bounds`). Throws Error(InvalidInput) when neither or both are given or values are bad.
double resolveVoxelSize(const Aabb& bounds, std::optional<double> voxelSize, std::optional<int> resolution);

/// The world bounds to sample: the scene's bounds when given, else the program's node
/// bounds grown by (half_width + 2) voxels. Throws when the result is not finite.
Aabb samplingBounds(const eval::Program& program, const std::optional<Aabb>& sceneBounds,
                    std::optional<double> voxelSize, std::optional<int> resolution, double halfWidth,
                    double* voxelSizeOut);

/// The smallest voxel size an OpenVDB grid can have: its transform refuses a voxel volume below
/// 3e-15 (an ArithmeticError "Non-zero scale values required"), that is an edge of 1.4423e-5.
constexpr double kMinVoxelSize = 1.45e-5;
/// Throws Error(InvalidInput) naming `option` when voxelSize is below kMinVoxelSize, saying
/// what to do (scale the scene up, or a coarser voxel).
void checkVoxelSize(double voxelSize, const char* option = "voxel_size");

/// Options for sampling `program` at a voxel size (or resolution) over samplingBounds(), with
/// the checks every caller needs: half width in [1, 64] voxels, a voxel size OpenVDB accepts
/// (checkVoxelSize) and a grid of at most 1e13 cells.
/// Throws Error(InvalidInput) naming the option.
SampleOptions sampleOptionsFor(const eval::Program& program, const std::optional<Aabb>& sceneBounds,
                               std::optional<double> voxelSize, std::optional<int> resolution, double halfWidth = 3.0);

/// The index box of the voxels sample() covers for these bounds (floor of min / h to ceil of max / h).
IndexBox indexBoxOf(const Aabb& boundsWS, double voxelSize);

/// Writes the level set as a .vdb file (atomically). Calls openvdb::initialize(). The grid
/// carries metadata (what `vdb_print -l` lists): sdfkit_version, sdfkit_voxel_size and, when
/// `source` is not empty, sdfkit_source (the scene or mesh file name, without its folder, so
/// that the bytes do not depend on where the input lies). No time stamps: same grid, same bytes.
void writeVdb(const LevelSet& levelSet, const std::string& path, const std::string& source = "");
/// OpenVDB and TBB, as this module was compiled with them.
std::vector<LibraryVersion> libraryVersions();
/// Reads the first FloatGrid level set of a .vdb file. Throws Error on failure.
LevelSet readVdb(const std::string& path);

/// d = max(d, box(p)) for n world points, in float: how sample() clips the field to its bounds.
/// The meshers refine on the same clipped field through this function (same bytes).
void clipToBox(const Aabb& boundsWS, const float* x, const float* y, const float* z, size_t n, float* d);

}  // namespace sdfkit::grid
