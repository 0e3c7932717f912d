#pragma once
// Mesher 1: OpenVDB's volumeToMesh over the sampled level set, with quads split along the
// shorter diagonal, outward winding, normals from the analytic SDF gradient and one
// material per triangle (the material dominating at the triangle's centroid).
//
// Guarantees: indexed (vertices shared between triangles); outward orientation;
// with adaptivity 0 the mesh of a closed level set is closed. Edges and corners of the
// model are rounded at the scale of a voxel (no feature reconstruction).
#include <cstdint>
#include <vector>

#include "core/material.h"
#include "eval/program.h"
#include "grid/level_set.h"
#include "mesh/mesh.h"

namespace sdfkit::mesh {

struct VdbMeshOptions {
  double adaptivity = 0.0;              ///< [0, 1]; 0 keeps every voxel's polygons
  std::vector<Material> materials;      ///< copied into the mesh; index 0 is the default
};

struct MeshStats {
  double seconds = 0.0;
  uint64_t sdfEvaluations = 0;  ///< for normals and materials
  uint64_t quadsSplit = 0;
  double extractSeconds = 0.0;     ///< volumeToMesh + quad splitting
  double attributeSeconds = 0.0;   ///< normals and materials from the SDF
  double sortSeconds = 0.0;        ///< grouping triangles by material
};

/// `program` may be null (a level set read from a .vdb): normals then come from the
/// area-weighted face normals and every triangle takes the default material.
Mesh meshVdb(const grid::LevelSet& levelSet, const eval::Program* program, const VdbMeshOptions& options,
                  MeshStats* stats = nullptr);

/// Fills mesh.normals from the program's gradient and mesh.triangleMaterial from the
/// material at each centroid (parallel, deterministic). Returns SDF evaluations made.
uint64_t attachNormalsAndMaterials(Mesh& mesh, const eval::Program& program);

/// Fills mesh.normals from the program's gradient (face normals where it vanishes). Returns SDF
/// evaluations made.
uint64_t attachNormals(Mesh& mesh, const eval::Program& program);

/// Fills mesh.triangleMaterial from the material dominating at each centroid (parallel,
/// deterministic). Returns SDF evaluations made.
uint64_t attachMaterials(Mesh& mesh, const eval::Program& program);

/// Area-weighted vertex normals from the faces (computeFaceWeightedNormals stores them).
std::vector<Vec3f> faceWeightedNormals(const Mesh& mesh);
void computeFaceWeightedNormals(Mesh& mesh);

}  // namespace sdfkit::mesh
