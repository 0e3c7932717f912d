// Self-intersection tests of indexed meshes; see self_intersections.h. The only file of lib/mesh
// that includes CGAL (kernel predicates only: they compile quickly, unlike PMP).
#include "core/parallel.h"
#include "mesh/self_intersections.h"

#include <cmath>
#include <tuple>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/intersections.h>
#include <tbb/blocked_range.h>
#include <tbb/combinable.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <memory>
#include <optional>
#include <glm/gtc/constants.hpp>
#include <cmath>

namespace sdfkit::mesh {

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using P3 = K::Point_3;

inline P3 cp(const Vec3f& p) { return P3(double(p.x), double(p.y), double(p.z)); }

/// Sign of the side of q relative to the plane through a, b, c when the floating-point value is
/// certain (error bound well below its magnitude); 0 when it is not.
inline int certainSide(const Vec3f& a, const Vec3f& b, const Vec3f& c, const Vec3f& q) {
  const double bx = double(b.x) - a.x, by = double(b.y) - a.y, bz = double(b.z) - a.z;
  const double cx = double(c.x) - a.x, cy = double(c.y) - a.y, cz = double(c.z) - a.z;
  const double qx = double(q.x) - a.x, qy = double(q.y) - a.y, qz = double(q.z) - a.z;
  const double nx = by * cz - bz * cy, ny = bz * cx - bx * cz, nz = bx * cy - by * cx;
  const double s = nx * qx + ny * qy + nz * qz;
  const double mag = (std::abs(bx) + std::abs(by) + std::abs(bz)) * (std::abs(cx) + std::abs(cy) + std::abs(cz)) *
                     (std::abs(qx) + std::abs(qy) + std::abs(qz));
  if (std::abs(s) <= 1e-12 * mag) return 0;
  return s > 0 ? 1 : -1;
}

/// True when q0 and q1 lie certainly strictly on the same side of the plane of triangle (a, b, c).
inline bool certainlySameSide(const Vec3f& a, const Vec3f& b, const Vec3f& c, const Vec3f& q0, const Vec3f& q1) {
  const int s0 = certainSide(a, b, c, q0);
  return s0 != 0 && s0 == certainSide(a, b, c, q1);
}

/// True when, projected onto the coordinate plane most orthogonal to a's normal, some edge line of
/// either triangle certainly separates them (a margin far above rounding): then they are disjoint
/// in 3D too. Decides the common coplanar pairs of flat regions without exact arithmetic.
/// The two axes (u, w) of the coordinate plane most orthogonal to triangle (p, q, r)'s normal.
inline void projectionAxes(const Vec3f& p, const Vec3f& q, const Vec3f& r, int& u, int& w) {
  const Vec3 an = glm::abs(glm::cross(Vec3(q) - Vec3(p), Vec3(r) - Vec3(p)));
  const int drop = an.x >= an.y && an.x >= an.z ? 0 : an.y >= an.z ? 1 : 2;
  u = (drop + 1) % 3, w = (drop + 2) % 3;
}

bool separatedInPlane(const Vec3f a[3], const Vec3f b[3]) {
  int u, w;
  projectionAxes(a[0], a[1], a[2], u, w);
  auto sepBy = [&](const Vec3f t[3], const Vec3f o[3]) {
    // Orientation of t in the plane, so that "outside" an edge is well defined.
    const double ta = (double(t[1][u]) - t[0][u]) * (double(t[2][w]) - t[0][w]) -
                      (double(t[1][w]) - t[0][w]) * (double(t[2][u]) - t[0][u]);
    if (ta == 0.0) return false;
    const double sg = ta > 0 ? 1.0 : -1.0;
    for (int e = 0; e < 3; ++e) {
      const Vec3f &p = t[e], &q = t[(e + 1) % 3];
      const double ex = double(q[u]) - p[u], ey = double(q[w]) - p[w];
      bool allOut = true;
      for (int k = 0; k < 3 && allOut; ++k) {
        const double dx = double(o[k][u]) - p[u], dy = double(o[k][w]) - p[w];
        const double c = sg * (ex * dy - ey * dx);
        allOut = c < -1e-9 * (std::abs(ex) + std::abs(ey)) * (std::abs(dx) + std::abs(dy));
      }
      if (allOut) return true;
    }
    return false;
  };
  return sepBy(a, b) || sepBy(b, a);
}

/// For two triangles sharing only the corner v (a = (v, a1, a2), b = (v, b1, b2)): true when,
/// projected onto the coordinate plane most orthogonal to a's normal, the line of one of the four
/// edges at v certainly has its own triangle's third corner on one side and the other triangle's
/// two far corners on the other (margins far above rounding), and both triangles are certainly
/// not degenerate there. The projections then meet only at v, and each triangle projects
/// one-to-one, so in 3D they meet only at v. Decides the pairs of a
/// flat fan (coplanar triangles around a vertex, as decimation ranks them by the thousand) without
/// CGAL's exact coplanar predicates, whose filters fail on planes parallel to a coordinate plane.
bool separatedAtSharedVertex(const Vec3f& v, const Vec3f& a1, const Vec3f& a2, const Vec3f& b1, const Vec3f& b2) {
  int u, w;
  projectionAxes(v, a1, a2, u, w);
  // Sign of the side of q from the line v -> e (0 when not certain).
  auto side = [&](const Vec3f& e, const Vec3f& q) {
    const double ex = double(e[u]) - v[u], ey = double(e[w]) - v[w];
    const double dx = double(q[u]) - v[u], dy = double(q[w]) - v[w];
    const double c = ex * dy - ey * dx;
    if (std::abs(c) <= 1e-9 * (std::abs(ex) + std::abs(ey)) * (std::abs(dx) + std::abs(dy))) return 0;
    return c > 0 ? 1 : -1;
  };
  auto splits = [&](const Vec3f& e, const Vec3f& own, const Vec3f& o1, const Vec3f& o2) {
    const int s = side(e, own);
    return s != 0 && side(e, o1) == -s && side(e, o2) == -s;
  };
  // Both triangles certainly non-degenerate in the projection (so each projects one-to-one; a
  // degenerate triangle, e.g. two corners at one point, is left to the exact tests as before).
  if (side(a1, a2) == 0 || side(b1, b2) == 0) return false;
  return splits(a1, a2, b1, b2) || splits(a2, a1, b1, b2) || splits(b1, b2, a1, a2) || splits(b2, b1, a1, a2);
}

bool degenerate(const Mesh& m, uint32_t t) {
  const uint32_t* v = &m.indices[3 * size_t(t)];
  if (v[0] == v[1] || v[1] == v[2] || v[0] == v[2]) return true;
  return CGAL::collinear(cp(m.positions[v[0]]), cp(m.positions[v[1]]), cp(m.positions[v[2]]));
}

inline bool overlap(const Box& a, const Box& b) {
  return a.lo.x <= b.hi.x && b.lo.x <= a.hi.x && a.lo.y <= b.hi.y && b.lo.y <= a.hi.y && a.lo.z <= b.hi.z &&
         b.lo.z <= a.hi.z;
}

/// Per vertex: whether its fan is certainly embedded. Projected onto the plane normal to the
/// fan's mean normal, every triangle is positively oriented (with a margin well above rounding)
/// and the angles at the vertex add up to 2 pi: a closed fan whose projection winds once, so it
/// covers each direction once and no two of its triangles meet other than along their shared
/// edge or at the vertex. Pairs sharing such a vertex need no test. Conservative: a fan it cannot
/// certify (open, non-manifold, steep, degenerate) is tested pair by pair.
std::vector<uint8_t> embeddedFans(const Mesh& m) {
  const size_t nv = m.positions.size();
  const VertexCorners inc(m);
  std::vector<uint8_t> safe(nv, 0);
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, nv, 4096), [&](const tbb::blocked_range<size_t>& r) {
    std::vector<uint32_t> as, bs;
    for (size_t v = r.begin(); v < r.end(); ++v) {
      const uint32_t b0 = inc.start[v], b1 = inc.start[v + 1];
      if (b1 - b0 < 3) continue;
      const Vec3 c(m.positions[v]);
      Vec3 nsum(0.0);
      as.clear(), bs.clear();
      for (uint32_t i = b0; i < b1; ++i) {
        const uint32_t* tv = &m.indices[3 * size_t(inc.corner[i] / 3)];
        const uint32_t k = inc.corner[i] % 3;
        const uint32_t a = tv[(k + 1) % 3], b = tv[(k + 2) % 3];
        as.push_back(a), bs.push_back(b);
        nsum += glm::cross(Vec3(m.positions[a]) - c, Vec3(m.positions[b]) - c);
      }
      std::sort(as.begin(), as.end()), std::sort(bs.begin(), bs.end());
      if (as != bs || std::adjacent_find(as.begin(), as.end()) != as.end()) continue;  // not one closed fan
      const double ln = glm::length(nsum);
      if (!(ln > 0.0)) continue;
      const Vec3 d = nsum / ln;
      const Vec3 e1 = glm::normalize(std::abs(d.x) < 0.6 ? glm::cross(d, Vec3(1, 0, 0)) : glm::cross(d, Vec3(0, 1, 0)));
      const Vec3 e2 = glm::cross(d, e1);
      // Every projected triangle positively oriented: the ring winds around the vertex a whole
      // number of times, counted as the sectors that hold the direction e1 (each sector is
      // under pi, so it holds e1 when its first edge is at or below it and its second above).
      int winding = 0;
      bool ok = true;
      for (uint32_t i = b0; i < b1 && ok; ++i) {
        const uint32_t* tv = &m.indices[3 * size_t(inc.corner[i] / 3)];
        const uint32_t k = inc.corner[i] % 3;
        const Vec3 pa = Vec3(m.positions[tv[(k + 1) % 3]]) - c, pb = Vec3(m.positions[tv[(k + 2) % 3]]) - c;
        const double ax = glm::dot(pa, e1), ay = glm::dot(pa, e2), bx = glm::dot(pb, e1), by = glm::dot(pb, e2);
        const double cr = ax * by - ay * bx;
        ok = cr > 1e-9 * (std::abs(ax) + std::abs(ay)) * (std::abs(bx) + std::abs(by));
        if (ay <= 0.0 && by > 0.0) ++winding;  // with cr > 0 the sector crosses +e1, not -e1
      }
      safe[v] = ok && winding == 1;
    }
  });
  return safe;
}

}  // namespace

