#pragma once
// Meshers 2 and 3: marching cubes (mc) and dual contouring (dc) over the sparse level set.
//
// Both share one topology engine. For every cell (eight voxel centres) with a sign change,
// the surface's intersection with the cell's faces is decided face by face with Nielsen and
// Hamann's asymptotic decider, computed from the face's four values only, so two cells
// sharing a face always agree. The face segments chain into closed loops on the cell's
// boundary; the loops of all cells form a closed 2-manifold polygon mesh whose vertices are
// the edge crossings.
//  - mc outputs that polygon mesh, triangulated (loops of 5 or more edges get a centre vertex
//    projected onto the surface). Edge crossings are refined on the analytic SDF with
//    Illinois regula falsi, not only interpolated between samples.
//  - dc outputs its dual: one vertex per loop, placed by a QEF over the loop's Hermite data
//    (exact crossings and gradient normals; SVD-style pseudo-inverse with truncation, biased to
//    the mass point, clamped to the cell), one quad per crossing. The dual of a closed
//    2-manifold is a closed 2-manifold; the one case where it would not be — two loops of
//    neighbouring cells joined across an ambiguous face twice — is detected and repaired by
//    splitting the lower cell's loop with a chord (as in manifold dual contouring), which
//    keeps the result closed and 2-manifold.
// Then both run a verified repair of self-intersections (mesh/self_intersections.h): the
// triangle pairs that intersect are found locally with exact predicates, their vertices moved
// toward their loops' mass points and, where that is not enough, quads split the other way,
// until none is left (stats.remainingIntersections counts what a repair could not remove).
// Guarantees: indexed, closed, 2-manifold, outward-oriented for a closed level set; free of
// self-intersections when stats.remainingIntersections is 0 (it is on every test scene). Not
// guaranteed: features thinner than a voxel (counted in the stats).
// The implementation: contour.cpp (driver) and the passes listed in contour_passes.h.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/material.h"
#include "eval/program.h"
#include "grid/level_set.h"
#include "mesh/mesh.h"

namespace sdfkit::mesh {

enum class ContourMethod { MarchingCubes, DualContouring };

struct ContourOptions {
  int refineIterations = 6;        ///< regula falsi steps per edge crossing on the analytic SDF
  double qefTruncation = 0.1;      ///< singular values below this fraction of the largest are dropped
  /// Find self-intersecting triangle pairs and repair them (mesh/self_intersections.h). Off only
  /// to measure what the repair costs or to see the unrepaired mesh.
  bool repairIntersections = true;
  /// The repair's last resort (collapseRemainingIntersections) where vertex moves and flips
  /// leave pairs; it changes the connectivity there (off for tiles, whose seams must match).
  bool collapseEdges = true;
  std::vector<Material> materials; ///< copied into the mesh
  /// The box the level set was clipped to (grid::sample: max(f, box)). With a program, the
  /// mesher refines crossings, normals and vertices on the same clipped field, so the box's faces
  /// come out flat and sharp and no vertex leaves the box. Unset: the program as it is.
  std::optional<Aabb> clipBoundsWS;
};

struct ContourStats {
  uint64_t cells = 0;             ///< cells with a sign change
  uint64_t crossings = 0;         ///< edge crossings (mc vertices)
  uint64_t loops = 0;             ///< surface loops (dc vertices before splits)
  uint64_t ambiguousFaces = 0;    ///< faces decided by the asymptotic decider (4 crossings)
  uint64_t splitLoops = 0;        ///< dc loops split to keep the mesh manifold
  uint64_t unresolvedEdges = 0;   ///< crossings whose four cells were not all found (should be 0)
  uint64_t thinPossible = 0;      ///< same-sign edges whose end distances do not cover the edge
  uint64_t thinDetected = 0;      ///< of those, edges whose midpoint is over 0.02 voxel on the other side (missed features)
  std::optional<Aabb> thinBoxWS;  ///< world-space box of those midpoints (when thinDetected > 0)
  /// Up to 256 of those midpoints, in leaf order (the same for every thread count): where to look.
  std::vector<Vec3f> thinSamples;
  uint64_t intersectingPairs = 0;    ///< self-intersecting triangle pairs found before the repair
  uint64_t repairedVertices = 0;     ///< vertices the repair moved toward their mass point
  uint64_t flippedEdges = 0;         ///< quad diagonals the repair flipped and kept (flips it undid are not counted)
  uint64_t remainingIntersections = 0;  ///< pairs left after the repair (0: verified free)
  uint64_t collapsedEdges = 0;  ///< edges collapsed by the last resort (collapseRemainingIntersections)
  uint64_t uncertifiedTriangles = 0;    ///< triangles the intersection check tested pair by pair
  uint64_t sdfEvaluations = 0;
  double seconds = 0.0;
  std::vector<std::pair<std::string, double>> phaseSeconds;  ///< wall time per phase, in order
};

/// `program` may be null (a .vdb input): crossings are then interpolated linearly and normals
/// come from the grid. The level set is shared, not copied; pass it as an rvalue (std::move)
/// to let the mesher free the grid as soon as it has read it (lower peak memory).
Mesh contourLevelSet(grid::LevelSet levelSet, const eval::Program* program, ContourMethod method,
                     const ContourOptions& options, ContourStats* stats = nullptr);

}  // namespace sdfkit::mesh
