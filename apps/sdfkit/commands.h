#pragma once
// The subcommands, free of CLI parsing (main.cpp owns CLI11). Each returns the exit code.
#include <optional>
#include <string>
#include <vector>

#include "core/error.h"
#include "pipeline/pipeline.h"
#include "pipeline/tiles.h"

namespace sdfkit::app {

struct ResolutionArgs {
  std::optional<double> voxelSize;
  std::optional<int> resolution;
  std::optional<double> halfWidth;  ///< narrow-band half width in voxels; unset: the command's default
  double halfWidthOr(double fallback) const { return halfWidth.value_or(fallback); }
};

struct MeshArgs {
  std::string input;   ///< scene (.json) or level set (.vdb)
  std::string output;  ///< .glb .gltf .obj .ply .stl .off
  ResolutionArgs res;
  std::string method = "dc";  ///< vdb | mc | dc
  double adaptivity = 0.0;
  int threads = 0;
  bool json = false;
  bool topology = false;  ///< add a topology report (closed, manifold, volume, area, self-intersections)
  bool selfIntersections = false;  ///< count self-intersecting triangle pairs
  bool asciiOutput = false;
  std::string decimate;      ///< max error: world units, or voxels as "0.5vox"; empty = off
  std::optional<size_t> maxTriangles;  ///< unset = no limit
  std::string maxMemory;     ///< e.g. "4G"; empty = the library's default (a share of physical memory)
  bool clean = true;         ///< remove zero-area triangles (edge collapses)
  bool weld = false;         ///< merge vertices with identical positions first
  bool quantize = false;     ///< .glb/.gltf: KHR_mesh_quantization
  bool compress = false;     ///< .glb/.gltf: EXT_meshopt_compression
  bool vertexColors = false; ///< .glb/.gltf: COLOR_0 from the scene's blended materials
  bool repair = true;        ///< dc/mc: remove self-intersections (--no-repair: off)
  std::string preview;       ///< also write a browser preview (.html); empty = none
  std::string tiles;         ///< "NX,NY,NZ" (docs/scale-out.md); empty = untiled
  std::optional<int> tileSize;   ///< cells per tile side
  std::optional<size_t> tile;    ///< run this tile alone (job arrays)
  int margin = 16;               ///< voxels sampled beyond a tile's cells
  bool resume = false;           ///< keep the parts of this plan already in the folder
  bool tiled() const { return !tiles.empty() || tileSize.has_value(); }
};

struct MergeArgs {
  std::string folder;   ///< a folder of tile parts
  std::string output;   ///< optional: the merged mesh file
  bool json = false;
  bool asciiOutput = false;
};

/// Parses a length given in world units ("0.01") or voxels ("0.5vox"). Throws Error naming
/// the option.
Length parseLengthText(const std::string& text, const std::string& option);

/// Parses a memory size: bytes, or a number with K, M, G or T (powers of 1024; "4G", "512M",
/// "1.5G"). Throws Error naming the option.
uint64_t parseSizeText(const std::string& text, const std::string& option);

/// A library text with its option names ("voxel_size") spelled as this command's flags.
std::string cliText(const std::string& text);
/// The message of a library error as the command line prints it: the option it is about
/// as a flag ("--voxel-size: expected a positive number").
std::string cliMessage(const Error& e);

struct SampleArgs {
  std::string input;
  std::string output;  ///< .vdb
  ResolutionArgs res;
  int threads = 0;
  bool json = false;
  bool dense = false;
  std::string maxMemory;  ///< e.g. "4G"; empty = the library's default
  std::string sign = "auto";  ///< mesh inputs: auto | pseudonormal | winding
};

struct InfoArgs {
  std::string input;
  bool json = false;
};

struct ViewArgs {
  std::string input;   ///< a mesh file
  std::string output;  ///< .html
  bool json = false;
};
/// 1234567 -> "1,234,567".
std::string withCommas(uint64_t v);
/// "sdfkit: warning: ..." on stderr, one line each (option names as flags).
void printWarnings(const std::vector<std::string>& warnings);

int runMesh(const MeshArgs& args);
int runMerge(const MergeArgs& args);
/// The tiled mesh job of `sdfkit mesh --tiles/--tile-size`, as options (commands.cpp).
void tiledOptions(const MeshArgs& a, MeshOptions& mesh, TileOptions& tiles, SaveOptions& save);
/// True when this process was started by mpirun (and sdfkit is built with MPI).
bool underMpi();
/// The tiled job over MPI ranks (mpi_run.cpp); only when underMpi().
int runMeshMpi(const MeshArgs& args);
int runSample(const SampleArgs& args);
int runInfo(const InfoArgs& args);
int runView(const ViewArgs& args);

}  // namespace sdfkit::app