bool trianglesIntersect(const Mesh& m, uint32_t a, uint32_t b) {
  const uint32_t* ha = &m.indices[3 * size_t(a)];
  const uint32_t* hb = &m.indices[3 * size_t(b)];
  const Vec3f pa[3] = {m.positions[ha[0]], m.positions[ha[1]], m.positions[ha[2]]};
  const Vec3f pb[3] = {m.positions[hb[0]], m.positions[hb[1]], m.positions[hb[2]]};
  return trianglesIntersect(ha, pa, hb, pb);
}

bool trianglesIntersect(const uint32_t ha[3], const Vec3f pa[3], const uint32_t hb[3], const Vec3f pb[3]) {
  // Corner positions by vertex id (ids of a then of b), so that the tests below read like
  // lookups into one position array.
  struct Lookup {
    const uint32_t *ha, *hb;
    const Vec3f *pa, *pb;
    const Vec3f& operator[](uint32_t id) const {
      for (int k = 0; k < 3; ++k)
        if (ha[k] == id) return pa[k];
      for (int k = 0; k < 3; ++k)
        if (hb[k] == id) return pb[k];
      return pa[0];
    }
  } P{ha, hb, pa, pb};
  int shared = 0, ia = -1, ib = -1;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (ha[i] == hb[j]) {
        ++shared;
        if (ia < 0) ia = i, ib = j;
      }
  if (shared == 3) return true;  // the same triangle twice
  if (shared == 2) {
    // A shared edge: they intersect when the fourth point lies in the plane, on the same side of
    // the edge as the third (folded onto each other).
    int ra = 0, rb = 0;
    for (int i = 0; i < 3; ++i) {
      if (ha[i] != hb[0] && ha[i] != hb[1] && ha[i] != hb[2]) ra = i;
      if (hb[i] != ha[0] && hb[i] != ha[1] && hb[i] != ha[2]) rb = i;
    }
    const Vec3f &r = P[ha[ra]], &s = P[hb[rb]], &p = P[ha[(ra + 1) % 3]], &q = P[ha[(ra + 2) % 3]];
    if (certainSide(p, q, r, s) != 0) return false;
    // Coplanar: folded onto each other only if r and s are on the same side of the edge p q. For
    // an edge traversed both ways (an oriented mesh) that means opposite normals, so clearly
    // agreeing normals rule it out without the exact test.
    if (hb[(rb + 1) % 3] == ha[(ra + 2) % 3]) {
      const Vec3 na = glm::cross(Vec3(q) - Vec3(p), Vec3(r) - Vec3(p));
      const Vec3 nb = glm::cross(Vec3(p) - Vec3(q), Vec3(s) - Vec3(q));
      if (glm::dot(na, nb) > 1e-6 * glm::length(na) * glm::length(nb)) return false;
    }
    const P3 pp = cp(p), pq = cp(q), pr = cp(r), ps = cp(s);
    return CGAL::coplanar(pp, pq, pr, ps) && CGAL::coplanar_orientation(pp, pq, pr, ps) == CGAL::POSITIVE;
  }
  const Vec3f &a0 = P[ha[0]], &a1 = P[ha[1]], &a2 = P[ha[2]];
  const Vec3f &b0 = P[hb[0]], &b1 = P[hb[1]], &b2 = P[hb[2]];
  if (shared == 1) {
    // A shared vertex: they intersect when the opposite edge of one meets the other.
    const Vec3f &sa0 = P[ha[(ia + 1) % 3]], &sa1 = P[ha[(ia + 2) % 3]];
    const Vec3f &sb0 = P[hb[(ib + 1) % 3]], &sb1 = P[hb[(ib + 2) % 3]];
    const bool clearB = certainlySameSide(a0, a1, a2, sb0, sb1);  // b's opposite edge misses a's plane
    const bool clearA = certainlySameSide(b0, b1, b2, sa0, sa1);
    if (clearA && clearB) return false;
    if (separatedAtSharedVertex(P[ha[ia]], sa0, sa1, sb0, sb1)) return false;
    const K::Triangle_3 ta(cp(a0), cp(a1), cp(a2)), tb(cp(b0), cp(b1), cp(b2));
    if (!clearB && CGAL::do_intersect(ta, K::Segment_3(cp(sb0), cp(sb1)))) return true;
    return !clearA && CGAL::do_intersect(tb, K::Segment_3(cp(sa0), cp(sa1)));
  }
  const int s0 = certainSide(a0, a1, a2, b0);
  if (s0 != 0 && s0 == certainSide(a0, a1, a2, b1) && s0 == certainSide(a0, a1, a2, b2)) return false;
  const int r0 = certainSide(b0, b1, b2, a0);
  if (r0 != 0 && r0 == certainSide(b0, b1, b2, a1) && r0 == certainSide(b0, b1, b2, a2)) return false;
  if (separatedInPlane(pa, pb)) return false;
  return CGAL::do_intersect(K::Triangle_3(cp(a0), cp(a1), cp(a2)), K::Triangle_3(cp(b0), cp(b1), cp(b2)));
}

