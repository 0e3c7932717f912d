#pragma once
// Validation: measures SDFs, level sets and meshes against each other, so that a
// conversion can be trusted with numbers (docs/validation.md).
//
// Three kinds of geometry take part:
//  - an implicit surface {f = 0} (validate::Field): a compiled SDF program, optionally
//    clipped to a box as grid::sample() does, or a sampled level set read from a .vdb;
//  - a triangle mesh (mesh::Mesh), measured through CGAL: an AABB tree over its triangles
//    gives exact point-to-triangle distances (double precision), Side_of_triangle_mesh
//    the inside/outside sign, Polygon_mesh_processing the topology and the bounded-error
//    Hausdorff distance between two meshes.
//
// Guarantees common to every result:
//  - sampling is seeded (std::mt19937_64) and deterministic: the same inputs, samples and
//    seed give the same numbers whatever the number of threads;
//  - every distance is in world units; the *Voxels helpers divide by a known voxel size;
//  - sampled maxima are estimates from below of the true maxima (a finite sample can miss
//    the worst point); the CGAL bounded-error Hausdorff distance of two meshes is within
//    its stated error bound of the true value.
// CGAL types never appear here: they stay inside lib/validate/*.cpp.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>

#include "core/versions.h"
#include <string>
#include <vector>

#include "core/math.h"
#include "eval/program.h"
#include "grid/level_set.h"
#include "mesh/mesh.h"

namespace sdfkit::validate {

// ---------------------------------------------------------------------------------------
// Statistics

/// Summary of a sample of non-negative distances (world units).
/// Percentiles use the nearest-rank definition: pK = the smallest sample value such that
/// at least K % of the samples are <= it. Sums run in sample order (deterministic).
struct DistanceStats {
  size_t samples = 0;
  double max = 0.0;
  double mean = 0.0;
  double rms = 0.0;  ///< sqrt(mean of squares)
  double p50 = 0.0;
  double p95 = 0.0;
  double p99 = 0.0;
  Vec3 maxAtWS{0.0};     ///< the sample point (world space) where max was attained
  /// Samples whose value is only a lower bound: a level set's value at or beyond its
  /// narrow band is clamped to the background. 0 for SDF programs and meshes.
  size_t saturated = 0;
};

/// Stats of `values` (taken by value: they are sorted for the percentiles). pointsWS, when
/// given, must have one point per value and fills maxAtWS.
DistanceStats summarize(std::vector<double> values, const std::vector<Vec3>* pointsWS = nullptr);

/// The comparison of two signed fields in a band around the reference surface:
/// difference = f_other - f_reference at points sampled uniformly in {|f_reference| < band}.
struct BandStats {
  double bandWS = 0.0;             ///< half width of the band, world units
  DistanceStats absDifference;     ///< statistics of |f_other - f_reference|
  double meanDifference = 0.0;     ///< signed mean of f_other - f_reference (bias)
  /// Samples where the two values have opposite strict signs.
  size_t signMismatches = 0;
  /// Sign mismatches farther than `farThreshold` from both surfaces (|f| > threshold for both
  /// values): those cannot be explained by the surfaces being close, e.g. an inverted or
  /// missing part. The threshold is the Hausdorff estimate of the comparison.
  size_t signMismatchesFar = 0;
  double farThreshold = 0.0;
};

// ---------------------------------------------------------------------------------------
// Implicit surfaces

/// An implicit surface {f = 0} with f < 0 inside. Non-owning: the program or level set must
/// outlive the Field. Thread-safe (const member functions may be called concurrently).
class Field {
 public:
  enum class Kind { Program, LevelSet };

  /// An SDF program. With clipBoundsWS, f = max(sdf, box(clipBoundsWS)): the field that
  /// grid::sample() meshes (its zero surface is closed inside the box).
  static Field fromProgram(const eval::Program& program, std::optional<Aabb> clipBoundsWS = std::nullopt);
  /// A level set: trilinear interpolation of its voxels (LevelSet::sampleWS). Values are
  /// clamped to +-background() outside the narrow band.
  static Field fromLevelSet(const grid::LevelSet& levelSet);

  Kind kind() const { return kind_; }
  /// f at n world-space points (single-threaded; callers parallelise over blocks).
  void values(const Vec3* pointsWS, size_t n, double* out) const;
  double value(const Vec3& pointWS) const;
  /// Gradient of f by central differences (step: 1e-6 of the bounds for programs, a tenth
  /// of a voxel for level sets).
  Vec3 gradient(const Vec3& pointWS) const;
  /// A box that contains the whole zero surface; may be infinite (an unclipped plane).
  Aabb surfaceBoundsWS() const;
  /// Voxel size of a level set; nullopt for programs.
  std::optional<double> voxelSize() const;
  /// |f| >= saturation() is a clamped value (level sets: the background); nullopt when never.
  std::optional<double> saturation() const;
  /// True when |f| is an exact distance to the surface (exact SDF programs); otherwise |f|
  /// is an estimate (level sets: exact at voxel centres up to interpolation; inexact
  /// programs with Lipschitz bound 1: a lower bound of the distance).
  bool exactDistance() const;

