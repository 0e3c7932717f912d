#pragma once
// Tiled meshing (docs/scale-out.md): a mesh job cut into tiles on the global voxel lattice, each
// tile a job like any other, so that peak memory follows the tile and tiles can run anywhere
// (threads, a batch system's job array, MPI ranks).
//
// Guarantees:
//  - A tile samples the nodes of the whole job's grid that overlap its owned cells grown by a
//    margin (grid::SampleOptions::restrictIndex): every leaf it has holds the bytes the untiled
//    grid holds, so every vertex the mesher places near its owned region is computed from the
//    same data as in the untiled job.
//  - A triangle belongs to the tile whose owned world box (half-open, [cut_i h, cut_{i+1} h) per
//    axis, the outer tiles unbounded outwards) contains its centroid. Positions are bit-identical
//    on both sides of a cut, so every triangle of the untiled mesh belongs to exactly one tile.
//  - Welding the tiles by position (mergeTiles) gives the untiled mesh: the same triangles and the
//    same vertex positions, bit for bit, for dc and mc, and for vdb without adaptivity (vdb with
//    adaptivity > 0 merges cells across the cut differently and is refused). This holds while the
//    margin covers everything a vertex near the cut depends on (the mesher reads two cells; the
//    self-intersection repair moves vertices within a few cells of a pair); the default margin is
//    16 voxels, and the tests compare tilings with the untiled mesh on the example scenes.
//  - Tiles are not cleaned, welded or decimated (each would change vertices on the cuts
//    differently on the two sides): clean and weld apply to the merged single-file output only
//    (mergeTiles), and decimation is refused.
#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/pipeline.h"

namespace sdfkit {

struct TileOptions {
  std::optional<std::array<int, 3>> tiles;  ///< "tiles": tiles along x, y, z, each in [1, 1024]
  std::optional<int> tileSize;              ///< "tile_size": cells per tile side, >= 16
  int marginVoxels = 16;                    ///< "margin": voxels sampled beyond the owned cells, in [4, 256]
};

/// Checks the tile options without doing any work; throws Error about the option.
void validateTileOptions(const TileOptions& options, const MeshOptions& mesh);

/// One tile of a plan. `owned` counts cells by their lower voxel: the tile owns the cells
/// [owned.min, owned.max) per axis (max exclusive).
struct Tile {
  size_t index = 0;
  std::array<int, 3> cell{};  ///< position in the plan's counts (ix, iy, iz)
  grid::IndexBox owned;       ///< cells owned (max exclusive)
  grid::IndexBox sampled;     ///< voxels sampled: owned grown by the margin, within the lattice
  Aabb ownedWS;               ///< world box of the owned cells (finite; ownership uses it unbounded outwards)
};

/// The cut of a job into tiles: every process that makes the same plan gets the same tiles.
struct TilePlan {
  double voxelSize = 0.0;
  Aabb boundsWS;               ///< the whole job's sampling bounds (the field is clipped to them)
  grid::IndexBox lattice;      ///< the whole job's voxel index box
  std::array<int, 3> counts{1, 1, 1};
  std::array<std::vector<int>, 3> cuts;  ///< per axis counts + 1 voxel indices, first = lattice.min
  int marginVoxels = 16;
  MeshMethod method = MeshMethod::DualContouring;