namespace {

void sortPairs(std::vector<TrianglePair>& out) {
  std::sort(out.begin(), out.end(), [](const TrianglePair& x, const TrianglePair& y) {
    return x.a != y.a ? x.a < y.a : x.b < y.b;
  });
  out.erase(std::unique(out.begin(), out.end(), [](const TrianglePair& x, const TrianglePair& y) {
              return x.a == y.a && x.b == y.b;
            }), out.end());
}

}  // namespace

TriangleIndex::TriangleIndex(const Mesh& m) : TriangleIndex(m, std::vector<uint32_t>(), true) {}

TriangleIndex::TriangleIndex(const Mesh& m, const std::vector<uint32_t>& subset) : TriangleIndex(m, subset, false) {}

TriangleIndex::TriangleIndex(const Mesh& m, const std::vector<uint32_t>& subset, bool everything) {
  const size_t nt = m.triangleCount();
  // A local index keeps the boxes of its own triangles only (box_ is read by allPairs, which a
  // local index does not serve).
  std::vector<Box> localBox;
  if (everything) box_.resize(nt);
  else localBox.resize(subset.size());
  auto boxAt = [&](size_t t) -> Box& {
    return everything ? box_[t] : localBox[size_t(std::lower_bound(subset.begin(), subset.end(), uint32_t(t)) - subset.begin())];
  };
  const size_t nIdx = everything ? nt : subset.size();
  tbb::combinable<double> extentSum([] { return 0.0; });
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, nIdx, 4096), [&](const tbb::blocked_range<size_t>& r) {
    double& e = extentSum.local();
    for (size_t i = r.begin(); i < r.end(); ++i) {
      const size_t t = everything ? i : subset[i];
      Box& b = boxAt(t);
      b = boxOf(m, uint32_t(t));
      e += extent(b);
    }
  });
  const Aabb all = boundsOf(m);
  origin_ = all.min;
  const Vec3 span = all.max - all.min;
  const double maxSpan = std::max(span.x, std::max(span.y, span.z));
  const double meanExtent = nIdx ? extentSum.combine([](double x, double y) { return x + y; }) / double(nIdx) : 0.0;
  cell_ = std::max({2.0 * meanExtent, maxSpan / double(1 << 20), 1e-30});
  // Triangles no larger than a cell are filed once, by the cell of their centre; two of them
  // whose boxes overlap have centres at most a cell apart on each axis. Larger ones are listed.
  std::vector<std::pair<uint64_t, uint32_t>> filed;
  filed.reserve(nIdx);
  for (size_t i = 0; i < nIdx; ++i) {
    const size_t t = everything ? i : subset[i];
    const uint64_t key = filingKey(everything ? box_[t] : localBox[i]);
    if (key == kBig) big_.push_back(uint32_t(t));
    else filed.emplace_back(key, uint32_t(t));
  }
  sdfkit::core::parallelSort(filed.begin(), filed.end());
  order_.resize(filed.size());
  sortedBox_.resize(filed.size());
  for (size_t i = 0; i < filed.size(); ++i) {
    order_[i] = filed[i].second;
    sortedBox_[i] = boxAt(filed[i].second);
    if (i == 0 || filed[i].first != filed[i - 1].first) {
      cellKey_.push_back(filed[i].first);
      cellStart_.push_back(uint32_t(i));
    }
  }
  cellStart_.push_back(uint32_t(filed.size()));
  // The larger triangles by size class: at level k (cells of 2^k cells) those no larger than
  // such a cell, filed by the cell of their centre the same way.
  std::vector<std::tuple<int, uint64_t, uint32_t>> coarse;
  coarse.reserve(big_.size());
  for (uint32_t t : big_) {
    const Box& b = boxAt(t);
    int k = 1;
    while (k < 40 && std::ldexp(cell_, k) < extent(b)) ++k;
    coarse.emplace_back(k, keyOf(0.5 * (Vec3(b.lo) + Vec3(b.hi)), std::ldexp(cell_, k)), t);
  }
  std::sort(coarse.begin(), coarse.end());
  for (const auto& [k, key, t] : coarse) {
    const double size = std::ldexp(cell_, k);
    if (levels_.empty() || levels_.back().size != size) levels_.push_back(Level{size, {}, {}, {}});
    Level& l = levels_.back();
    if (l.key.empty() || l.key.back() != key) l.key.push_back(key), l.start.push_back(uint32_t(l.tris.size()));
    l.tris.push_back(t);
  }
  for (Level& l : levels_) l.start.push_back(uint32_t(l.tris.size()));
}

uint64_t TriangleIndex::keyOf(const Vec3& p, double size) const {
  uint64_t k = 0;
  for (int a = 0; a < 3; ++a) k = (k << 21) | coord(p[a], a, size);
  return k;
}

uint64_t TriangleIndex::coord(double x, int a, double size) const {
  const double c = std::floor((x - origin_[a]) / size) + 1.0;  // +1: room for a neighbour below
  return uint64_t(std::clamp(c, 0.0, double((1 << 21) - 1)));
}

double TriangleIndex::extent(const Box& b) {
  const Vec3f d = b.hi - b.lo;
  return double(std::max(d.x, std::max(d.y, d.z)));
}

uint64_t TriangleIndex::filingKey(const Box& b) const {
  return extent(b) > cell_ ? kBig : keyOf(0.5 * (Vec3(b.lo) + Vec3(b.hi)), cell_);
}

template <class F>
void TriangleIndex::forEachCellNear(const Box& q, double grow, double size, F&& f) const {
  uint64_t lo[3], hi[3];
  for (int a = 0; a < 3; ++a) lo[a] = coord(double(q.lo[a]) - grow, a, size), hi[a] = coord(double(q.hi[a]) + grow, a, size);
  for (uint64_t x = lo[0]; x <= hi[0]; ++x)
    for (uint64_t y = lo[1]; y <= hi[1]; ++y)
      for (uint64_t z = lo[2]; z <= hi[2]; ++z) f((x << 42) | (y << 21) | z);
}

int64_t TriangleIndex::findCell(uint64_t key) const {
  auto it = std::lower_bound(cellKey_.begin(), cellKey_.end(), key);
  return it != cellKey_.end() && *it == key ? int64_t(it - cellKey_.begin()) : -1;
}

Box TriangleIndex::boxOf(const Mesh& m, uint32_t t) {
  const uint32_t* v = &m.indices[3 * size_t(t)];
  const Vec3f &p0 = m.positions[v[0]], &p1 = m.positions[v[1]], &p2 = m.positions[v[2]];
  return {glm::min(p0, glm::min(p1, p2)), glm::max(p0, glm::max(p1, p2))};
}

