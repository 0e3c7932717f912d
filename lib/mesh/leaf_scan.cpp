// Pass 1 of the contour mesher: per leaf, the edge crossings (one per sign-changing edge from a
// leaf voxel to its +x/+y/+z neighbour), the cells with a sign change and their vertex counts
// (for the global numbering), and the thin-feature checks. See contour_passes.h.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cmath>

#include "core/parallel.h"
#include "mesh/cell_topology.h"
#include "mesh/contour_passes.h"

namespace sdfkit::mesh::detail {

namespace {

/// Sign and near-surface bit rows over z for every (x, y) of a leaf's value block: bit z + 1 of
/// neg[x + 1][y + 1] is set when the value at local (x, y, z) is negative, of near[..] when its
/// magnitude is below a voxel. One row answers a question for eight cells or edges at once.
struct SignRows {
  uint16_t neg[kB][kB], near[kB][kB];
  SignRows(const float* B, double h) {
    for (int x = 0; x < kB; ++x)
      for (int y = 0; y < kB; ++y) {
        const float* row = B + (x * kB + y) * kB;
        uint16_t n = 0, c = 0;
        for (int z = 0; z < kB; ++z) {
          n |= uint16_t((row[z] < 0.0f) << z);
          c |= uint16_t((double(std::abs(row[z])) < h) << z);
        }
        neg[x][y] = n, near[x][y] = c;
      }
  }
  uint32_t N0(int x, int y) const { return uint32_t(neg[x + 1][y + 1]); }
  uint32_t C0(int x, int y) const { return uint32_t(near[x + 1][y + 1]); }
};

/// Midpoints of same-sign edges that may hide a feature thinner than a voxel, in single
/// precision, with the sign of the edge's ends (md).
struct ThinCandidates {
  std::vector<float> mx, my, mz, md;
  void clear() { mx.clear(), my.clear(), mz.clear(), md.clear(); }
};

/// The leaf's own crossings (rowBits, rowPrefix, ownCount) and its thin-feature candidates.
/// Returns the number of own crossings.
uint32_t numberOwnEdges(LeafData& L, const SignRows& S, const float* B, double h, ThinCandidates& thin) {
  uint32_t count = 0;
  for (int x = 0; x < 8; ++x)
    for (int y = 0; y < 8; ++y) {
      const int row = x * 8 + y;
      const uint32_t n0 = S.N0(x, y);
      const uint32_t e[3] = {((n0 ^ S.N0(x + 1, y)) >> 1) & 0xffu, ((n0 ^ S.N0(x, y + 1)) >> 1) & 0xffu, ((n0 ^ (n0 >> 1)) >> 1) & 0xffu};
      L.rowPrefix[row] = uint16_t(count);
      L.rowBits[row] = e[0] | (e[1] << 8) | (e[2] << 16);
      count += uint32_t(popcount64(L.rowBits[row]));
      // Same-sign edges whose ends are both within a voxel of the surface: possibly a
      // feature thinner than a voxel between them (checked at the midpoint, checkThin()).
      const uint32_t c0 = S.C0(x, y);
      const uint32_t both[3] = {((c0 & S.C0(x + 1, y)) >> 1) & 0xffu & ~e[0], ((c0 & S.C0(x, y + 1)) >> 1) & 0xffu & ~e[1],
                                ((c0 & (c0 >> 1)) >> 1) & 0xffu & ~e[2]};
      for (int a = 0; a < 3; ++a)
        for (uint32_t bits = both[a]; bits; bits &= bits - 1) {
          const int z = __builtin_ctz(bits);
          const float v0 = blockValue(B, x, y, z);
          const float v1 = blockValue(B, x + (a == 0), y + (a == 1), z + (a == 2));
          if (!(std::abs(double(v0)) + std::abs(double(v1)) < h)) continue;
          L.thinPossible++;
          const glm::ivec3 c = L.origin + glm::ivec3(x, y, z);
          thin.mx.push_back(float((c.x + (a == 0 ? 0.5 : 0.0)) * h));
          thin.my.push_back(float((c.y + (a == 1 ? 0.5 : 0.0)) * h));
          thin.mz.push_back(float((c.z + (a == 2 ? 0.5 : 0.0)) * h));
          thin.md.push_back(v0 < 0.0f ? -1.0f : 1.0f);
        }
    }
  L.ownCount = uint16_t(count);
  return count;
}

/// The edges into the leaf from lower blocks without a leaf (lowBits, lowPrefix), numbered
/// after the own crossings. Returns the running count.
uint32_t numberLowEdges(LeafData& L, const Neighbourhood& N, const SignRows& S, uint32_t count) {
  for (int a = 0; a < 3; ++a) {
    L.lowPrefix[a] = uint16_t(count - L.ownCount);
    if (N.leaf[kSelf - (a == 0 ? 9 : a == 1 ? 3 : 1)] >= 0) continue;  // that leaf owns these edges
    for (int p = 0; p < 8; ++p) {
      uint64_t m = 0;
      if (a == 0) m = ((S.N0(-1, p) ^ S.N0(0, p)) >> 1) & 0xffu;         // bits q = z
      else if (a == 1) m = ((S.N0(p, -1) ^ S.N0(p, 0)) >> 1) & 0xffu;    // bits q = z
      else for (int q = 0; q < 8; ++q) m |= uint64_t(((S.N0(p, q) ^ (S.N0(p, q) >> 1)) & 1u)) << q;  // z = -1 to 0
      L.lowBits[a] |= m << (p * 8);
    }
    count += uint32_t(popcount64(L.lowBits[a]));
  }
  return count;
}

/// A missed sign change counts when the midpoint is at least this many voxels on the other side:
/// a shallower one is the surface grazing the edge (a cap 0.01 voxel deep on blob.json's torus
/// at 128), which moves the mesh by less than the meshers' own error and that a finer voxel would
/// only move elsewhere.
constexpr double kThinDepthVoxels = 0.02;

/// Evaluates the thin-feature candidates: a midpoint of the other sign (by more than
/// kThinDepthVoxels) is a feature the grid missed.
void checkThin(const Context& ctx, size_t li, Scratch& t, const ThinCandidates& thin, LeafData& L) {
  if (!ctx.program || thin.mx.empty()) return;
  t.d.resize(thin.mx.size());
  ctx.progFor(li).eval(thin.mx.data(), thin.my.data(), thin.mz.data(), thin.mx.size(), t.d.data(), *t.ws);
  // The grid holds the clipped field max(f, box(bounds)): its midpoints must be too, or every
  // edge on a face of the bounds where the solid is cut would count as a missed feature.
  if (ctx.clip) grid::clipToBox(*ctx.clip, thin.mx.data(), thin.my.data(), thin.mz.data(), thin.mx.size(), t.d.data());
  for (size_t i = 0; i < thin.mx.size(); ++i)
    if ((t.d[i] < 0.0f) != (thin.md[i] < 0.0f) && std::abs(double(t.d[i])) > kThinDepthVoxels * ctx.h) {
      L.thinDetected++;
      L.thinPoints.emplace_back(thin.mx[i], thin.my[i], thin.mz[i]);
    }
}

/// The cells with a sign change that the leaf owns, with their loop counts (dc: after splits)
/// or centre-vertex counts (mc: loops of five or more edges).
void findCells(const Context& ctx, LeafData& L, const Neighbourhood& N, const SignRows& S, const float* B) {
  float v[8];
  CellLoops scratch;
  SubLoop subs[12];
  const bool lowerGaps = N.leaf[kSelf - 9] < 0 || N.leaf[kSelf - 3] < 0 || N.leaf[kSelf - 1] < 0 || N.leaf[kSelf - 12] < 0 ||
                         N.leaf[kSelf - 10] < 0 || N.leaf[kSelf - 4] < 0 || N.leaf[0] < 0;
  const int first = lowerGaps ? -1 : 0;
  for (int x = first; x < 8; ++x)
    for (int y = first; y < 8; ++y) {
      // Cells (x, y, z) whose eight corners are not all of one sign, for all z at once.
      const uint32_t r[4] = {S.N0(x, y), S.N0(x + 1, y), S.N0(x, y + 1), S.N0(x + 1, y + 1)};
      const uint32_t all = r[0] & r[1] & r[2] & r[3], any = r[0] | r[1] | r[2] | r[3];
      uint32_t mixed = ((any | (any >> 1)) & ~(all & (all >> 1))) >> (first + 1);
      mixed &= (1u << (8 - first)) - 1u;
      for (; mixed; mixed &= mixed - 1) {
        const int z = __builtin_ctz(mixed) + first;
        if ((x < 0 || y < 0 || z < 0) && !ownsCell(N, x, y, z)) continue;
        cellCorners(B, x, y, z, v);
        L.cells.push_back(packCell(x, y, z));
        const CellLoops& cl = cellLoops(v, scratch);
        L.ambiguous += uint64_t(cl.ambiguous);
        if (ctx.dc) {
          int ns = cl.count;
          if (cl.ambiguous) {
            bool split[3];
            splitFaces(cl, B, x, y, z, split);
            ns = buildSubLoops(cl, split, subs);
          }
          L.splits += uint64_t(ns - cl.count);
          L.loopCount += uint32_t(ns);
        } else {
          for (int i = 0; i < cl.count; ++i) L.extraCount += cl.len(i) >= 5 ? 1u : 0u;
        }
      }
    }
}

}  // namespace

void scanLeaves(Context& ctx) {
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, ctx.leaves.size(), 4), [&](const tbb::blocked_range<size_t>& r) {
    Scratch& t = ctx.local();
    float B[kB * kB * kB];
    ThinCandidates thin;
    for (size_t li = r.begin(); li < r.end(); ++li) {
      LeafData& L = ctx.leaves[li];
      const Neighbourhood& N = ctx.nbrs[li];
      fillBlock(ctx.leaves, N, B);
      const SignRows S(B, ctx.h);
      thin.clear();
      const uint32_t own = numberOwnEdges(L, S, B, ctx.h, thin);
      L.crossingCount = numberLowEdges(L, N, S, own);
      checkThin(ctx, li, t, thin, L);
      findCells(ctx, L, N, S, B);
    }
  });
}

