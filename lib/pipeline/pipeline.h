#pragma once
// The pipeline as library calls: load a scene, sample it into a level set, mesh a scene or a
// level set, write a mesh, render, describe. Each is one call with an options struct and
// returns its result with a report; the `sdfkit` command is a thin layer over these.
//
// Errors: every call throws sdfkit::Error (core/error.h). Errors about an option carry the
// option's name as written here in snake_case ("voxel_size", "half_width", "method") in
// Error::option(); errors about inputs name the file and the JSON path or byte offset.
// No call writes a partial file: outputs are written atomically (core/atomic_file.h).
//
// Thread safety: calls may run concurrently on different inputs; `threads` > 0 limits TBB's
// parallelism process-wide for the duration of the call (tbb::global_control).
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/math.h"
#include "eval/program.h"
#include "grid/level_set.h"
#include "io/mesh_file.h"
#include "mesh/contour.h"
#include "mesh/mesh.h"
#include "mesh/postprocess.h"
#include "mesh/vdb_mesher.h"
#include "sdf/scene.h"

namespace sdfkit {

using sdf::Scene;

/// Reads and parses a scene file (.json), or makes the scene of a mesh file (sceneOfMesh). Mesh
/// and grid nodes' files are read through fileResolver(). Throws Error naming the file and the
/// JSON path; warnings (e.g. an open mesh) are in Scene::warnings.
Scene loadScene(const std::string& path);
/// As above; custom nodes name their functions through `resolver` (sdf/custom.h).
Scene loadScene(const std::string& path, const sdf::CustomResolver& resolver);
/// Parses a scene from JSON text; `sourceName` prefixes every error message.
Scene parseScene(const std::string& jsonText, const std::string& sourceName = "scene");
/// As above; custom nodes name their functions through `resolver` (sdf/custom.h).
Scene parseScene(const std::string& jsonText, const std::string& sourceName, const sdf::CustomResolver& resolver);

/// Reads mesh and grid nodes' files (fields/fields.h: exact mesh distances through CGAL, .vdb
/// grids); loadScene and parseScene use it. A resolver reads each file once.
sdf::FileResolver fileResolver();
/// Parses "auto" | "pseudonormal" | "winding" (sdf::kMeshSignNames); throws Error about option
/// "sign" otherwise.
sdf::MeshSign parseMeshSign(const std::string& name);
/// True for the mesh formats io::readMesh reads (.glb .gltf .obj .ply .stl .off).
bool isMeshPath(const std::string& path);
/// A mesh file as a scene: one mesh node (exact distances, sign by `sign`), bounds unset (the
/// mesh's box, padded by the jobs as for any scene).
Scene sceneOfMesh(const std::string& meshPath, sdf::MeshSign sign = sdf::MeshSign::Auto);

/// True when the path ends in `extension` (e.g. ".png"), compared case-insensitively.
bool hasExtension(const std::string& path, const std::string& extension);
/// True when the path ends in .vdb (case-insensitive): a level set rather than a scene.
bool isLevelSetPath(const std::string& path);

/// A length in world units or in voxels of the grid it applies to.
struct Length {
  double value = 0.0;
  bool voxels = false;  ///< value is in voxels (multiplied by the voxel size when used)
  static Length world(double v) { return Length{v, false}; }
  static Length inVoxels(double v) { return Length{v, true}; }
  double toWorld(double voxelSize) const { return voxels ? value * voxelSize : value; }
};

/// Limits TBB's parallelism while alive (threads > 0), else does nothing.
class ThreadLimit {
 public:
  /// Throws Error about option "threads" when threads < 0.
  explicit ThreadLimit(int threads);
  ~ThreadLimit();
  ThreadLimit(const ThreadLimit&) = delete;
  ThreadLimit& operator=(const ThreadLimit&) = delete;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---------------------------------------------------------------------------------------------
// Sampling

/// How a scene is sampled: voxel size (world units) or resolution (voxels along the longest
/// axis of the bounds, default 256), and the narrow band's half width in voxels.
struct SampleOptions {
  std::optional<double> voxelSize;   ///< "voxel_size"; exclusive with resolution
  std::optional<int> resolution;     ///< "resolution", in [2, 16384]; default 256
  double halfWidth = 3.0;            ///< "half_width", voxels in [1, 64]
  bool dense = false;                ///< evaluate every voxel of the bounds (baseline)
  int threads = 0;                   ///< "threads": 0 = all cores
  /// "max_memory" in bytes: a job estimated above it is refused before allocating
  /// (ErrorKind::Resources); unset: defaultMaxMemory() (pipeline/resources.h).
  std::optional<uint64_t> maxMemory;
  /// "sign": how sampleMesh() tells inside from outside (docs/mesh-nodes.md); scenes ignore it.
  sdf::MeshSign meshSign = sdf::MeshSign::Auto;
};

/// SampleOptions::maxMemory value that skips the estimate (meshScene() has checked the job).
constexpr uint64_t kNoMemoryCheck = ~uint64_t(0);

/// Checks every sampling option without doing any work; throws Error about the option.
void validateSampleOptions(const SampleOptions& options);

struct SampleReport {
  grid::SampleStats stats;
  size_t instructions = 0;   ///< of the compiled program
  double voxelSize = 0.0;
  Aabb boundsWS;             ///< sampled world-space box
  double seconds = 0.0;
  /// sampleMesh(): the sign method used ("pseudonormal" or "winding", docs/mesh-nodes.md);
  /// empty for scenes.
  std::string meshSign;
  std::vector<std::string> warnings;  ///< the scene's (Scene::warnings) and the mesh's
};

struct Sampled {
  grid::LevelSet levelSet;
  SampleReport report;
};

/// Samples a compiled scene into a sparse narrow-band level set.
Sampled sample(const Scene& scene, const eval::Program& program, const SampleOptions& options = {});
/// Compiles and samples a scene.
Sampled sample(const Scene& scene, const SampleOptions& options = {});
/// Samples a mesh into a narrow-band level set (fields::meshToLevelSet): resolution counts voxels
/// along the longest axis of the mesh's box; `dense` is not supported (Error about "dense").
Sampled sampleMesh(const mesh::Mesh& mesh, const SampleOptions& options = {}, const std::string& name = "mesh");
/// Reads a mesh file and samples it; errors name the file.
Sampled sampleMeshFile(const std::string& path, const SampleOptions& options = {});
/// Writes a level set as .vdb (atomically), with sdfkit's metadata (grid::writeVdb; `source`:
/// the scene or mesh it was sampled from, stored as its file name). Throws Error when the path
/// does not end in .vdb.
void saveLevelSet(const grid::LevelSet& levelSet, const std::string& path, const std::string& source = "");
/// Reads a .vdb level set.
grid::LevelSet loadLevelSet(const std::string& path);

/// The libraries sdfkit is built with and their versions (from their version macros, gathered
/// by each module): OpenVDB, CGAL, OpenMesh, tinygltf, TBB, GLM, in this order.
std::vector<LibraryVersion> libraryVersions();

// ---------------------------------------------------------------------------------------------
// Meshing

enum class MeshMethod {
  DualContouring,  ///< "dc": sharp edges and corners, closed and 2-manifold (default)
  MarchingCubes,   ///< "mc": crossings refined on the SDF, closed and 2-manifold
  Vdb,             ///< "vdb": OpenVDB volumeToMesh (optionally adaptive)
};
/// "dc", "mc" or "vdb".
const char* methodName(MeshMethod method);
/// Parses "dc" | "mc" | "vdb"; throws Error about option "method" otherwise.
MeshMethod parseMeshMethod(const std::string& name);

struct MeshOptions {
  MeshMethod method = MeshMethod::DualContouring;  ///< "method"
  std::optional<double> voxelSize;   ///< "voxel_size"; exclusive with resolution
  std::optional<int> resolution;     ///< "resolution"; default 256
  /// "half_width" in voxels; default 1 for dc and mc (all they read: signs everywhere, values
  /// only at the ends of sign-changing edges), 3 for vdb.
  std::optional<double> halfWidth;
  double adaptivity = 0.0;           ///< "adaptivity", vdb only, in [0, 1]
  bool clean = true;                 ///< "clean": collapse zero-area triangles
  bool weld = false;                 ///< "weld": merge bit-identical positions before cleaning
  std::optional<Length> decimate;    ///< "decimate": maximum error of OpenMesh decimation
  size_t maxTriangles = 0;           ///< "max_triangles": decimate down to at most N (0 = off)
  bool topology = false;             ///< "topology": add the edge-topology report (and self_intersections)
  /// "self_intersections": count the result's self-intersecting triangle pairs (CGAL, as
  /// `sdfkit check` does); costs about as much as meshing, so only when asked (or with topology).
  bool selfIntersections = false;
  int threads = 0;                   ///< "threads": 0 = all cores
  /// "max_memory" in bytes: a job estimated above it is refused before allocating
  /// (ErrorKind::Resources, exit code 3); unset: defaultMaxMemory() (pipeline/resources.h).
  std::optional<uint64_t> maxMemory;
  /// "vertex_colors": Mesh::colors from the scene's materials, blended as the evaluator blends
  /// them (eval::Program::evalMaterials at each vertex); scenes only. The glTF writer stores
  /// them as COLOR_0; the other formats ignore them.
  bool vertexColors = false;
  /// "repair": dc and mc find their self-intersecting triangle pairs and remove them by a verified
  /// local repair (docs/meshing.md); it costs about as much as the rest of the mesh stage. false:
  /// the mesher's own output, closed and 2-manifold but possibly self-intersecting (vdb: must stay
  /// true; its output is not repaired).
  bool repair = true;
};

/// What a mesh job reads: options that do not apply to it are errors (resolution of a .vdb).
enum class MeshInput { Any, Scene, LevelSet };
/// Checks every option value and combination without doing any work (adaptivity with dc or mc,
/// weld without clean, voxel_size for a level set, ...); throws Error about the option.
/// Every meshing call runs it first.
void validateMeshOptions(const MeshOptions& options, MeshInput input = MeshInput::Any);

/// One report for every mesher. Fields that a mesher does not produce stay unset.
struct MeshReport {
  MeshMethod method = MeshMethod::DualContouring;
  size_t triangles = 0;
  size_t vertices = 0;
  uint64_t activeVoxels = 0;
  uint64_t leafNodes = 0;
  uint64_t sdfEvaluations = 0;
  double voxelSize = 0.0;
  size_t materials = 0;                      ///< material runs in the mesh
  std::optional<Aabb> boundsWS;              ///< sampled bounds (scenes only)
  std::optional<mesh::ContourStats> contour; ///< dc and mc
  std::optional<mesh::MeshStats> vdb;        ///< vdb
  std::optional<mesh::PostStats> clean;      ///< when cleaned
  std::optional<mesh::PostStats> decimation; ///< when decimated
  double decimateMaxError = 0.0;             ///< world units, when decimated
  std::optional<mesh::Topology> topology;    ///< when MeshOptions::topology
  std::optional<size_t> selfIntersections;   ///< when MeshOptions::selfIntersections or topology
  /// What the user should know (thin features missed, empty surface); no option flags named.
  std::vector<std::string> warnings;
  double sampleSeconds = 0.0, meshSeconds = 0.0;
};

struct MeshResult {
  mesh::Mesh mesh;
  MeshReport report;
};

/// Samples and meshes a scene.
MeshResult meshScene(const Scene& scene, const MeshOptions& options = {});
/// Meshes a compiled scene (the program is used for crossings, normals and materials).
MeshResult meshScene(const Scene& scene, const eval::Program& program, const MeshOptions& options = {});
/// Meshes a level set (e.g. read from .vdb): crossings interpolated, normals from the grid,
/// the default material; the resolution options are ignored (the grid has its own voxel).
MeshResult meshLevelSet(grid::LevelSet levelSet, const MeshOptions& options = {});
/// Meshes a scene (.json) or level set (.vdb) file.
MeshResult meshFile(const std::string& inputPath, const MeshOptions& options = {});

struct SaveOptions {
  bool binary = true;  ///< .ply and .stl: binary or ASCII
  bool quantize = false;  ///< "quantize": .glb/.gltf with KHR_mesh_quantization (io::WriteOptions::quantize)
  bool compress = false;  ///< "compress": .glb/.gltf with EXT_meshopt_compression (io::WriteOptions::compress)
  /// "preview": convert() also writes this browser preview (.html; pipeline/preview.h) of the
  /// mesh with its report. Empty: none.
  std::string preview;
};
/// Throws Error about the option when quantize or compress is asked of a format other than glTF.
void validateSaveOptions(const SaveOptions& options, const std::string& path);
/// Writes the mesh atomically; the format comes from the extension (.glb .gltf .obj .ply
/// .stl .off). Throws Error naming the path when the extension is unknown.
void saveMesh(const mesh::Mesh& mesh, const std::string& path, const SaveOptions& options = {});

/// The report of a whole conversion, as `sdfkit mesh --json` prints it.
struct ConvertReport {
  std::string output;
  io::MeshFormat format = io::MeshFormat::Glb;
  MeshReport mesh;
  double writeSeconds = 0.0, totalSeconds = 0.0;
  double peakRssMb = 0.0;
};
/// The whole first job in one call: scene or level set file -> mesh file. Fails before any
/// work when the output cannot be written; writes nothing on failure.
ConvertReport convert(const std::string& inputPath, const std::string& outputPath, const MeshOptions& options = {},
                      const SaveOptions& save = {});

// ---------------------------------------------------------------------------------------------
// Describing a scene

struct SceneInfo {
  size_t nodes = 0;
  std::optional<Aabb> boundsWS;      ///< the scene's bounds, else the nodes' (null when unbounded)
  bool boundsFromScene = false;
  std::optional<Aabb> nodeBoundsWS;  ///< bounds derived from the nodes (null when unbounded or empty)
  bool empty = false;                ///< the nodes' bounds are empty: the SDF has no interior anywhere
  double lipschitz = 1.0;
  bool exact = true;
  size_t instructions = 0;
  int pointRegisters = 0, valueRegisters = 0;
  std::vector<Material> materials;
  std::vector<std::string> files;     ///< one line per mesh or grid node (what its file gave)
  std::vector<std::string> warnings;  ///< Scene::warnings
};
SceneInfo describe(const Scene& scene);

// ---------------------------------------------------------------------------------------------
// Training sets for neural SDFs (docs/mesh-nodes.md#training-sets)

/// Points with their signed distances and gradients: `points` in all, of which a share
/// `nearFraction` (when nearSurface > 0) near the surface: points on it (by projection of a
/// thin band, close to uniform by area) moved by a normal offset N(0, nearSurface^2) per axis;
/// the rest uniform in the box. Seeded: the same scene and options give the same set, whatever
/// the number of threads.
struct TrainingSetOptions {
  size_t points = 0;            ///< "points", >= 1
  double nearSurface = 0.0;     ///< "near_surface": the offsets' standard deviation (world units); 0: uniform only
  double nearFraction = 0.5;    ///< "near_fraction" in [0, 1]
  uint64_t seed = 1;            ///< "seed"
  std::optional<Aabb> boxWS;    ///< uniform points' box; default: the scene's bounds, else its nodes' box
  int threads = 0;              ///< "threads": 0 = all cores
};

struct TrainingSet {
  std::vector<Vec3> pointsWS;
  std::vector<double> distances;   ///< signed, negative inside
  std::vector<Vec3> gradients;     ///< analytic (mesh nodes: the unit direction from the closest point)
  size_t uniformPoints = 0;        ///< the first uniformPoints are the uniform ones
  size_t surfaceMisses = 0;        ///< near-surface points drawn again because a projection failed
};

/// Throws Error about an option, or naming the scene when it has no finite box.
TrainingSet trainingSet(const Scene& scene, const TrainingSetOptions& options);
/// Writes x, y, z, distance, gx, gy, gz per point: .csv (a header line) or .npy (float64, shape
/// (N, 7), C order: NumPy's numpy.load reads it), atomically. Throws Error for another extension.
void saveTrainingSet(const TrainingSet& set, const std::string& path);

// ---------------------------------------------------------------------------------------------
// Reports as JSON (the schema of the command line's --json; docs/pipeline.md)

std::string toJson(const ConvertReport& report);
/// The mesh part alone (no output, format or write time): what meshScene() measured.
std::string toJson(const MeshReport& report);
/// `output` and `writeSeconds` as saveLevelSet() gave them; `totalSeconds` of the whole job.
std::string toJson(const SampleReport& report, const grid::LevelSet& levelSet, const std::string& output,
                   double writeSeconds, double totalSeconds);
std::string toJson(const SceneInfo& info);

}  // namespace sdfkit