void TriangleIndex::candidates(const Box& q, double margin, std::vector<uint32_t>& out) const {
  if (coarse_ > 0.0) {
    // The query box grown by the margin must lie in the region, where every triangle is filed.
    int64_t rl[3], rh[3];
    for (int a = 0; a < 3; ++a) {
      rl[a] = regionCoord(double(q.lo[a]) - margin, 1.0 / coarse_);
      rh[a] = regionCoord(double(q.hi[a]) + margin, 1.0 / coarse_);
    }
    for (int64_t x = rl[0]; x <= rh[0] && !incomplete_; ++x)
      for (int64_t y = rl[1]; y <= rh[1] && !incomplete_; ++y)
        for (int64_t z = rl[2]; z <= rh[2] && !incomplete_; ++z)
          if (!std::binary_search(region_.begin(), region_.end(), regionKey(x, y, z))) incomplete_ = true;
  }
  // Filed centres within the query box grown by half a cell and the margin.
  forEachCellNear(q, 0.5 * cell_ + margin, cell_, [&](uint64_t key) {
    const int64_t c = findCell(key);
    if (c >= 0) out.insert(out.end(), order_.begin() + cellStart_[size_t(c)], order_.begin() + cellStart_[size_t(c) + 1]);
  });
  // The larger ones: at each level, filed centres within the query box grown by half a level cell.
  for (const Level& l : levels_)
    forEachCellNear(q, 0.5 * l.size + margin, l.size, [&](uint64_t key) {
      auto it = std::lower_bound(l.key.begin(), l.key.end(), key);
      if (it == l.key.end() || *it != key) return;
      const size_t c = size_t(it - l.key.begin());
      out.insert(out.end(), l.tris.begin() + l.start[c], l.tris.begin() + l.start[c + 1]);
    });
}

std::vector<TrianglePair> TriangleIndex::allPairs(const Mesh& m) const {
  std::vector<TrianglePair> out;
  const std::vector<uint8_t> safe = embeddedFans(m);
  auto test = [&](uint32_t a, uint32_t b, std::vector<TrianglePair>& f) {
    const uint32_t* va = &m.indices[3 * size_t(a)];
    const uint32_t* vb = &m.indices[3 * size_t(b)];
    for (int i = 0; i < 3; ++i)  // a shared vertex with an embedded fan: they cannot meet
      if (safe[va[i]] && (va[i] == vb[0] || va[i] == vb[1] || va[i] == vb[2])) return;
    if (trianglesIntersect(m, a, b)) f.push_back({std::min(a, b), std::max(a, b)});
  };
  tbb::combinable<std::vector<TrianglePair>> found;
  const size_t nc = cellKey_.size();
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, nc, 256), [&](const tbb::blocked_range<size_t>& r) {
    std::vector<TrianglePair>& f = found.local();
    for (size_t c = r.begin(); c < r.end(); ++c) {
      const uint32_t b0 = cellStart_[c], b1 = cellStart_[c + 1];
      for (uint32_t i = b0; i < b1; ++i)
        for (uint32_t j = i + 1; j < b1; ++j)
          if (overlap(sortedBox_[i], sortedBox_[j])) test(order_[i], order_[j], f);
      // The 13 neighbour cells after this one (the other 13 see this one).
      const uint64_t k = cellKey_[c];
      const uint64_t x = k >> 42, y = (k >> 21) & 0x1fffff, z = k & 0x1fffff;
      for (int dx = 0; dx <= 1; ++dx)
        for (int dy = dx ? -1 : 0; dy <= 1; ++dy)
          for (int dz = (dx || dy) ? -1 : 1; dz <= 1; ++dz) {
            const int64_t n = findCell(((x + uint64_t(dx)) << 42) | ((y + uint64_t(dy)) << 21) | (z + uint64_t(dz)));
            if (n < 0) continue;
            for (uint32_t i = b0; i < b1; ++i)
              for (uint32_t j = cellStart_[size_t(n)]; j < cellStart_[size_t(n) + 1]; ++j)
                if (overlap(sortedBox_[i], sortedBox_[j])) test(order_[i], order_[j], f);
          }
    }
  });
  // Large triangles against everything near them.
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, big_.size(), 16), [&](const tbb::blocked_range<size_t>& r) {
    std::vector<TrianglePair>& f = found.local();
    std::vector<uint32_t> cand;
    for (size_t i = r.begin(); i < r.end(); ++i) {
      const uint32_t a = big_[i];
      cand.clear();
      candidates(box_[a], 0.0, cand);
      for (uint32_t b : cand)
        if (b != a && !(isBig(b) && b < a) && overlap(box_[a], box_[b])) test(a, b, f);
    }
  });
  found.combine_each([&](const std::vector<TrianglePair>& f) { out.insert(out.end(), f.begin(), f.end()); });
  // Degenerate triangles (rare): exact collinearity only where the float area is tiny.
  for (size_t t = 0; t < m.triangleCount(); ++t) {
    const uint32_t* v = &m.indices[3 * t];
    const Vec3 e1 = Vec3(m.positions[v[1]]) - Vec3(m.positions[v[0]]);
    const Vec3 e2 = Vec3(m.positions[v[2]]) - Vec3(m.positions[v[0]]);
    const Vec3 n = glm::cross(e1, e2);
    if (glm::dot(n, n) <= 1e-20 * glm::dot(e1, e1) * glm::dot(e2, e2) && degenerate(m, uint32_t(t)))
      out.push_back({uint32_t(t), uint32_t(t)});
  }
  sortPairs(out);
  return out;
}

bool TriangleIndex::isBig(uint32_t t) const { return std::binary_search(big_.begin(), big_.end(), t); }

void TriangleIndex::Changed::add(const Mesh& m, uint32_t t) {
  const uint64_t key = index_->filingKey(boxOf(m, t));
  auto [it, first] = where_.emplace(t, key);
  if (!first) {
    if (it->second == key) return;  // filed there already
    std::vector<uint32_t>& old = it->second == kBig ? big_ : cells_[it->second];
    old.erase(std::find(old.begin(), old.end(), t));
    it->second = key;
  }
  (key == kBig ? big_ : cells_[key]).push_back(t);
}

std::vector<TrianglePair> TriangleIndex::pairsOf(const Mesh& m, const std::vector<uint32_t>& only, const Changed& changed,
                                                 double margin) const {
  std::vector<TrianglePair> out;
  std::vector<uint32_t> sortedOnly = only;
  std::sort(sortedOnly.begin(), sortedOnly.end());
  auto inOnly = [&](uint32_t t) { return std::binary_search(sortedOnly.begin(), sortedOnly.end(), t); };
  // A changed triangle was filed by its box centre when it was last added, its corners now within
  // `margin` of where they were then: now overlapping a query box, its box centre then lay within
  // half a cell (its size then) and two margins (one for the centre's move, one for the box's
  // growth) of the query box on each axis.
  const double g = 0.5 * cell_ + 2.0 * margin;
  std::vector<uint32_t> cand;
  for (uint32_t a : only) {
    if (degenerate(m, a)) out.push_back({a, a});
    const Box ba = boxOf(m, a);
    cand.clear();
    candidates(ba, margin, cand);
    if (changed.size()) {
      forEachCellNear(ba, g, cell_, [&](uint64_t key) {
        auto it = changed.cells_.find(key);
        if (it != changed.cells_.end()) cand.insert(cand.end(), it->second.begin(), it->second.end());
      });
      cand.insert(cand.end(), changed.big_.begin(), changed.big_.end());
    }
    for (uint32_t b : cand) {
      if (b == a || (b < a && inOnly(b))) continue;
      if (overlap(ba, boxOf(m, b)) && trianglesIntersect(m, a, b)) out.push_back({std::min(a, b), std::max(a, b)});
    }
  }
  sortPairs(out);
  return out;
}