Totals numberLeaves(std::vector<LeafData>& leaves, ContourStats& stats) {
  Totals n;
  for (LeafData& L : leaves) {
    L.crossingBase = n.crossings;
    n.crossings += L.crossingCount;
    L.loopBase = n.loops;
    n.loops += L.loopCount;
    L.extraBase = n.extra;
    n.extra += L.extraCount;
    stats.thinPossible += L.thinPossible;
    stats.thinDetected += L.thinDetected;
    for (const Vec3f& p : L.thinPoints) {
      if (!stats.thinBoxWS) stats.thinBoxWS = Aabb{Vec3(p), Vec3(p)};
      stats.thinBoxWS->min = glm::min(stats.thinBoxWS->min, Vec3(p));
      stats.thinBoxWS->max = glm::max(stats.thinBoxWS->max, Vec3(p));
      if (stats.thinSamples.size() < 256) stats.thinSamples.push_back(p);
    }
    L.thinPoints = std::vector<Vec3f>();
    stats.cells += L.cells.size();
    stats.ambiguousFaces += L.ambiguous;
    stats.splitLoops += L.splits;
  }
  stats.crossings = n.crossings;
  stats.loops = n.loops - stats.splitLoops;
  return n;
}

}  // namespace sdfkit::mesh::detail
