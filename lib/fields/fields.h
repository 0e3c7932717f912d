#pragma once
// Meshes and level sets as distance fields (docs/mesh-nodes.md): the `mesh` and `grid` scene
// nodes, `sdfkit sample MESH`, and the exact signed distances of a mesh for training sets.
//
// Guarantees:
//  - MeshSdf gives the exact Euclidean distance to the mesh's triangles (double precision, CGAL
//    AABB tree); its sign is exact for closed, 2-manifold, consistently oriented meshes without
//    self-intersections (angle-weighted pseudonormals, Baerentzen & Aanaes 2005), and otherwise
//    follows the generalised winding number w >= 1/2 (Jacobson et al. 2013), evaluated by the
//    fast approximation of Barill et al. 2018 (two multipole terms far away, exact solid angles
//    near the query point; within 0.01 of the direct sum on the test meshes).
//  - meshToLevelSet: OpenVDB's exact unsigned distances in the band, each band voxel signed by the
//    mesh (pseudonormals or winding number, as MeshSdf), then OpenVDB's signedFloodFill beyond the
//    band; a hole never lets the outside sign flood into the inside.
//  - Every call is deterministic (same mesh, same options: same values, any thread count).
// Third-party types (CGAL, OpenVDB) stay in the .cpp files.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/math.h"
#include "grid/level_set.h"
#include "mesh/mesh.h"
#include "sdf/node.h"
#include "sdf/scene.h"

namespace sdfkit::fields {

/// What a mesh lacks to bound a solid.
struct MeshDiagnosis {
  mesh::Topology topology;             ///< after welding bit-identical positions
  size_t selfIntersections = 0;        ///< triangle pairs (checked only for closed, manifold, oriented meshes)
  bool selfIntersectionsChecked = false;
  size_t weldedVertices = 0;           ///< vertices merged because they had bit-identical positions
  /// Closed, 2-manifold, consistently oriented and free of self-intersections.
  bool watertight() const;
  /// What is wrong, e.g. "12 boundary edges, 2 non-manifold edges"; empty when watertight.
  std::string problems() const;
};

/// Welds bit-identical positions (a copy), drops triangles that repeat a vertex, and diagnoses.
MeshDiagnosis diagnose(const mesh::Mesh& mesh);

/// The signed distance to a triangle mesh (negative inside). Thread-safe after construction.
class MeshSdf {
 public:
  /// Throws Error(InvalidInput) for a mesh without a triangle of non-zero area.
  explicit MeshSdf(const mesh::Mesh& mesh, sdf::MeshSign sign = sdf::MeshSign::Auto);
  ~MeshSdf();
  MeshSdf(const MeshSdf&) = delete;
  MeshSdf& operator=(const MeshSdf&) = delete;

  /// The method in use: Auto resolves to Pseudonormal for watertight meshes, Winding otherwise.
  sdf::MeshSign sign() const;
  const MeshDiagnosis& diagnosis() const;
  Aabb boundsWS() const;
  size_t triangleCount() const;  ///< triangles of non-zero area (the ones measured)

  /// Signed distances at n points; with gradients, the unit vector from the closest point to the
  /// point times the sign (the face normal on the surface). Parallel for large n.
  void signedDistances(const Vec3* pointsWS, size_t n, double* distance, Vec3* gradient = nullptr) const;
  /// Generalised winding numbers (1 inside a closed outward-oriented mesh, 0 outside).
  void windingNumbers(const Vec3* pointsWS, size_t n, double* out) const;
  double windingNumber(const Vec3& pointWS) const;
  /// The same by the direct sum over every triangle (O(triangles) per point; for tests).
  double windingNumberExact(const Vec3& pointWS) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

struct MeshToLevelSetOptions {
  double voxelSize = 0.0;  ///< world units, > 0
  double halfWidth = 3.0;  ///< narrow band, voxels in [1, 64]
  sdf::MeshSign sign = sdf::MeshSign::Auto;
  std::string name;        ///< the grid's name (the mesh file's stem)
};

struct MeshToLevelSetReport {
  sdf::MeshSign sign = sdf::MeshSign::Auto;  ///< the method used (Auto resolved: Pseudonormal or Winding)
  MeshDiagnosis diagnosis;
  std::vector<std::string> warnings;
  uint64_t activeVoxels = 0;
  double seconds = 0.0;
};

/// A narrow-band level set of the mesh. Throws Error(InvalidInput) for bad options or a mesh
/// without triangles.
grid::LevelSet meshToLevelSet(const mesh::Mesh& mesh, const MeshToLevelSetOptions& options,
                              MeshToLevelSetReport* report = nullptr);

/// The warning for a mesh that is not watertight under `sign`; empty when there is nothing to say.
std::string signWarning(const MeshDiagnosis& diagnosis, sdf::MeshSign requested, sdf::MeshSign used);

/// The field of a mesh node: exact distances with analytic gradients.
std::shared_ptr<const sdf::FileField> meshField(std::shared_ptr<const MeshSdf> sdf, const std::string& name);
/// The field of a grid node: trilinear inside the band, outside the band the band's half width
/// (a lower bound of the distance) and, outside the grid's box, the larger of that and the
/// distance to the box. Throws Error(InvalidInput) for an empty grid.
std::shared_ptr<const sdf::FileField> levelSetField(grid::LevelSet levelSet, const std::string& name);

/// Reads the files of mesh and grid nodes (io::readMesh, grid::readVdb); a file named twice in
/// one scene is read once.
sdf::FileResolver fileResolver();

}  // namespace sdfkit::fields