std::vector<TrianglePair> selfIntersectingPairs(const Mesh& m) {
  if (m.triangleCount() == 0) return {};
  return TriangleIndex(m).allPairs(m);
}

}  // namespace sdfkit::mesh

// ---------------------------------------------------------------------------------------------
// The lattice certificate (selfIntersectingPairsOnLattice; the argument in docs/meshing.md).
namespace sdfkit::mesh {

// Each part owns a range of vertices and reads every corner, counting and then filing only its
// own: the lists come out in triangle order whatever the number of parts, and no two threads
// write one entry (scattered atomic increments cost more than reading the corners twice). At most
// 8 parts: each reads all the corners, so more would trade the scattered writes for bandwidth.
VertexCorners::VertexCorners(const Mesh& m) {
  const size_t nv = m.positions.size(), nc = m.indices.size();
  start.assign(nv + 1, 0);
  corner.resize(nc);
  const size_t parts = std::max<size_t>(
      1, std::min<size_t>({size_t(std::max(1, tbb::this_task_arena::max_concurrency())), size_t(8), nc / (1u << 18) + 1}));
  const auto first = [&](size_t p) { return uint32_t(uint64_t(nv) * p / parts); };
  const uint32_t* idx = m.indices.data();
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, parts, 1), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t p = r.begin(); p < r.end(); ++p) {
      const uint32_t a = first(p), n = first(p + 1) - a;
      for (size_t c = 0; c < nc; ++c)
        if (idx[c] - a < n) start[size_t(idx[c]) + 1]++;
    }
  });
  for (size_t v = 0; v < nv; ++v) start[v + 1] += start[v];
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, parts, 1), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t p = r.begin(); p < r.end(); ++p) {
      const uint32_t a = first(p), n = first(p + 1) - a;
      for (size_t c = 0; c < nc; ++c)
        if (idx[c] - a < n) corner[start[idx[c]]++] = uint32_t(c);  // start[v]: v's cursor, then its end
    }
  });
  for (size_t v = nv; v > 0; --v) start[v] = start[v - 1];
  start[0] = 0;
}

