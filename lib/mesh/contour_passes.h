#pragma once
// Internal to the contour mesher (mesh/contour.h): the state one contourLevelSet() call shares
// between its passes, and the passes. The driver (contour.cpp, the only file of the mesher
// that includes OpenVDB) gathers the leaves and runs, in order:
//   1. scanLeaves (leaf_scan.cpp): per leaf, the sign-changing edges (crossing numbering) and
//      cells, and the vertex counts that give every leaf its slice of the global numbering;
//   2. computeCrossings (hermite.cpp): crossing positions and normals, the Hermite data;
//   3. marchingCubes (marching_cubes.cpp), or placeDualVertices then writeDualPolygons
//      (dual_contouring.cpp).
// Every pass runs leaf by leaf in parallel, and each output element is written by one leaf at a
// position fixed by the numbering, so the output does not depend on the thread count.
#include <tbb/enumerable_thread_specific.h>

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "core/math.h"
#include "eval/program.h"
#include "eval/prune.h"
#include "mesh/contour.h"
#include "mesh/leaf_block.h"
#include "grid/level_set.h"
#include "mesh/mesh.h"

namespace sdfkit::mesh::detail {

/// The box's signed distance at p (float formula) and its gradient (unit; the nearest face's
/// normal inside).
float boxDistance(const Aabb& box, const Vec3& p);
Vec3 boxGradient(const Aabb& box, const Vec3& p);

struct GridSampler;  // the thread's OpenVDB accessor to the level set (defined in contour.cpp)

/// Per-thread scratch of the passes (one per worker thread, made and destroyed in contour.cpp).
struct Scratch {
  Scratch();
  ~Scratch();
  std::unique_ptr<GridSampler> grid;  // reads the level set: neighbourhoods, grid normals
  std::optional<eval::Workspace> ws;  // with a program
  std::vector<Vec3> nbrP, nbrN;       // dc: Hermite data of the edges around a cell
  std::vector<float> x, y, z, d;      // a batch of points and their distances
  std::vector<uint32_t> active;       // the points of a batch still iterating
};

/// Gradients of the trilinearly interpolated grid at world points (differences over one
/// voxel): crossing normals without a program (a .vdb input). In contour.cpp, with OpenVDB.
void gridGradients(Scratch& t, const Vec3* points, size_t n, double h, Vec3* gradients);

/// What one contourLevelSet() call shares between its passes.
struct Context {
  const eval::Program* program = nullptr;  // null: a .vdb input
  const ContourOptions* opt = nullptr;
  bool dc = false;
  double h = 0.0;  // voxel size
  // Refinement, projection and diagonal tests evaluate in single precision (the mesh is stored
  // in single precision too); a point counts as on the surface when |f| < tolerance, well above
  // the float rounding of a distance (about 1e-7 of the coordinates' magnitude).
  double tolerance = 0.0;
  std::optional<Aabb> clip;        // with a program: the field is max(f, box(clip))
  std::vector<LeafData> leaves;    // in the tree's (deterministic) order
  std::vector<Neighbourhood> nbrs;  // per leaf
  // Large trees are pruned per leaf (through 128^3 and 32^3 blocks): every SDF query of the
  // mesher lies within two voxels of the leaf it is made for.
  std::unique_ptr<eval::LeafPrograms> leafPrograms;
  tbb::enumerable_thread_specific<std::unique_ptr<Scratch>>* tls = nullptr;

  const eval::Program& progFor(size_t li) const { return leafPrograms ? leafPrograms->forLeaf(li) : *program; }
  Scratch& local() const { return *tls->local(); }
  /// Evaluates the points p[t.active[j]] of leaf li, in single precision (distances into t.d[j]).
  void evalActive(size_t li, Scratch& t, const std::vector<Vec3>& p) const {
    const size_t m = t.active.size();
    t.x.resize(m), t.y.resize(m), t.z.resize(m), t.d.resize(m);
    for (size_t j = 0; j < m; ++j) {
      const Vec3& q = p[t.active[j]];
      t.x[j] = float(q.x), t.y[j] = float(q.y), t.z[j] = float(q.z);
    }
    progFor(li).eval(t.x.data(), t.y.data(), t.z.data(), m, t.d.data(), *t.ws);
    if (clip) grid::clipToBox(*clip, t.x.data(), t.y.data(), t.z.data(), m, t.d.data());
  }
};

/// Sizes of the global numbering, after pass 1.
struct Totals {
  uint32_t crossings = 0;
  uint32_t loops = 0;  // dc vertices (after splits)
  uint32_t extra = 0;  // mc centre vertices
};

/// The Hermite data: per crossing (global id), its position and unit normal, its edge's axis,
/// whether the edge's lower end is inside, and (dc with several materials) its material.
struct Crossings {
  std::vector<Vec3f> pos, nrm;
  std::vector<uint8_t> axis, minInside;
  bool materials = false;
  std::vector<int32_t> mat;
};

/// dc's vertices as seen from the crossings: slots[4 g + k] is the vertex at corner k of the
/// quad around crossing g (kNone: its cell was not found; kSplit: two vertices of a split loop,
/// listed in splits).
struct DualTopology {
  struct Split {
    uint32_t crossing;
    uint8_t pos;
    uint32_t idB, idC;
  };
  std::vector<uint32_t> slots;
  std::vector<std::vector<Split>> splits;  // per leaf
  std::vector<Vec3f> fallback;  // per vertex: its loop's mass point (for the intersection repair)
  std::vector<uint8_t> feature;  // per vertex: 0 smooth, 1 crease, 2 corner (the repair moves corners last)
};

// Pass 1 (leaf_scan.cpp). scanLeaves fills every LeafData but the bases; numberLeaves gives
// each leaf its bases in the global numbering and adds the leaves' counts to the stats.
void scanLeaves(Context& ctx);
Totals numberLeaves(std::vector<LeafData>& leaves, ContourStats& stats);

// Pass 2 (hermite.cpp). Capacity is reserved for mc's centre vertices, so that mc can move the
// positions and normals into the mesh without a reallocation.
Crossings computeCrossings(const Context& ctx, const Totals& totals);

// Pass 3, mc (marching_cubes.cpp): the loops triangulated; takes the crossings as its vertices.
// fallback: per vertex, where the intersection repair may move it (crossings: where they are;
// centre vertices: their loop's mass point).
void marchingCubes(const Context& ctx, Crossings&& xs, const Totals& totals, Mesh& mesh, std::vector<Vec3f>& fallback);

// Pass 3, dc (dual_contouring.cpp): one vertex per (sub)loop into mesh.positions/normals, and
// the quads' corners; then (the driver frees the grid in between) the polygons around every
// crossing, with their materials, grouped by material.
DualTopology placeDualVertices(const Context& ctx, const Crossings& xs, const Totals& totals, Mesh& mesh);
void writeDualPolygons(const Context& ctx, const Crossings& xs, DualTopology&& topo, Mesh& mesh, ContourStats& stats);

/// Splits quads (corners counter-clockwise, indices into `pos`) into two triangles each, along
/// the diagonal whose midpoint lies closer to the surface of `program` (evaluated with ws); without
/// a program, along the shorter diagonal. Writes 6 indices per quad to out (split_quads.cpp).
/// With `clip`, the midpoints' distances are those of the clipped field.
void splitQuads(const std::vector<std::array<uint32_t, 4>>& quads, const std::vector<Vec3f>& pos,
                const eval::Program* program, eval::Workspace* ws, uint32_t* out, const std::optional<Aabb>& clip);

}  // namespace sdfkit::mesh::detail