 private:
  Kind kind_ = Kind::Program;
  const eval::Program* program_ = nullptr;
  std::optional<Aabb> clip_;
  const grid::LevelSet* levelSet_ = nullptr;
};

struct ImplicitSampleOptions {
  size_t samples = 100000;       ///< points wanted in the band (and on the surface)
  uint64_t seed = 1;
  double bandWS = 0.0;           ///< half width of the band, world units; > 0
  Aabb boxWS;                    ///< finite box that contains the surface: candidates are drawn in it
  size_t maxCandidatesPerSample = 400;  ///< gives up after samples * this many candidates
  int newtonSteps = 8;
  /// A projected point is kept when |f| < surfaceTolerance after the Newton steps.
  double surfaceToleranceWS = 0.0;  ///< 0: 1e-7 of the box diagonal
};

/// Points sampled uniformly in the band {|f| < band} (by rejection from uniform points in
/// the box), and the same points projected onto {f = 0} by Newton steps along the
/// gradient (p -= f grad / |grad|^2). Projected points that do not reach |f| < tolerance
/// are dropped, and so are points where f does not change sign across the surface (probed
/// at +-100 tolerances along the gradient): {f = 0} also contains sheets that bound nothing,
/// such as the contact face of two touching solids in a union. Projections of a thin
/// uniform band are close to uniform by area.
struct ImplicitSamples {
  std::vector<Vec3> bandPointsWS;
  std::vector<double> bandValues;       ///< f at bandPointsWS
  std::vector<Vec3> surfacePointsWS;    ///< converged projections (<= bandPointsWS.size())
  size_t candidates = 0;                ///< uniform box points drawn
  size_t notConverged = 0;              ///< projections dropped: |f| stayed above the tolerance
  size_t noSignChange = 0;              ///< projections dropped: f has the same sign on both sides
};
ImplicitSamples sampleImplicit(const Field& field, const ImplicitSampleOptions& options);

// ---------------------------------------------------------------------------------------
// Meshes

/// n points uniformly distributed by area over the mesh's triangles (seeded). Empty for a
/// mesh of zero area.
std::vector<Vec3> sampleMeshSurface(const mesh::Mesh& mesh, size_t n, uint64_t seed);

/// Exact distances to a triangle mesh: CGAL AABB tree over its triangles (built once), and
/// the sign from CGAL's Side_of_triangle_mesh (ray casting) when the mesh is closed.
/// Thread-safe after construction.
class MeshDistance {
 public:
  explicit MeshDistance(const mesh::Mesh& mesh);
  ~MeshDistance();
  MeshDistance(const MeshDistance&) = delete;
  MeshDistance& operator=(const MeshDistance&) = delete;