namespace {

/// The triangle across the link edge a -> b of fan triangle o = (x, a, b) (x its corner k) that
/// the certificate uses: o + 1, or else o - 1, when it holds the directed edge b -> a and its
/// third corner w is none of x, a, b. In dc that is the other half of the quad split along a-b,
/// which the polygon pass writes next to it. Returns +1 / -1 (which neighbour), 0 for none.
inline int acrossOf(const Mesh& m, uint32_t o, int k, uint32_t& w) {
  const size_t nt = m.triangleCount();
  const uint32_t* v = &m.indices[3 * size_t(o)];
  const uint32_t x = v[k], a = v[(k + 1) % 3], b = v[(k + 2) % 3];
  for (int d : {1, -1}) {
    const int64_t s = int64_t(o) + d;
    if (s < 0 || size_t(s) >= nt) continue;
    const uint32_t* q = &m.indices[3 * size_t(s)];
    for (int j = 0; j < 3; ++j)
      if (q[j] == b && q[(j + 1) % 3] == a) {
        w = q[(j + 2) % 3];
        if (w != x && w != a && w != b) return d;
        break;
      }
  }
  return 0;
}

constexpr uint8_t kOk = 1, kExclusive = 2, kFan = 4, kGood = kOk | kExclusive | kFan;
constexpr int kSpanShift = 3;  // Cells::flags bits 3-5: the spans (PackedCell)

/// Per vertex: the closed cells holding it, on each axis [lo, lo + span] (span 0 or 1; a point
/// within rounding of a plane counts in both cells, so the range holds every closed cell holding
/// it), and its flags: kOk (in the lattice's range), kExclusive (no other vertex shares a cell
/// with it), kFan (its fan is embedded).
struct VCell {
  int32_t lo[3];
  uint8_t span[3];
  uint8_t flags;
  bool good() const { return (flags & kGood) == kGood; }
  bool holds(int64_t x, int64_t y, int64_t z) const {
    return x >= lo[0] && x <= lo[0] + span[0] && y >= lo[1] && y <= lo[1] + span[1] && z >= lo[2] &&
           z <= lo[2] + span[2];
  }
};

constexpr int64_t kCellBias = int64_t(1) << 20;  // cell coordinates in [-2^20, 2^20): 21 bits (PackedCell)

/// floor(u) for |u| < 2^52, without a library call (the build targets baseline x86-64).
inline int64_t floorToInt(double u) {
  const int64_t i = int64_t(u);
  return i - int64_t(double(i) > u);
}

inline VCell cellOf(const Vec3f& p, double invH) {
  VCell r{};
  r.flags = kOk;
  for (int a = 0; a < 3; ++a) {
    const double u = double(p[a]) * invH;  // (rounding: far below the tolerance)
    if (!(u > -double(kCellBias) + 5 && u < double(kCellBias) - 5)) {  // (also NaN)
      r.flags = 0;
      return r;
    }
    const int64_t lo = floorToInt(u - 1e-6), hi = floorToInt(u + 1e-6);
    r.lo[a] = int32_t(lo);
    r.span[a] = uint8_t(hi - lo);
  }
  return r;
}

/// A VCell's cells in 64 bits: lo + kCellBias in 21 bits per axis; the spans go with the flags
/// (bits kSpanShift + axis, spanBits), which the passes change only bit by bit. A vertex out of
/// the lattice's range has no cells: only its flags say so.
struct PackedCell {
  uint64_t bits;
  static PackedCell of(const VCell& c) {
    uint64_t b = 0;
    if (c.flags & kOk)
      for (int a = 0; a < 3; ++a) b |= uint64_t(c.lo[a] + kCellBias) << (21 * a);
    return PackedCell{b};
  }
  static uint8_t spanBits(const VCell& c) {
    return uint8_t((c.span[0] | (c.span[1] << 1) | (c.span[2] << 2)) << kSpanShift);
  }
  VCell unpack(uint8_t flags) const {
    VCell c;
    for (int a = 0; a < 3; ++a) {
      c.lo[a] = int32_t(int64_t((bits >> (21 * a)) & 0x1FFFFF) - kCellBias);
      c.span[a] = uint8_t((flags >> (kSpanShift + a)) & 1);
    }
    c.flags = uint8_t(flags & kGood);
    return c;
  }
};

/// Per vertex its cells, computed once from the position (the triangle pass asks for each
/// vertex about six times), and its flags, kept apart (the passes that read only flags read one
/// byte per vertex).
struct Cells {
  const Mesh& m;
  double invH;
  std::vector<uint8_t> flags;
  std::unique_ptr<PackedCell[]> cell;  // uninitialised until Occupancy fills it
  size_t size() const { return flags.size(); }
  VCell operator[](size_t v) const { return cell[v].unpack(flags[v]); }
};

/// Which vertices occupy which cells: one entry per (cell, vertex), sorted. Cells are numbered
/// densely over the box of the occupied cells; entries pack (cell << 32 | vertex) into 64 bits
/// when that box has fewer than 2^32 - 1 cells, else (cell, vertex) pairs.
class Occupancy {
 public:
  explicit Occupancy(Cells& vc) {
    const size_t nv = vc.size();
    struct Lim {
      int64_t lo[3] = {INT64_MAX, INT64_MAX, INT64_MAX}, hi[3] = {INT64_MIN, INT64_MIN, INT64_MIN};
    };
    tbb::combinable<Lim> lims;
    sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, nv, 16384), [&](const tbb::blocked_range<size_t>& r) {
      Lim& l = lims.local();
      for (size_t v = r.begin(); v < r.end(); ++v) {
        const VCell c = cellOf(vc.m.positions[v], vc.invH);
        vc.cell[v] = PackedCell::of(c);
        vc.flags[v] = uint8_t(c.flags | PackedCell::spanBits(c));
        if (!(c.flags & kOk)) continue;
        for (int a = 0; a < 3; ++a)
          l.lo[a] = std::min<int64_t>(l.lo[a], c.lo[a]), l.hi[a] = std::max<int64_t>(l.hi[a], c.lo[a] + c.span[a]);
      }
    });
    Lim all;
    lims.combine_each([&](const Lim& l) {
      for (int a = 0; a < 3; ++a) all.lo[a] = std::min(all.lo[a], l.lo[a]), all.hi[a] = std::max(all.hi[a], l.hi[a]);
    });
    if (all.lo[0] > all.hi[0]) return;  // nothing in range
    for (int a = 0; a < 3; ++a) lo_[a] = all.lo[a], n_[a] = uint64_t(all.hi[a] - all.lo[a] + 1);
    packed_ = double(n_[0]) * double(n_[1]) * double(n_[2]) < double(UINT32_MAX);
    if (packed_) build(vc, narrow_, [](uint64_t key, uint32_t v) { return (key << 32) | v; }, [](uint64_t e) { return e >> 32; },
                       [](uint64_t e) { return uint32_t(e); });
    else
      build(vc, wide_, [](uint64_t key, uint32_t v) { return std::make_pair(key, v); },
            [](const std::pair<uint64_t, uint32_t>& e) { return e.first; }, [](const std::pair<uint64_t, uint32_t>& e) { return e.second; });
  }
  /// The dense number of cell (x, y, z), or UINT64_MAX outside the occupied box.
  uint64_t key(int64_t x, int64_t y, int64_t z) const {
    const int64_t c[3] = {x - lo_[0], y - lo_[1], z - lo_[2]};
    for (int a = 0; a < 3; ++a)
      if (c[a] < 0 || uint64_t(c[a]) >= n_[a]) return UINT64_MAX;
    return (uint64_t(c[0]) * n_[1] + uint64_t(c[1])) * n_[2] + uint64_t(c[2]);
  }
  /// The cell's only occupant, if it has exactly one.
  bool only(int64_t x, int64_t y, int64_t z, uint32_t& v) const {
    const uint64_t k = key(x, y, z);
    if (k == UINT64_MAX) return false;
    if (packed_) return onlyIn(narrow_, k << 32, k, [](uint64_t e) { return e >> 32; }, [](uint64_t e) { return uint32_t(e); }, v);
    return onlyIn(wide_, std::make_pair(k, uint32_t(0)), k, [](const std::pair<uint64_t, uint32_t>& e) { return e.first; },
                  [](const std::pair<uint64_t, uint32_t>& e) { return e.second; }, v);
  }

 private:
  template <class E, class Make, class KeyOf, class VertOf>
  void build(Cells& vc, std::vector<E>& entries, Make make, KeyOf keyOf, VertOf vertOf) {
    const size_t nv = vc.size();
    // Vertices in one cell have their entry at their own index; the others (on a cell face, rare)
    // a sentinel there and their entries appended.
    const E sentinel = make(UINT64_MAX, UINT32_MAX);
    entries.resize(nv);
    tbb::combinable<std::vector<E>> extras;
    sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, nv, 16384), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t v = r.begin(); v < r.end(); ++v) {
        const VCell c = vc[v];
        if (!(c.flags & kOk)) {
          entries[v] = sentinel;
          continue;
        }
        vc.flags[v] |= kExclusive;
        if ((c.span[0] | c.span[1] | c.span[2]) == 0) {
          entries[v] = make(key(c.lo[0], c.lo[1], c.lo[2]), uint32_t(v));
          continue;
        }
        entries[v] = sentinel;
        std::vector<E>& x = extras.local();
        for (int dx = 0; dx <= c.span[0]; ++dx)
          for (int dy = 0; dy <= c.span[1]; ++dy)
            for (int dz = 0; dz <= c.span[2]; ++dz) x.push_back(make(key(c.lo[0] + dx, c.lo[1] + dy, c.lo[2] + dz), uint32_t(v)));
      }
    });
    extras.combine_each([&](const std::vector<E>& x) { entries.insert(entries.end(), x.begin(), x.end()); });
    sdfkit::core::parallelSort(entries.begin(), entries.end());  // in place: a radix sort's second array costs more
    while (!entries.empty() && keyOf(entries.back()) == keyOf(sentinel)) entries.pop_back();
    // A vertex sharing a cell is not exclusive. Vertices in one cell have one entry (one writer);
    // the others are collected and cleared afterwards.
    const size_t n = entries.size();
    tbb::combinable<std::vector<uint32_t>> shared;
    sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, n, 16384), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t i = r.begin(); i < r.end(); ++i) {
        const uint64_t k = keyOf(entries[i]);
        if (!((i > 0 && keyOf(entries[i - 1]) == k) || (i + 1 < n && keyOf(entries[i + 1]) == k))) continue;
        const uint32_t v = vertOf(entries[i]);
        const VCell c = vc[v];
        if ((c.span[0] | c.span[1] | c.span[2]) == 0) vc.flags[v] &= uint8_t(~kExclusive);
        else shared.local().push_back(v);
      }
    });
    shared.combine_each([&](const std::vector<uint32_t>& s) {
      for (uint32_t v : s) vc.flags[v] &= uint8_t(~kExclusive);
    });
  }
  template <class E, class KeyOf, class VertOf>
  static bool onlyIn(const std::vector<E>& entries, const E& first, uint64_t k, KeyOf keyOf, VertOf vertOf, uint32_t& v) {
    auto it = std::lower_bound(entries.begin(), entries.end(), first);
    if (it == entries.end() || keyOf(*it) != k) return false;
    if (it + 1 != entries.end() && keyOf(*(it + 1)) == k) return false;
    v = vertOf(*it);
    return true;
  }
  int64_t lo_[3] = {0, 0, 0};
  uint64_t n_[3] = {0, 0, 0};
  bool packed_ = true;
  std::vector<uint64_t> narrow_;
  std::vector<std::pair<uint64_t, uint32_t>> wide_;
};

constexpr uint32_t kMaxFan = 32;  // larger fans are not certified (tested pair by pair)

