#pragma once
// Self-intersections of an indexed triangle mesh, found locally and decided exactly, and their
// repair. Two triangles intersect when they meet other than through their shared vertices or
// shared edge: the definition of CGAL's PMP::self_intersections (validate::analyzeTopology
// counts the same pairs over a whole mesh). Candidates are the pairs whose bounding boxes
// overlap (a uniform grid of cells about twice the mean triangle size); each candidate is first
// tried with a floating-point plane-side test whose error bound is checked, and decided with
// CGAL's exact predicates (Epick) when that test cannot tell. CGAL's headers stay in
// self_intersections.cpp.
// Thread safety: the functions are reentrant; they parallelise internally (TBB).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <unordered_map>
#include <vector>

#include "mesh/mesh.h"

namespace sdfkit::mesh {

struct TrianglePair {
  uint32_t a = 0, b = 0;  ///< triangle indices, a < b; a == b: a degenerate triangle (collinear corners)
};

/// The intersecting pairs (sorted). A degenerate triangle is reported as the pair (t, t): its
/// neighbours touch along a segment, which CGAL counts as intersections.
std::vector<TrianglePair> selfIntersectingPairs(const Mesh& mesh);

/// What the lattice certificate (selfIntersectingPairsOnLattice) left to pairwise tests.
struct LatticeCheckStats {
  size_t uncertifiedTriangles = 0;  ///< triangles tested pair by pair (the rest are certified)
  bool fellBack = false;            ///< too many uncertified: the whole mesh went through TriangleIndex
};

/// Vertex -> its corners (3 t + k: corner k of triangle t), in triangle order (CSR): v's corners
/// are corner[start[v]] .. corner[start[v + 1] - 1]. Built in parallel; the same lists for any
/// thread count. The check and the repair below share one.
struct VertexCorners {
  std::vector<uint32_t> start, corner;
  VertexCorners() = default;
  explicit VertexCorners(const Mesh& mesh);
};

/// The same pairs as selfIntersectingPairs (exactly: the same set), found with a certificate on
/// the lattice of cubes [i h, (i+1) h]^3 (the dc cells) that proves most of the mesh free
/// without pair tests: a triangle whose cell box is covered by cells occupied by exactly one
/// vertex each, that vertex in the triangle's extended star and that star certified embedded,
/// cannot meet another such triangle (the argument is in docs/meshing.md). Only the pairs with an
/// uncertified triangle are tested. Deterministic (independent of the thread count).
/// `corners`: the mesh's VertexCorners when the caller has them (built here otherwise).
std::vector<TrianglePair> selfIntersectingPairsOnLattice(const Mesh& mesh, double h, LatticeCheckStats* stats = nullptr,
                                                         const VertexCorners* corners = nullptr);

struct Box {
  Vec3f lo, hi;
};

/// The candidate structure: triangles filed by the grid cell of their box centre (cells of twice
/// the mean triangle size), larger triangles by size class (cells of 2^k cells). Built once for a
/// mesh; queries pass a margin that keeps them exact after vertices moved (pairsOf).
class TriangleIndex {
 public:
  explicit TriangleIndex(const Mesh& mesh);
  /// Only the triangles in `subset` (sorted) are filed: queries return no other (a local index,
  /// for a repair whose result is verified on the whole mesh afterwards).
  TriangleIndex(const Mesh& mesh, const std::vector<uint32_t>& subset);
  /// For a local index: the region (cubes of side `coarse`, keys from regionKey) whose every
  /// triangle is filed. A query reaching outside it marks the index incomplete, since a triangle
  /// outside the subset might have been a candidate.
  void setRegion(double coarse, std::vector<uint64_t> sortedCells) { coarse_ = coarse, region_ = std::move(sortedCells); }
  bool incomplete() const { return incomplete_; }
  /// The region cube holding coordinate x (invCoarse = 1 / coarse): the one function the repair
  /// files triangles with and queries test the region with (any monotone function keeps a
  /// query's overlaps inside the cubes it tests, as long as both sides use the same one).
  static constexpr int64_t kRegionBias = int64_t(1) << 20;
  static int64_t regionCoord(double x, double invCoarse) { return int64_t(std::floor(x * invCoarse)); }
  static uint64_t regionKey(int64_t x, int64_t y, int64_t z) {
    return (uint64_t(x + kRegionBias) << 42) | (uint64_t(y + kRegionBias) << 21) | uint64_t(z + kRegionBias);
  }
  /// The cube coordinates of a regionKey.
  static void regionCoords(uint64_t key, int64_t c[3]) {
    c[0] = int64_t(key >> 42) - kRegionBias, c[1] = int64_t((key >> 21) & 0x1fffff) - kRegionBias;
    c[2] = int64_t(key & 0x1fffff) - kRegionBias;
  }
  /// Every intersecting pair of the mesh as indexed (vertices not moved since).
  std::vector<TrianglePair> allPairs(const Mesh& mesh) const;
  /// Triangles that moved or whose corners changed since indexing (a repair's moves and edge
  /// flips), each filed when it is added, by the cell of its box centre then (larger ones
  /// listed), so that a query meets only those near it however many there are. A triangle
  /// changed again is added again: filed where it is then, and no longer where it was.
  class Changed {
   public:
    explicit Changed(const TriangleIndex& index) : index_(&index) {}
    void add(const Mesh& mesh, uint32_t t);
    size_t size() const { return where_.size(); }

