#pragma once
// Mesh post-processing through OpenMesh: decimation with error control, vertex welding,
// removal of degenerate triangles. Every operation keeps a closed 2-manifold closed and
// 2-manifold (OpenMesh's collapse checks refuse topology-changing collapses).
#include <cstdint>

#include "core/versions.h"
#include "eval/program.h"
#include "mesh/mesh.h"

namespace sdfkit::mesh {

struct DecimateOptions {
  double maxError = 0.0;     ///< world units: no removed vertex ends farther than this from the
                             ///< simplified surface (OpenMesh ModHausdorff); 0 = no error bound
  size_t maxTriangles = 0;   ///< stop at this many triangles; 0 = as far as maxError allows
  double maxNormalDeviationDeg = 60.0;  ///< refuse collapses that turn a face by more (no flips)
  /// Test intersections once per vertex update (the edge the decimater will keep) instead of once
  /// per edge: the same result, 2-3 times faster. false only for the test that shows the same result.
  bool testChosenEdgeOnly = true;
};

struct PostStats {
  size_t trianglesBefore = 0, trianglesAfter = 0;
  size_t weldedVertices = 0;
  size_t degenerateRemoved = 0;
  size_t decimationRetries = 0;  ///< decimations run again (vertices locked) to avoid an intersection
  bool decimationKeptInput = false;  ///< no intersection-free decimation was found: the input was kept
  double seconds = 0.0;
};

/// Removes zero-area triangles by collapsing their shortest edge that passes the link condition
/// (the test of OpenMesh's is_collapse_ok, done on the indexed mesh), so a closed 2-manifold
/// stays one; normals of the remaining vertices are kept. With `weld`, first merges vertices with
/// bit-identical positions (for soups such as STL imports; welding can join surfaces that only
/// touch, which is why it is off for sdfkit's own meshers) and drops triangles that became
/// degenerate. Triangle materials are kept.
void weldAndClean(Mesh& mesh, bool weld, PostStats* stats = nullptr);

/// Quadric-error decimation (Garland-Heckbert priority) bounded by a Hausdorff tolerance and a
/// normal-flip guard. Collapses that would make triangles intersect are refused, and the result
/// is verified (mesh/self_intersections.h): an intersection-free input gives an
/// intersection-free output (the input itself, with stats.decimationKeptInput, if four attempts
/// with the vertices around remaining pairs locked all failed). Normals are recomputed from `program` when given, else from the faces.
/// Throws Error(InvalidInput) if neither bound is set.
void decimate(Mesh& mesh, const DecimateOptions& options, const eval::Program* program, PostStats* stats = nullptr);

/// OpenMesh, as this module was compiled with it.
std::vector<LibraryVersion> libraryVersions();

}  // namespace sdfkit::mesh