/// Per exclusive vertex: kFan when its fan is embedded (as embeddedFans: one closed fan that, projected
/// along its mean normal, winds once with positive triangles). Per corner (3 o + k, vertex x
/// = corner k of fan triangle o = (x, a, b)), `across`: which neighbour of o (acrossOf: +1 -> 1,
/// -1 -> 2) is in x's extended star, 0 for none: the triangle (b, a, w) across the link edge is
/// positive in the same projection and w lies strictly inside the open sector of (x, a, b).
void starCertificates(const Mesh& m, const VertexCorners& inc, Cells& vc, std::vector<uint8_t>& across) {
  const size_t nv = m.positions.size();
  across.assign(m.indices.size(), 0);
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, nv, 4096), [&](const tbb::blocked_range<size_t>& r) {
    uint32_t A[kMaxFan], next[kMaxFan];
    Vec3 D[kMaxFan];
    double px[kMaxFan], py[kMaxFan];
    for (size_t v = r.begin(); v < r.end(); ++v) {
      const uint32_t b0 = inc.start[v], n = inc.start[v + 1] - b0;
      // Only exclusive vertices can be good; the others' fans are left to the pair tests.
      if (n < 3 || n > kMaxFan || (vc.flags[v] & (kOk | kExclusive)) != (kOk | kExclusive)) continue;
      const Vec3 c(m.positions[v]);
      uint32_t B[kMaxFan];
      for (uint32_t i = 0; i < n; ++i) {
        const uint32_t cr = inc.corner[b0 + i], t = cr / 3, k = cr % 3;
        A[i] = m.indices[3 * t + (k + 1) % 3], B[i] = m.indices[3 * t + (k + 2) % 3];
      }
      // One closed fan: the a's are distinct and each is the b of exactly one triangle; next[i]:
      // the fan triangle whose a is triangle i's b.
      bool closed = true;
      for (uint32_t i = 0; i < n && closed; ++i) {
        int inB = 0;
        for (uint32_t j = 0; j < n; ++j) {
          if (A[j] == B[i]) next[i] = j, ++inB;
          closed = closed && (j == i || A[j] != A[i]);
        }
        closed = closed && inB == 1;
      }
      if (!closed) continue;
      Vec3 nsum(0.0);
      for (uint32_t i = 0; i < n; ++i) D[i] = Vec3(m.positions[A[i]]) - c;
      for (uint32_t i = 0; i < n; ++i) nsum += glm::cross(D[i], D[next[i]]);
      const double ln = glm::length(nsum);
      if (!(ln > 0.0)) continue;
      const Vec3 d = nsum / ln;
      const Vec3 e1 = glm::normalize(std::abs(d.x) < 0.6 ? glm::cross(d, Vec3(1, 0, 0)) : glm::cross(d, Vec3(0, 1, 0)));
      const Vec3 e2 = glm::cross(d, e1);
      auto positive = [](double ax, double ay, double bx, double by) {  // cross(a, b) certainly > 0
        return ax * by - ay * bx > 1e-9 * (std::abs(ax) + std::abs(ay)) * (std::abs(bx) + std::abs(by));
      };
      for (uint32_t i = 0; i < n; ++i) px[i] = glm::dot(D[i], e1), py[i] = glm::dot(D[i], e2);
      int winding = 0;
      bool fan = true;
      for (uint32_t i = 0; i < n && fan; ++i) {
        const uint32_t j = next[i];
        fan = positive(px[i], py[i], px[j], py[j]);
        if (py[i] <= 0.0 && py[j] > 0.0) ++winding;
      }
      if (!fan || winding != 1) continue;
      vc.flags[v] |= kFan;
      for (uint32_t i = 0; i < n; ++i) {
        const uint32_t cr = inc.corner[b0 + i];
        uint32_t w;
        const int dir = acrossOf(m, cr / 3, int(cr % 3), w);
        if (dir == 0) continue;
        const Vec3 q = Vec3(m.positions[w]) - c;
        const double wx = glm::dot(q, e1), wy = glm::dot(q, e2);
        const double ax = px[i], ay = py[i], bx = px[next[i]], by = py[next[i]];
        if (positive(ax, ay, wx, wy) && positive(wx, wy, bx, by) &&  // inside the sector
            positive(ax - bx, ay - by, wx - bx, wy - by))            // (b, a, w) positive
          across[cr] = uint8_t(dir > 0 ? 1 : 2);
      }
    }
  });
}

inline Box boxOf3(const Mesh& m, uint32_t t) {
  const uint32_t* v = &m.indices[3 * size_t(t)];
  const Vec3f &p0 = m.positions[v[0]], &p1 = m.positions[v[1]], &p2 = m.positions[v[2]];
  return Box{glm::min(p0, glm::min(p1, p2)), glm::max(p0, glm::max(p1, p2))};
}

/// What the lattice check knows once the stars are certified: per vertex its cells and flags,
/// which cells have one occupant, the incidence, and per corner the triangle across its link
/// edge that is in the corner vertex's extended star.
struct Lattice {
  const Mesh& m;
  double h;
  Cells vc;
  Occupancy occ;
  std::optional<VertexCorners> own;  // when the caller gave none
  const VertexCorners& inc;
  std::vector<uint8_t> across;
  Lattice(const Lattice&) = delete;  // `inc` may refer to `own`
  Lattice& operator=(const Lattice&) = delete;
  Lattice(const Mesh& mesh, double cell, const VertexCorners* given)
      : m(mesh),
        h(cell),
        vc{mesh, 1.0 / cell, std::vector<uint8_t>(mesh.positions.size(), 0), std::unique_ptr<PackedCell[]>(new PackedCell[mesh.positions.size()])},
        occ(vc),
        own(given ? std::nullopt : std::optional<VertexCorners>(std::in_place, mesh)),
        inc(given ? *given : *own) {
    starCertificates(m, inc, vc, across);
  }
  /// t is in the extended star of q (the third corner of t's neighbour o across one of t's
  /// edges) when across of q's corner in o names t.
  bool inStarAcross(uint32_t t, uint32_t o, uint32_t q) const {
    const uint32_t* v = &m.indices[3 * size_t(o)];
    const uint8_t a = across[3 * size_t(o) + size_t(v[0] == q ? 0 : v[1] == q ? 1 : 2)];
    return a != 0 && int64_t(o) + (a == 1 ? 1 : -1) == int64_t(t);
  }
};