   private:
    friend class TriangleIndex;
    const TriangleIndex* index_;
    std::unordered_map<uint64_t, std::vector<uint32_t>> cells_;  // cell key -> triangles filed there
    std::vector<uint32_t> big_;                                  // larger than a cell when added
    std::unordered_map<uint32_t, uint64_t> where_;               // triangle -> its cell key, or kBig
  };
  /// The pairs with a triangle in `only`, on the mesh as it is now (exactly: candidates are
  /// tested with exact predicates). `margin` (world units): how far any vertex has moved since
  /// the triangles holding it were last filed, at indexing or in `changed` (so 0 when every
  /// triangle that moved was added to `changed` after its last move).
  std::vector<TrianglePair> pairsOf(const Mesh& mesh, const std::vector<uint32_t>& only, const Changed& changed,
                                    double margin) const;

 private:
  static constexpr uint64_t kBig = ~uint64_t(0);  // filingKey of a triangle larger than a cell
  TriangleIndex(const Mesh& mesh, const std::vector<uint32_t>& subset, bool all);
  static Box boxOf(const Mesh& m, uint32_t t);
  static double extent(const Box& b);  // the box's largest side
  /// Grid coordinate of x on an axis, for cells of `size` (cell_, or a size class's).
  uint64_t coord(double x, int axis, double size) const;
  uint64_t keyOf(const Vec3& p, double size) const;
  /// Where a triangle with box b is filed: the cell of its centre, or kBig.
  uint64_t filingKey(const Box& b) const;
  /// f(key) for every cell (of `size`) whose centre-filed triangles may overlap q grown by `grow`.
  template <class F>
  void forEachCellNear(const Box& q, double grow, double size, F&& f) const;
  int64_t findCell(uint64_t key) const;
  bool isBig(uint32_t t) const;
  /// Triangles that may overlap box q: filed in the cells near it, and the large ones.
  void candidates(const Box& q, double margin, std::vector<uint32_t>& out) const;
  double cell_ = 1.0;
  Vec3 origin_{0.0};
  std::vector<Box> box_;              // per triangle, at indexing
  std::vector<uint32_t> order_;       // filed triangles by cell
  std::vector<Box> sortedBox_;        // their boxes, in that order
  std::vector<uint64_t> cellKey_;     // sorted
  std::vector<uint32_t> cellStart_;   // into order_, one more than cellKey_
  std::vector<uint32_t> big_;         // sorted: the triangles larger than a cell
  struct Level {                      // big_ by size: no larger than 2^k cells, filed by centre
    double size;                      // 2^k cell_
    std::vector<uint64_t> key;        // sorted cell keys (keyOf at this size)
    std::vector<uint32_t> start;      // into tris, one more than key
    std::vector<uint32_t> tris;
  };
  std::vector<Level> levels_;
  double coarse_ = 0.0;               // a local index's region (setRegion)
  std::vector<uint64_t> region_;
  mutable bool incomplete_ = false;
};

/// Whether triangles a and b of the mesh intersect (CGAL's definition; exact).
bool trianglesIntersect(const Mesh& mesh, uint32_t a, uint32_t b);
/// The same for two triangles given by vertex ids (equal ids: a shared vertex) and corners.
bool trianglesIntersect(const uint32_t ia[3], const Vec3f pa[3], const uint32_t ib[3], const Vec3f pb[3]);

struct RepairStats {
  size_t initialPairs = 0;   ///< intersecting pairs found before the repair
  size_t movedVertices = 0;  ///< vertices moved toward their fallback position
  size_t flippedEdges = 0;   ///< edges flipped (a quad split along its other diagonal)
  size_t smoothedVertices = 0;  ///< last resort: vertices moved toward their neighbours' centroid
  size_t unflippedEdges = 0;  ///< flips undone once the vertices had gone back
  size_t pulledBackVertices = 0;  ///< moved vertices brought back (part of the way) toward where they were
  size_t rounds = 0;         ///< detect-repair rounds, of every attempt (the counts above: the last attempt's)
  size_t remainingPairs = 0; ///< pairs left after the repair (0 unless it gave up)
  size_t uncertifiedTriangles = 0;  ///< lattice check: triangles that needed pair tests (all, without it)
};

/// Removes self-intersections by local moves, verified: every triangle that takes part in an
/// intersecting pair has its vertices moved halfway, then all the way, to their fallback
/// positions (dc: the mass point of the vertex's loop; mc: the crossings stay, centre vertices go
/// to their loop's mass point), plain vertices before feature vertices, projected onto the surface
/// by `project` when given; then its longest edge (the diagonal of its quad) is flipped, when the
/// flip keeps the mesh 2-manifold; then the corners of the triangles around it move; as a last
/// resort a corner moves toward the centroid of its neighbours when that lowers its count of pairs. After each round the changed triangles are tested again against their
/// neighbourhood, until no pair is left or `maxRounds` have run. Once none is left, every moved
/// vertex goes back toward its input position as far as its triangles stay free (exact tests)
/// and flips whose quad's own diagonal is free again are undone. Connectivity stays closed,
/// 2-manifold and oriented (moves keep it; a flip replaces two triangles by two with the same
/// boundary). `fallback` has one position per vertex.
/// Moves points (the new positions of the given vertices) onto the surface, in place.
using Projector = std::function<void(const std::vector<uint32_t>& vertices, std::vector<Vec3f>& points)>;
/// `feature` (empty, or one per vertex: 0 plain, 1 crease, 2 corner): features move only after the
/// plain vertices of their triangle.
/// `pinCornersFirst`: first repair with the corners (feature 2) kept in place (their fallback is
/// their position, and the last resort does not move them either) and, only if that leaves pairs, start again from the input with `fallback`
/// (projected, then, if pairs remain, not projected). The pinned fallbacks are made only when
/// the check finds pairs.
/// `latticeH` > 0: the first check (of the whole input) uses selfIntersectingPairsOnLattice with
/// that cell size (dc meshes, whose vertices lie in their cells); the index for the repair rounds
/// is built only when pairs were found.
RepairStats repairSelfIntersections(Mesh& mesh, const std::vector<Vec3f>& fallback, const std::vector<uint8_t>& feature = {},
                                    const Projector& project = {}, bool pinCornersFirst = false,
                                    int maxRounds = 48, double latticeH = 0.0);

struct CollapseStats {
  size_t initialPairs = 0;     ///< pairs found (over the whole mesh) before
  size_t collapses = 0;        ///< edges collapsed
  size_t removedVertices = 0;  ///< vertices no triangle used any more, dropped
  size_t remainingPairs = 0;   ///< pairs left (over the whole mesh; 0: verified free)
};

/// The last resort after repairSelfIntersections leaves pairs (sub-voxel crumbs of a fractal,
/// folded in ways no vertex move undoes): collapses edges of the intersecting triangles, the
/// shortest first, each to its midpoint or either end, keeping a collapse only when it satisfies
/// the link condition (the mesh stays closed, 2-manifold and oriented), creates no degenerate
/// triangle and no vertex at another vertex's position, and lowers the count of intersecting
/// pairs around it (exact tests against every triangle within `reach` of the pairs). Repeats
/// until no pair is left or no collapse helps, then drops the two triangles of each collapse
/// and the unused vertices (normals, colours and triangle materials follow) and counts the pairs
/// left over the whole mesh. Deterministic (serial, in triangle order).
CollapseStats collapseRemainingIntersections(Mesh& mesh, double reach, int maxCollapses = 10000);

}  // namespace sdfkit::mesh
