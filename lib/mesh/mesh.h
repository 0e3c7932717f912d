#pragma once
// The flat indexed triangle mesh that travels between meshers, post-processing and
// writers. Plain data; cheap to hand to tinygltf or convert to OpenMesh.
#include <cstdint>
#include <string>
#include <vector>

#include "core/material.h"
#include "core/math.h"

namespace sdfkit::mesh {

struct Mesh {
  std::vector<Vec3f> positions;       ///< world space
  std::vector<Vec3f> normals;         ///< unit, outward; empty or one per position
  std::vector<uint32_t> indices;      ///< 3 per triangle, counter-clockwise seen from outside
  std::vector<int32_t> triangleMaterial;  ///< one per triangle (index into materials); may be empty
  std::vector<Material> materials;    ///< materials[0] is the default material
  /// Linear RGB per vertex (the blended base colour of the scene's materials there); empty
  /// unless asked for (pipeline MeshOptions::vertex_colors). The glTF (COLOR_0) and PLY (red,
  /// green, blue: sRGB bytes) writers write it; the PLY reader reads it back.
  std::vector<Vec3f> colors;

  size_t triangleCount() const { return indices.size() / 3; }
  size_t vertexCount() const { return positions.size(); }
};

/// A contiguous range of triangles sharing a material (after sortByMaterial()).
struct MaterialRun {
  int32_t material = 0;
  size_t firstTriangle = 0;
  size_t triangleCount = 0;
};

/// Stable-sorts triangles by material so that each material is one contiguous run.
void sortByMaterial(Mesh& mesh);
/// Runs of equal material, in order. Requires sortByMaterial() (or a single material).
std::vector<MaterialRun> materialRuns(const Mesh& mesh);

/// Edge-based topology facts computed without third-party code (validate/ adds CGAL's).
struct Topology {
  size_t boundaryEdges = 0;        ///< edges used by exactly one triangle
  size_t nonManifoldEdges = 0;     ///< edges used by three or more triangles
  size_t misorientedEdges = 0;     ///< edges whose two triangles traverse them in the same direction
  size_t nonManifoldVertices = 0;  ///< vertices whose triangle fan is not a single disk (or half-disk)
  size_t degenerateTriangles = 0;  ///< triangles with a repeated vertex index or zero area
  size_t components = 0;           ///< connected components (by shared edges)
  long long euler = 0;             ///< V - E + F over referenced vertices
  double signedVolume = 0.0;       ///< divergence theorem; positive for outward orientation
  double area = 0.0;
  bool closed() const { return boundaryEdges == 0 && nonManifoldEdges == 0; }
  bool manifold() const { return nonManifoldEdges == 0 && nonManifoldVertices == 0; }
  bool oriented() const { return misorientedEdges == 0; }
};

Topology analyzeTopology(const Mesh& mesh);

/// World-space box of the positions.
Aabb boundsOf(const Mesh& mesh);
/// For a mesh without triangles: "the mesh has no triangles", and for one with vertices
/// "(N vertices and no faces: a point cloud?)" after it (readers' and samplers' messages).
std::string noTrianglesMessage(const Mesh& mesh);

}  // namespace sdfkit::mesh