/// Step 3, per triangle: certified when every cell of its cell box is held by a good vertex of
/// its extended star (its corners, or the third corner of a neighbour across one of its edges).
// Inlined into the loop (GCC, clang): as a call it took 1.6 times as long (csg at 512).
__attribute__((always_inline)) inline bool certifiedOnLattice(const Lattice& L, size_t t) {
  const Mesh& m = L.m;
  const Cells& vc = L.vc;
  const size_t nt = m.triangleCount();
  const uint32_t* tv = &m.indices[3 * t];
  if (tv[0] == tv[1] || tv[1] == tv[2] || tv[0] == tv[2]) return false;
  const VCell c[3] = {vc[tv[0]], vc[tv[1]], vc[tv[2]]};
  if (!(c[0].flags & c[1].flags & c[2].flags & kOk)) return false;
  int64_t lo[3], hi[3];
  bool ok = true;
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::min({c[0].lo[a], c[1].lo[a], c[2].lo[a]});
    hi[a] = std::max({c[0].lo[a] + c[0].span[a], c[1].lo[a] + c[1].span[a], c[2].lo[a] + c[2].span[a]});
    ok = ok && hi[a] - lo[a] <= 2;
  }
  if (!ok) return false;
  VCell star[9];  // corners, and up to two neighbours per edge
  int ns = 0, edgeDone = 0;
  for (int k = 0; k < 3; ++k)
    if (c[k].good()) star[ns++] = c[k];
  for (int64_t x = lo[0]; x <= hi[0] && ok; ++x)
    for (int64_t y = lo[1]; y <= hi[1] && ok; ++y)
      for (int64_t z = lo[2]; z <= hi[2] && ok; ++z) {
        bool covered = false;
        for (int i = 0; i < ns && !covered; ++i) covered = star[i].holds(x, y, z);
        while (!covered && edgeDone < 3) {
          // The neighbour across edge tv[k] -> tv[k+1] holds tv[k+1] -> tv[k]: t + 1 or t - 1.
          const int k = edgeDone++;
          const uint32_t u = tv[k], w = tv[(k + 1) % 3];
          for (int d : {1, -1}) {
            const int64_t o = int64_t(t) + d;
            if (o < 0 || size_t(o) >= nt) continue;
            const uint32_t* ov = &m.indices[3 * size_t(o)];
            int j = 0;
            while (j < 3 && !(ov[j] == w && ov[(j + 1) % 3] == u)) ++j;
            if (j == 3) continue;
            const uint32_t q = ov[(j + 2) % 3];
            if ((vc.flags[q] & kGood) != kGood || !L.inStarAcross(uint32_t(t), uint32_t(o), q)) continue;
            star[ns] = vc[q];
            covered = covered || star[ns++].holds(x, y, z);
          }
        }
        ok = covered;
      }
  return ok;
}

/// Step 4, uncertified against certified: a certified triangle meeting uncertified s does so in
/// a closed cell X that s's box reaches and whose only occupant y is good, with the triangle in
/// y's extended star: y's fan and the triangles across its link edges.
std::vector<TrianglePair> openAgainstCertified(const Lattice& L, const std::vector<uint32_t>& open,
                                               const std::vector<uint8_t>& certified) {
  const Mesh& m = L.m;
  const double h = L.h;
  tbb::combinable<std::vector<TrianglePair>> found;
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, open.size(), 64), [&](const tbb::blocked_range<size_t>& r) {
    std::vector<TrianglePair>& f = found.local();
    std::vector<uint32_t> cand;
    for (size_t i = r.begin(); i < r.end(); ++i) {
      const uint32_t s = open[i];
      const Box bs = boxOf3(m, s);
      int64_t lo[3], hi[3];
      for (int a = 0; a < 3; ++a) {
        lo[a] = int64_t(std::floor(double(bs.lo[a]) / h - 1e-6));
        hi[a] = int64_t(std::floor(double(bs.hi[a]) / h + 1e-6));
      }
      cand.clear();
      for (int64_t x = lo[0]; x <= hi[0]; ++x)
        for (int64_t y = lo[1]; y <= hi[1]; ++y)
          for (int64_t z = lo[2]; z <= hi[2]; ++z) {
            uint32_t occupant;
            if (!L.occ.only(x, y, z, occupant) || (L.vc.flags[occupant] & kGood) != kGood) continue;
            for (uint32_t j = L.inc.start[occupant]; j < L.inc.start[occupant + 1]; ++j) {
              const uint32_t cr = L.inc.corner[j], ft = cr / 3;
              cand.push_back(ft);
              if (L.across[cr]) cand.push_back(L.across[cr] == 1 ? ft + 1 : ft - 1);
            }
          }
      std::sort(cand.begin(), cand.end());
      cand.erase(std::unique(cand.begin(), cand.end()), cand.end());
      const uint32_t* vs = &m.indices[3 * size_t(s)];
      for (uint32_t t : cand) {
        if (t == s || !certified[t]) continue;  // uncertified pairs: step 5
        if (!overlap(bs, boxOf3(m, t))) continue;
        const uint32_t* vt = &m.indices[3 * size_t(t)];
        bool skip = false;  // a shared vertex with an embedded fan
        for (int k = 0; k < 3 && !skip; ++k)
          skip = (L.vc.flags[vs[k]] & kFan) && (vs[k] == vt[0] || vs[k] == vt[1] || vs[k] == vt[2]);
        if (!skip && trianglesIntersect(m, s, t)) f.push_back({std::min(s, t), std::max(s, t)});
      }
    }
  });
  std::vector<TrianglePair> out;
  found.combine_each([&](const std::vector<TrianglePair>& f) { out.insert(out.end(), f.begin(), f.end()); });
  return out;
}

/// Step 5, uncertified against uncertified: the general index over those triangles only (their
/// vertices renumbered in order, so shared corners stay shared), and degenerate triangles.
std::vector<TrianglePair> openAmongThemselves(const Mesh& m, const std::vector<uint32_t>& open) {
  std::vector<uint32_t> used;
  used.reserve(3 * open.size());
  for (uint32_t t : open)
    for (int k = 0; k < 3; ++k) used.push_back(m.indices[3 * size_t(t) + size_t(k)]);
  std::sort(used.begin(), used.end());
  used.erase(std::unique(used.begin(), used.end()), used.end());
  Mesh sub;
  sub.positions.resize(used.size());
  for (size_t i = 0; i < used.size(); ++i) sub.positions[i] = m.positions[used[i]];
  sub.indices.resize(3 * open.size());
  for (size_t i = 0; i < open.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = m.indices[3 * size_t(open[i]) + size_t(k)];
      sub.indices[3 * i + size_t(k)] = uint32_t(std::lower_bound(used.begin(), used.end(), v) - used.begin());
    }
  std::vector<TrianglePair> out;
  for (const TrianglePair& p : selfIntersectingPairs(sub)) out.push_back({open[p.a], open[p.b]});
  return out;
}

}  // namespace

std::vector<TrianglePair> selfIntersectingPairsOnLattice(const Mesh& m, double h, LatticeCheckStats* stats,
                                                         const VertexCorners* corners) {
  const size_t nt = m.triangleCount();
  if (nt == 0) return {};
  // 1. Per vertex, the closed cells holding it; which cells have one occupant. 2. Star certificates.
  const Lattice lattice(m, h, corners);
  // 3. Which triangles are certified.
  std::vector<uint8_t> certified(nt, 0);
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, nt, 8192), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t t = r.begin(); t < r.end(); ++t) certified[t] = certifiedOnLattice(lattice, t);
  });
  std::vector<uint32_t> open;
  for (size_t t = 0; t < nt; ++t)
    if (!certified[t]) open.push_back(uint32_t(t));
  if (stats) stats->uncertifiedTriangles = open.size();
  if (open.size() > nt / 4) {  // not a dc mesh in its cells: the general index
    if (stats) stats->fellBack = true;
    return selfIntersectingPairs(m);
  }
  // 4. and 5.
  std::vector<TrianglePair> out = openAgainstCertified(lattice, open, certified);
  if (!open.empty()) {
    const std::vector<TrianglePair> among = openAmongThemselves(m, open);
    out.insert(out.end(), among.begin(), among.end());
  }
  sortPairs(out);
  return out;
}

}  // namespace sdfkit::mesh