  /// Unsigned distances from n world-space points to the nearest triangle (parallel).
  void distances(const Vec3* pointsWS, size_t n, double* out) const;
  /// True when signedDistances() is available: the mesh is closed (no boundary edge).
  bool canSign() const;
  /// Signed distances, negative inside (parallel). Requires canSign().
  void signedDistances(const Vec3* pointsWS, size_t n, double* out) const;
  size_t triangleCount() const;

  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

/// Topology report of a mesh from CGAL (Surface_mesh + Polygon_mesh_processing), with our
/// own edge-based counts (mesh::analyzeTopology) where the triangles do not form a
/// polygon mesh that CGAL can hold (non-manifold or inconsistently oriented soups).
struct TopologyReport {
  size_t vertices = 0;               ///< vertices referenced by a triangle
  size_t triangles = 0;
  size_t degenerateTriangles = 0;    ///< repeated vertex index or exactly collinear corners
  bool closed = false;               ///< no boundary edge and no non-manifold edge
  bool manifold = false;             ///< every edge has <= 2 triangles, every vertex one fan
  bool oriented = false;             ///< neighbours traverse shared edges in opposite directions
  size_t components = 0;             ///< connected through shared edges
  size_t boundaryEdges = 0;          ///< edges with exactly one triangle
  size_t boundaryLoops = 0;          ///< holes (CGAL border cycles); 0 when not a polygon mesh
  size_t nonManifoldEdges = 0;
  size_t nonManifoldVertices = 0;
  long long euler = 0;               ///< V - E + F
  /// Genus of an orientable manifold: (2 components - boundary loops - euler) / 2.
  std::optional<long long> genus;
  /// Pairs of triangles that intersect other than through their shared vertices or edge
  /// (CGAL PMP::self_intersections); `selfIntersectionsCapped` when counting stopped early.
  /// A degenerate triangle (collinear corners) makes its neighbours touch along a segment:
  /// such pairs count, as they do for PMP::does_self_intersect().
  size_t selfIntersections = 0;
  bool selfIntersectionsCapped = false;
  /// CGAL PMP::is_outward_oriented (closed meshes only).
  std::optional<bool> outwardOriented;
  double volume = 0.0;   ///< signed, divergence theorem; meaningful for closed meshes
  double area = 0.0;
  /// True when CGAL's Surface_mesh holds the triangles as given; false when the counts
  /// come from our own edge-based analysis and self-intersections from an oriented copy
  /// (CGAL PMP::orient_polygon_soup, which splits non-manifold vertices).
  bool polygonMesh = false;
};

struct TopologyOptions {
  bool selfIntersections = true;
  size_t maxSelfIntersections = 1000000;  ///< stop counting after this many pairs
  /// Units added to the open progress stage (core/progress.h) after the counts and after the
  /// self-intersection test: the caller's share of its bar for each (0: none).
  uint64_t progressCounts = 0, progressSelfIntersections = 0;
};
TopologyReport analyzeTopology(const mesh::Mesh& mesh, const TopologyOptions& options = {});

/// Symmetric Hausdorff distance between two meshes by CGAL's
/// PMP::bounded_error_symmetric_Hausdorff_distance: the true value lies within
/// errorBoundWS of the result. Both meshes need at least one non-degenerate triangle.
double boundedErrorHausdorff(const mesh::Mesh& a, const mesh::Mesh& b, double errorBoundWS);

// ---------------------------------------------------------------------------------------
// Comparisons

struct CompareOptions {
  size_t samples = 100000;           ///< per direction (and in the band)
  uint64_t seed = 1;
  std::optional<double> bandWS;      ///< band half width; default 3 voxels, else 1% of the diagonal
  std::optional<double> voxelSize;   ///< for the *Voxels figures; a level set's own is used when absent
  /// Mesh vs mesh: error bound of the CGAL Hausdorff distance, as a fraction of the larger
  /// bounding-box diagonal (or of a voxel when one is known: see hausdorffErrorBoundWS).
  double hausdorffRelativeErrorBound = 1e-4;
};

/// The result of comparing A with B. `aToB` measures A's surface against B: the distance from
/// points on A to B's surface; `bToA` the other way. hausdorff = max(aToB.max, bToA.max)
/// for sampled comparisons, or CGAL's bounded-error value for two meshes.
struct Comparison {
  enum class Kind { FieldVsMesh, MeshVsField, MeshVsMesh, FieldVsField };
  Kind kind = Kind::FieldVsMesh;
  DistanceStats aToB, bToA;
  double hausdorffWS = 0.0;
  std::string hausdorffMethod;             ///< "sampled" or "cgal_bounded_error"
  std::optional<double> hausdorffErrorBoundWS;
  std::optional<BandStats> band;           ///< field vs closed mesh, field vs field
  std::string bandUnavailable;             ///< why band is absent ("" when present)
  std::optional<double> voxelSize;
  size_t surfaceCandidates = 0;            ///< box points drawn to sample the implicit surface(s)
  size_t notConverged = 0;                 ///< projections onto an implicit surface that did not converge
  size_t noSignChange = 0;                 ///< projections dropped: no sign change across {f = 0}
  double seconds = 0.0;
};

/// A field against a mesh: aToB = field surface -> mesh (AABB distances at projected points),
/// bToA = mesh -> field (|f| at area samples), band = f against the mesh's signed distance
/// in {|f| < band} (closed meshes only).
Comparison compare(const Field& a, const mesh::Mesh& b, const CompareOptions& options);
/// Same as compare(b, a) with the directions swapped (aToB = mesh -> field).
Comparison compare(const mesh::Mesh& a, const Field& b, const CompareOptions& options);
/// Two meshes: aToB / bToA by area samples and AABB distances, hausdorff by CGAL's
/// bounded-error symmetric Hausdorff distance.
Comparison compare(const mesh::Mesh& a, const mesh::Mesh& b, const CompareOptions& options);
/// Two fields: aToB = |f_B| at points projected onto A, bToA = |f_A| at points projected onto
/// B, band = f_B against f_A in A's band.
Comparison compare(const Field& a, const Field& b, const CompareOptions& options);

/// Distances expressed in voxels: value / voxelSize.
DistanceStats inVoxels(const DistanceStats& stats, double voxelSize);

/// CGAL, as this module was compiled with it.
std::vector<LibraryVersion> libraryVersions();

}  // namespace sdfkit::validate