  size_t size() const { return size_t(counts[0]) * size_t(counts[1]) * size_t(counts[2]); }
  /// Tiles are numbered x-major: index = (ix * ny + iy) * nz + iz. Throws Error when out of range.
  Tile tile(size_t index) const;
  /// True when the triangle with this centroid (world space) belongs to the tile.
  bool owns(const Tile& tile, const Vec3& centroidWS) const;
  /// A text that identifies the job (voxel size, bounds, counts, cuts, margin, method): parts
  /// of different plans are never merged.
  std::string key() const;
};

/// Plans the tiles of a scene's mesh job (voxel size and bounds as meshScene() derives them).
TilePlan planTiles(const Scene& scene, const eval::Program& program, const MeshOptions& mesh, const TileOptions& tiles);

/// Samples and meshes one tile: the triangles it owns, with their vertices (compacted), in the
/// mesher's order, sorted by material. The report covers the tile (sampled leaves, seconds).
MeshResult meshTile(const Scene& scene, const eval::Program& program, const TilePlan& plan, size_t tile,
                    const MeshOptions& mesh);

/// A rough, cheap measure of how much surface a tile holds (cells of a coarse lattice near the
/// surface), for balancing tiles over workers. Deterministic.
double estimateTileSurface(const eval::Program& program, const TilePlan& plan, size_t tile);
/// Tiles per worker, balanced by estimated surface (largest first, each to the least loaded
/// worker; ties to the lower worker): the same on every process.
std::vector<std::vector<size_t>> assignTiles(const eval::Program& program, const TilePlan& plan, int workers);

/// Appends tile meshes into one and welds the vertices they share (bit-identical positions).
class TileMerger {
 public:
  explicit TileMerger(const TilePlan& plan);
  ~TileMerger();
  TileMerger(const TileMerger&) = delete;
  TileMerger& operator=(const TileMerger&) = delete;
  void add(const mesh::Mesh& tileMesh);
  /// The merged mesh, sorted by material; the merger is empty afterwards.
  mesh::Mesh take();
  size_t weldedVertices() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---------------------------------------------------------------------------------------------
// Tiled jobs with files: parts in a folder, an index, a merged file

/// What one tile wrote (its manifest entry).
struct TilePart {
  size_t index = 0;
  std::array<int, 3> cell{};
  Aabb ownedWS;
  std::optional<Aabb> meshBoundsWS;  ///< null for an empty tile
  size_t triangles = 0, vertices = 0;
  std::string file;                  ///< the part's .gltf, relative to the folder ("" when empty)
  std::string bin;                   ///< its .bin ("" when empty)
  uint64_t checksum = 0;             ///< FNV-1a 64 of the .bin bytes
  double sampleSeconds = 0.0, meshSeconds = 0.0, writeSeconds = 0.0;
  int worker = 0;                    ///< MPI rank (0 without MPI)
  uint64_t remainingIntersections = 0;
  uint64_t thinDetected = 0;         ///< cell edges with a missed sign change (thin features)
  std::vector<std::string> warnings;
};

struct TiledRunOptions {
  /// The tiles this process runs, in order; empty: all of them.
  std::vector<size_t> only;
  /// Write the index (index.gltf, manifest.json) when the parts are complete. Off for one tile
  /// of a job array or an MPI rank other than 0; `mergeParts` writes it later.
  bool writeIndex = true;
  int worker = 0;
  /// Keep the parts already in the folder that belong to this plan and match their checksums
  /// (a run that was killed, or a job array task that ran twice); make only the others.
  bool resume = false;
  /// Called after each tile (progress, fault injection in tests).
  std::function<void(const TilePart&)> afterTile;
  SaveOptions save;  ///< for a merged single-file output
};

/// The report of a tiled job (`sdfkit mesh --tiles ... --json`).
struct TiledReport {
  std::string output;
  bool folder = false;               ///< parts in a folder (else one merged file)
  std::string planKey;
  std::array<int, 3> counts{};
  double voxelSize = 0.0;
  Aabb boundsWS;
  MeshMethod method = MeshMethod::DualContouring;
  std::vector<TilePart> parts;       ///< the tiles this process (or the whole job, after a merge) has
  size_t triangles = 0, vertices = 0, weldedVertices = 0;
  size_t resumedTiles = 0;           ///< parts kept from an earlier run (TiledRunOptions::resume)
  uint64_t thinDetected = 0;         ///< summed over the tiles (their margins included)
  double totalSeconds = 0.0, peakRssMb = 0.0;
  bool indexWritten = false;
  std::optional<mesh::Topology> topology;   ///< merged single-file output with MeshOptions::topology
  std::optional<size_t> selfIntersections;  ///< likewise, with selfIntersections or topology
  std::vector<std::string> warnings;
};

/// Meshes a scene file in tiles. `output` is a mesh file (the merged, welded mesh; every tile of
/// the plan runs here) or a folder (ends in '/' or has no mesh extension): one .gltf + .bin and
/// one .json per tile, and, with writeIndex, index.gltf (one scene whose nodes are the tiles)
/// and manifest.json. Parts are written atomically; the index only after every part is there.
/// A run of every tile removes the folder's tile_* files of other plans first.
TiledReport meshTiled(const std::string& inputPath, const std::string& output, const MeshOptions& mesh,
                      const TileOptions& tiles, const TiledRunOptions& run = {});

/// The same for a scene in memory (compiled as `program`).
TiledReport meshTiled(const Scene& scene, const eval::Program& program, const std::string& output, const MeshOptions& mesh,
                      const TileOptions& tiles, const TiledRunOptions& run = {});

/// True when `output` names a folder of parts rather than one mesh file.
bool isPartsFolder(const std::string& output);

/// Reads the parts' .json entries of a folder, checks that they are one plan's complete set and
/// that every .bin matches its checksum (Error naming what is missing or damaged), then writes
/// index.gltf and manifest.json; with `mergedOutput`, also the welded mesh as one file.
TiledReport mergeParts(const std::string& folder, const std::string& mergedOutput = "", const SaveOptions& save = {});

/// The thin-feature warning of a tiled job: the edges summed over its tiles (their margins
/// included), the tiles with the most, and the voxel size that would capture them.
std::string tiledThinFeatureWarning(const std::vector<TilePart>& parts, double voxelSize);

std::string toJson(const TiledReport& report);

}  // namespace sdfkit
