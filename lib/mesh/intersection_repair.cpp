// The verified local repair of self-intersections; see self_intersections.h.
#include <algorithm>
#include <array>
#include <unordered_map>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <cmath>
#include <optional>

#include "core/parallel.h"
#include "mesh/self_intersections.h"

namespace sdfkit::mesh {

namespace {

/// Vertex -> triangles, kept up to date across flips. The mesh's VertexCorners as it was when the
/// attempt began (the input: every attempt starts from it), copied into an editable list per
/// vertex the first time the repair looks at that vertex (it looks at few).
struct Incidence {
  struct Lists {
    const VertexCorners* base = nullptr;
    mutable std::unordered_map<uint32_t, std::vector<uint32_t>> live;
    std::vector<uint32_t>& operator[](uint32_t v) const {
      auto it = live.find(v);
      if (it == live.end()) {
        std::vector<uint32_t> l;
        l.reserve(base->start[v + 1] - base->start[v]);
        for (uint32_t i = base->start[v]; i < base->start[v + 1]; ++i) l.push_back(base->corner[i] / 3);
        it = live.emplace(v, std::move(l)).first;
      }
      return it->second;
    }
  } tris;
  explicit Incidence(const VertexCorners& base) { tris.base = &base; }
  void remove(uint32_t v, uint32_t t) {
    auto& l = tris[v];
    l.erase(std::remove(l.begin(), l.end(), t), l.end());
  }
};

/// The triangle other than t holding the directed edge u -> w, or -1.
int64_t triangleWithEdge(const Mesh& m, const Incidence& inc, uint32_t u, uint32_t w, uint32_t t) {
  for (uint32_t s : inc.tris[u]) {
    if (s == t) continue;
    const uint32_t* v = &m.indices[3 * size_t(s)];
    for (int k = 0; k < 3; ++k)
      if (v[k] == u && v[(k + 1) % 3] == w) return s;
  }
  return -1;
}

bool edgeExists(const Mesh& m, const Incidence& inc, uint32_t u, uint32_t w) {
  for (uint32_t s : inc.tris[u]) {
    const uint32_t* v = &m.indices[3 * size_t(s)];
    if (v[0] == w || v[1] == w || v[2] == w) return true;
  }
  return false;
}

/// The triangles' corners before the flips (triangle, corners), in flip order: undoing them in
/// reverse restores the input's connectivity without a copy of all of it.
using FlipJournal = std::vector<std::pair<uint32_t, std::array<uint32_t, 3>>>;

/// The input's positions, without a copy of them all: each vertex's position from before the
/// repair's first write to it (a few vertices near the pairs); the others are where they were.
/// Every write of a repair attempt goes through set(), so restore() gives back the input.
class InputPositions {
 public:
  explicit InputPositions(Mesh& m) : m_(m) {}
  Vec3f operator[](uint32_t v) const {
    const auto it = saved_.find(v);
    return it == saved_.end() ? m_.positions[v] : it->second;
  }
  void set(uint32_t v, const Vec3f& p) {
    saved_.emplace(v, m_.positions[v]);  // the first write keeps the input's
    m_.positions[v] = p;
  }
  void restore() {
    for (const auto& [v, p] : saved_) m_.positions[v] = p;
    saved_.clear();
  }
  /// The vertices written since the input (some may be back where they were), ascending.
  std::vector<uint32_t> written() const {
    std::vector<uint32_t> r;
    r.reserve(saved_.size());
    for (const auto& e : saved_) r.push_back(e.first);
    std::sort(r.begin(), r.end());
    return r;
  }

 private:
  Mesh& m_;
  std::unordered_map<uint32_t, Vec3f> saved_;
};

/// Where the repair moves each vertex: the mesher's fallbacks, or (`keepCorners`) the same with the
/// corners (feature 2) kept where the input has them.
struct Fallbacks {
  const std::vector<Vec3f>& plain;
  const std::vector<uint8_t>& feature;
  const InputPositions& input;
  bool keepCorners = false;
  Vec3f operator[](uint32_t v) const { return keepCorners && v < feature.size() && feature[v] == 2 ? input[v] : plain[v]; }
};

/// Flips one edge of triangle t (longest first) whose flip keeps the mesh 2-manifold; returns the
/// other triangle changed, or -1.
int64_t flipEdgeOf(Mesh& m, Incidence& inc, uint32_t t, FlipJournal& journal) {
  uint32_t* v = &m.indices[3 * size_t(t)];
  std::array<int, 3> order{0, 1, 2};
  auto len = [&](int k) {
    const Vec3 d = Vec3(m.positions[v[(k + 1) % 3]]) - Vec3(m.positions[v[k]]);
    return glm::dot(d, d);
  };
  std::sort(order.begin(), order.end(), [&](int a, int b) { return len(a) > len(b); });
  for (int k : order) {
    const uint32_t u = v[k], w = v[(k + 1) % 3], x = v[(k + 2) % 3];
    const int64_t t2 = triangleWithEdge(m, inc, w, u, t);
    if (t2 < 0) continue;
    uint32_t* v2 = &m.indices[3 * size_t(t2)];
    uint32_t y = v2[0] + v2[1] + v2[2] - u - w;
    if (y == x || edgeExists(m, inc, x, y)) continue;
    // (u, w, x) and (w, u, y) -> (x, u, y) and (y, w, x): the same oriented boundary.
    journal.push_back({t, {v[0], v[1], v[2]}});
    journal.push_back({uint32_t(t2), {v2[0], v2[1], v2[2]}});
    v[0] = x, v[1] = u, v[2] = y;
    v2[0] = y, v2[1] = w, v2[2] = x;
    inc.remove(w, t), inc.remove(u, uint32_t(t2));
    inc.tris[y].push_back(t), inc.tris[x].push_back(uint32_t(t2));
    return t2;
  }
  return -1;
}

/// For the lattice check's pairs: an index of the triangles near them only, much cheaper than one
/// of the whole mesh. The region: the cubes (16 voxels) that the pairs' triangle boxes, grown by
/// 8 voxels, reach; every triangle whose box meets the region is filed. A query that stays in the
/// region then finds what a full index finds; one that leaves it marks the index incomplete, and
/// the repair runs again from the input with a full index.
TriangleIndex localIndexAround(const Mesh& m, const std::vector<TrianglePair>& pairs, double latticeH) {
  const double reach = 8.0 * latticeH, coarse = 16.0 * latticeH;
  const auto cube = [inv = 1.0 / coarse](double x) { return TriangleIndex::regionCoord(x, inv); };
  std::vector<uint64_t> region;
  for (const TrianglePair& p : pairs)
    for (uint32_t t : {p.a, p.b}) {
      const uint32_t* v = &m.indices[3 * size_t(t)];
      Vec3 lo(m.positions[v[0]]), hi = lo;
      for (int k = 1; k < 3; ++k) lo = glm::min(lo, Vec3(m.positions[v[k]])), hi = glm::max(hi, Vec3(m.positions[v[k]]));
      lo -= Vec3(reach), hi += Vec3(reach);
      const int64_t cl[3] = {cube(lo.x), cube(lo.y), cube(lo.z)}, ch[3] = {cube(hi.x), cube(hi.y), cube(hi.z)};
      for (int64_t x = cl[0]; x <= ch[0]; ++x)
        for (int64_t y = cl[1]; y <= ch[1]; ++y)
          for (int64_t z = cl[2]; z <= ch[2]; ++z)
            region.push_back(TriangleIndex::regionKey(x, y, z));
    }
  std::sort(region.begin(), region.end());
  region.erase(std::unique(region.begin(), region.end()), region.end());
  // The region's cubes as a dense box of flags (when not too large) for the test of every
  // triangle below; else binary searches.
  int64_t rlo[3] = {INT64_MAX, INT64_MAX, INT64_MAX}, rhi[3] = {INT64_MIN, INT64_MIN, INT64_MIN};
  for (uint64_t k : region) {
    int64_t c[3];
    TriangleIndex::regionCoords(k, c);
    for (int a = 0; a < 3; ++a) rlo[a] = std::min(rlo[a], c[a]), rhi[a] = std::max(rhi[a], c[a]);
  }
  const int64_t rn[3] = {rhi[0] - rlo[0] + 1, rhi[1] - rlo[1] + 1, rhi[2] - rlo[2] + 1};
  std::vector<uint8_t> dense;
  if (double(rn[0]) * double(rn[1]) * double(rn[2]) <= double(1 << 26)) {
    dense.assign(size_t(rn[0] * rn[1] * rn[2]), 0);
    for (uint64_t k : region) {
      int64_t c[3];
      TriangleIndex::regionCoords(k, c);
      dense[size_t(((c[0] - rlo[0]) * rn[1] + (c[1] - rlo[1])) * rn[2] + (c[2] - rlo[2]))] = 1;
    }
  }
  auto inRegionCube = [&](int64_t x, int64_t y, int64_t z) {
    if (dense.empty()) return std::binary_search(region.begin(), region.end(), TriangleIndex::regionKey(x, y, z));
    if (x < rlo[0] || x > rhi[0] || y < rlo[1] || y > rhi[1] || z < rlo[2] || z > rhi[2]) return false;
    return dense[size_t(((x - rlo[0]) * rn[1] + (y - rlo[1])) * rn[2] + (z - rlo[2]))] != 0;
  };
  std::vector<uint8_t> inRegion(m.triangleCount(), 0);
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, m.triangleCount(), 8192), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t t = r.begin(); t < r.end(); ++t) {
      const uint32_t* v = &m.indices[3 * t];
      Vec3 lo(m.positions[v[0]]), hi = lo;
      for (int k = 1; k < 3; ++k) lo = glm::min(lo, Vec3(m.positions[v[k]])), hi = glm::max(hi, Vec3(m.positions[v[k]]));
      bool in = false;
      const int64_t cl[3] = {cube(lo.x), cube(lo.y), cube(lo.z)}, ch[3] = {cube(hi.x), cube(hi.y), cube(hi.z)};
      for (int64_t x = cl[0]; x <= ch[0] && !in; ++x)
        for (int64_t y = cl[1]; y <= ch[1] && !in; ++y)
          for (int64_t z = cl[2]; z <= ch[2] && !in; ++z)
            in = inRegionCube(x, y, z);
      inRegion[t] = in;
    }
  });
  std::vector<uint32_t> subset;
  for (size_t t = 0; t < m.triangleCount(); ++t)
    if (inRegion[t]) subset.push_back(uint32_t(t));
  TriangleIndex index(m, subset);
  index.setRegion(coarse, std::move(region));
  return index;
}

void repairRounds(Mesh& m, const TriangleIndex& index, const VertexCorners& corners, std::vector<TrianglePair> pairs,
                  InputPositions& input, const Fallbacks& fallback, const Projector& project, int maxRounds,
                  RepairStats& st, FlipJournal& journal);
}  // namespace

RepairStats repairSelfIntersections(Mesh& m, const std::vector<Vec3f>& fallback, const std::vector<uint8_t>& feature,
                                    const Projector& project, bool pinCornersFirst, int maxRounds,
                                    double latticeH) {
  RepairStats st;
  std::vector<TrianglePair> found;
  std::optional<TriangleIndex> built;
  // The input's incidence: the check's and every attempt's (each starts from the input).
  std::optional<VertexCorners> corners;
  if (latticeH > 0.0) {
    LatticeCheckStats ls;
    corners.emplace(m);
    found = selfIntersectingPairsOnLattice(m, latticeH, &ls, &*corners);
    st.uncertifiedTriangles = ls.uncertifiedTriangles;
  } else {
    built.emplace(m);
    found = built->allPairs(m);
    st.uncertifiedTriangles = m.triangleCount();
  }
  st.initialPairs = found.size();
  if (found.empty()) return st;
  if (!corners) corners.emplace(m);
  InputPositions input(m);
  FlipJournal journal;
  auto restore = [&] {
    input.restore();
    for (size_t i = journal.size(); i-- > 0;)
      std::copy(journal[i].second.begin(), journal[i].second.end(), m.indices.begin() + std::ptrdiff_t(3 * size_t(journal[i].first)));
    journal.clear();
  };
  if (!built) built.emplace(localIndexAround(m, found, latticeH));
  const TriangleIndex& index = *built;
  // Attempts, each from the input, until one leaves no pair: the preferred fallbacks (with
  // `pinCornersFirst`, corners kept) projected onto the surface; the plain fallbacks projected; the plain
  // fallbacks as they are (projection can bring a fold back).
  static const Projector none;
  for (int attempt = 0; attempt < 3; ++attempt) {
    if (attempt == 0 && !pinCornersFirst) continue;
    if (attempt == 1 && !project) continue;
    if (st.rounds > 0) {
      if (st.remainingPairs == 0) break;
      restore();
      // The figures describe the mesh returned: the last attempt's moves (rounds count them all).
      st.movedVertices = st.flippedEdges = st.smoothedVertices = st.unflippedEdges = st.pulledBackVertices = 0;
    }
    const Fallbacks fb{fallback, feature, input, attempt == 0};
    repairRounds(m, index, *corners, found, input, fb, attempt < 2 ? project : none, maxRounds, st, journal);
  }
  if (index.incomplete()) {
    // A query left the local index's region: everything again with the full index.
    restore();
    RepairStats full = repairSelfIntersections(m, fallback, feature, project, pinCornersFirst, maxRounds, 0.0);
    full.uncertifiedTriangles = st.uncertifiedTriangles;
    return full;
  }
  return st;
}

namespace {

/// The state of one repair attempt (repairRounds): per vertex how far it has gone toward its
/// fallback, per triangle whether its edge was flipped, and the triangles to test again.
class RepairRound {
 public:
  RepairRound(Mesh& m, const TriangleIndex& index, const VertexCorners& corners, InputPositions& input,
              const Fallbacks& fallback, const Projector& project, RepairStats& st, FlipJournal& journal)
      : m_(m), index_(index), input_(input), fallback_(fallback), project_(project), st_(st),
        journal_(journal), level_(m.positions.size(), 0), moved_(m.positions.size(), 0), smoothed_(m.positions.size(), 0),
        flipped_(m.triangleCount(), 0), dirtyMark_(m.triangleCount(), 0), inc_(corners), changed_(index) {}

  /// One round on the pairs left by the last: false when there was nothing left to try.
  bool run(std::vector<TrianglePair>& pairs) {
    st_.rounds++;
    std::vector<uint32_t> bad;
    for (const TrianglePair& p : pairs) bad.push_back(p.a), bad.push_back(p.b);
    std::sort(bad.begin(), bad.end());
    bad.erase(std::unique(bad.begin(), bad.end()), bad.end());
    changedVerts_.clear(), dirty_.clear(), targets_.clear();
    for (uint32_t t : bad) stepTriangle(t);
    if (project_ && !changedVerts_.empty()) project_(changedVerts_, targets_);
    for (size_t i = 0; i < changedVerts_.size(); ++i) {
      const uint32_t v = changedVerts_[i];
      input_.set(v, targets_[i]);
    }
    for (uint32_t v : changedVerts_) refile(v);
    if (changedVerts_.empty() && dirty_.empty()) smoothCorners(bad);
    for (uint32_t v : changedVerts_) {
      moved_[v] = 0;
      for (uint32_t t : inc_.tris[v]) markDirty(t);
    }
    if (dirty_.empty()) return false;  // nothing left to try
    // Every triangle that moved is filed in changed_ where it is now: no margin.
    std::vector<TrianglePair> next = index_.pairsOf(m_, dirty_, changed_, 0.0);
    for (const TrianglePair& p : pairs)
      if (!dirtyMark_[p.a] && !dirtyMark_[p.b]) next.push_back(p);
    for (uint32_t t : dirty_) dirtyMark_[t] = 0;
    pairs.swap(next);
    return true;
  }

 private:
  /// v moved: its triangles are filed again where they are now.
  void refile(uint32_t v) {
    for (uint32_t t : inc_.tris[v]) changed_.add(m_, t);
  }
  void markDirty(uint32_t t) {
    if (!dirtyMark_[t]) dirtyMark_[t] = 1, dirty_.push_back(t);
  }
  bool done(uint32_t v) const { return level_[v] >= 2 || input_[v] == fallback_[v]; }
  /// A corner kept in place in this attempt (its fallback is where it is): not even the last
  /// resort moves it; an attempt that needs it to move fails, and the next frees it.
  bool pinned(uint32_t v) const { return featureOf(v) == 2 && input_[v] == fallback_[v]; }
  int featureOf(uint32_t v) const { return fallback_.feature.empty() ? 0 : int(fallback_.feature[v]); }
  /// One step of vertex v toward its fallback (halfway, then all the way), once per round; the
  /// targets are projected onto the surface (when a projector is given) after the round's steps.
  void step(uint32_t v) {
    if (done(v) || moved_[v]) return;
    moved_[v] = 1;
    if (level_[v] == 0) st_.movedVertices++;
    level_[v]++;
    targets_.push_back(level_[v] == 1 ? Vec3f(0.5 * (Vec3(input_[v]) + Vec3(fallback_[v]))) : fallback_[v]);
    changedVerts_.push_back(v);
  }
  /// Triangle t of a remaining pair: its corners toward their fallbacks; once there, its edge
  /// flipped; once flipped too, its neighbourhood relaxed.
  void stepTriangle(uint32_t t) {
    // Plain vertices first; feature vertices (corners, creases) only once those are at their
    // fallback, so that a fold next to a feature does not cost the feature its sharpness.
    bool atFallback = true;
    for (int pass = 0; pass < 2 && atFallback; ++pass)  // plain vertices, then features
      for (int k = 0; k < 3; ++k) {
        const uint32_t v = m_.indices[3 * size_t(t) + k];
        if (done(v) || (pass == 0 && featureOf(v) > 0)) continue;
        atFallback = false;
        step(v);
      }
    if (atFallback && flipped_[t]) {
      // Its own corners and its flip did not help: relax the neighbourhood (the corners of the
      // triangles around its corners), which is where the other sheet's fold comes from.
      for (int k = 0; k < 3; ++k)
        for (uint32_t s2 : inc_.tris[m_.indices[3 * size_t(t) + k]])
          for (int j = 0; j < 3; ++j) step(m_.indices[3 * size_t(s2) + j]);
    }
    if (atFallback && !flipped_[t]) {
      flipped_[t] = 1;
      const int64_t t2 = flipEdgeOf(m_, inc_, t, journal_);
      if (t2 >= 0) {
        flipped_[size_t(t2)] = 1;
        changed_.add(m_, t), changed_.add(m_, uint32_t(t2));
        st_.flippedEdges++;
        markDirty(t), markDirty(uint32_t(t2));
      }
    }
  }
  /// Last resort, where the fallbacks and flips did not help: each corner of a remaining
  /// triangle moves toward the centroid of its neighbours (halfway or all the way) when that
  /// lowers the number of pairs its triangles take part in (verified, exact).
  void smoothCorners(const std::vector<uint32_t>& bad) {
    std::vector<uint32_t> corners;
    for (uint32_t t : bad)
      for (int k = 0; k < 3; ++k) corners.push_back(m_.indices[3 * size_t(t) + k]);
    std::sort(corners.begin(), corners.end());
    corners.erase(std::unique(corners.begin(), corners.end()), corners.end());
    for (uint32_t v : corners) {
      if (smoothed_[v] >= 8 || pinned(v)) continue;
      smoothed_[v]++;
      Vec3 c(0.0);
      int n = 0;
      for (uint32_t s2 : inc_.tris[v])
        for (int j = 0; j < 3; ++j)
          if (m_.indices[3 * size_t(s2) + j] != v) c += Vec3(m_.positions[m_.indices[3 * size_t(s2) + j]]), ++n;
      if (!n) continue;
      c /= double(n);
      const Vec3f here = m_.positions[v];
      // The trial positions are within |c - here| of where v's triangles were filed.
      const double reach = 2.0 * glm::length(c - Vec3(here));
      size_t best = index_.pairsOf(m_, inc_.tris[v], changed_, reach).size();
      Vec3f bestAt = here;
      for (double f : {0.5, 1.0}) {
        input_.set(v, Vec3f(Vec3(here) + f * (c - Vec3(here))));
        const size_t k = index_.pairsOf(m_, inc_.tris[v], changed_, reach).size();
        if (k < best) best = k, bestAt = m_.positions[v];
      }
      input_.set(v, bestAt);
      if (bestAt != here) changedVerts_.push_back(v), st_.smoothedVertices++, refile(v);
    }
  }

 public:
  /// After the pairs are gone: every moved vertex goes back toward where the mesher put it, as
  /// far as its triangles stay free of pairs (tested exactly, as every move is): all the way
  /// back, else three quarters, half or a quarter of the way (projected onto the surface like
  /// the repair's own targets). The repair moves a fold's vertices in big steps (halfway, then to
  /// the fallback) and most need less: this gives back the sharpness the big steps took. A move
  /// can only create pairs with the moved vertex's triangles, so testing those is the whole
  /// check. Four sweeps (a vertex can go back once its neighbour has); before the first and the
  /// third, the flips that are no longer needed are undone.
  void pullBack() {
    std::vector<uint32_t> verts;
    for (uint32_t v : input_.written())  // (a vertex off its place was written)
      if ((level_[v] > 0 || smoothed_[v] > 0) && m_.positions[v] != input_[v]) verts.push_back(v);
    // Corners first, then creases, then the rest: where a fold needs some vertex off its place,
    // it should be one that costs no sharpness.
    std::stable_sort(verts.begin(), verts.end(), [&](uint32_t a, uint32_t b) { return featureOf(a) > featureOf(b); });
    for (int sweep = 0; sweep < 4; ++sweep) {
      if (sweep == 0 || sweep == 2) unflip();
      pullBackSweep(verts);
    }
  }

 private:
  /// Undoes the flips (latest first) whose two triangles are still as the flip left them, where
  /// the quad's own diagonal is free again: no other triangle holds it, and neither triangle is
  /// in a pair once restored.
  void unflip() {
    for (size_t i = journal_.size(); i >= 2; i -= 2) {
      const uint32_t t = journal_[i - 2].first, t2 = journal_[i - 1].first;
      // Before the flip t and t2 were (u, w, x) and (w, u, y), each from any corner (flipEdgeOf
      // flips an edge k of t, longest first); the flip wrote (x, u, y) and (y, w, x).
      const std::array<uint32_t, 3> a = journal_[i - 2].second, b = journal_[i - 1].second;
      uint32_t* v = &m_.indices[3 * size_t(t)];
      uint32_t* v2 = &m_.indices[3 * size_t(t2)];
      const uint32_t x = v[0], u = v[1], y = v[2], w = v2[1];
      auto rotationOf = [](const std::array<uint32_t, 3>& c, uint32_t p, uint32_t q, uint32_t r) {
        for (int k = 0; k < 3; ++k)
          if (c[size_t(k)] == p && c[size_t((k + 1) % 3)] == q && c[size_t((k + 2) % 3)] == r) return true;
        return false;
      };
      // Still as the flip left them (neither changed by a later flip)?
      if (!(v2[0] == y && v2[2] == x && rotationOf(a, u, w, x) && rotationOf(b, w, u, y))) continue;
      if (edgeExists(m_, inc_, u, w)) continue;
      const std::array<uint32_t, 3> fa{v[0], v[1], v[2]}, fb{v2[0], v2[1], v2[2]};
      auto set = [&](const std::array<uint32_t, 3>& p, const std::array<uint32_t, 3>& q, uint32_t out1, uint32_t out2,
                     uint32_t in1, uint32_t in2) {
        std::copy(p.begin(), p.end(), v), std::copy(q.begin(), q.end(), v2);
        inc_.remove(out1, t), inc_.remove(out2, t2);
        inc_.tris[in1].push_back(t), inc_.tris[in2].push_back(t2);
        changed_.add(m_, t), changed_.add(m_, t2);
      };
      // (x, u, y), (y, w, x) -> (u, w, x), (w, u, y): t loses y and gains w; t2 loses x, gains u.
      set(a, b, y, x, w, u);
      if (index_.pairsOf(m_, {t, t2}, changed_, 0.0).empty()) {
        st_.unflippedEdges++;
        continue;
      }
      set(fa, fb, w, u, y, x);
    }
  }

  /// One sweep of pullBack over `verts`.
  void pullBackSweep(const std::vector<uint32_t>& verts) {
    std::vector<uint32_t> one(1);
    std::vector<Vec3f> target(1);
    for (uint32_t v : verts) {
      const Vec3f here = m_.positions[v];
      if (here == input_[v]) continue;
      for (double f : {1.0, 0.75, 0.5, 0.25}) {
        target[0] = f == 1.0 ? input_[v] : Vec3f(Vec3(here) + f * (Vec3(input_[v]) - Vec3(here)));
        if (f < 1.0 && project_) one[0] = v, project_(one, target);
        if (target[0] == here) break;
        input_.set(v, target[0]);
        // v's triangles were filed where v was: the trial is within |target - here| of that.
        const double reach = 2.0 * glm::length(Vec3(target[0]) - Vec3(here));
        if (index_.pairsOf(m_, inc_.tris[v], changed_, reach).empty()) {
          refile(v);
          st_.pulledBackVertices++;
          break;
        }
        input_.set(v, here);
      }
    }
  }

 private:
  Mesh& m_;
  const TriangleIndex& index_;
  InputPositions& input_;  // every write of a position goes through input_.set
  const Fallbacks& fallback_;
  const Projector& project_;
  RepairStats& st_;
  FlipJournal& journal_;
  std::vector<uint8_t> level_, moved_, smoothed_;  // per vertex
  std::vector<uint8_t> flipped_, dirtyMark_;       // per triangle
  Incidence inc_;
  TriangleIndex::Changed changed_;  // triangles moved or flipped: not where the index filed them
  std::vector<uint32_t> changedVerts_, dirty_;  // this round's
  std::vector<Vec3f> targets_;                  // this round's, one per changed vertex of the steps
};

void repairRounds(Mesh& m, const TriangleIndex& index, const VertexCorners& corners, std::vector<TrianglePair> pairs,
                  InputPositions& input, const Fallbacks& fallback, const Projector& project, int maxRounds,
                  RepairStats& st, FlipJournal& journal) {
  RepairRound state(m, index, corners, input, fallback, project, st, journal);
  for (int round = 0; round < maxRounds && !pairs.empty(); ++round)
    if (!state.run(pairs)) break;
  st.remainingPairs = pairs.size();
  if (pairs.empty()) state.pullBack();
}

}  // namespace

}  // namespace sdfkit::mesh

namespace sdfkit::mesh {

namespace {

/// Twice the area of a triangle, in double (zero for collinear corners).
double doubleArea(const Vec3f& a, const Vec3f& b, const Vec3f& c) {
  return glm::length(glm::cross(Vec3(b) - Vec3(a), Vec3(c) - Vec3(a)));
}

/// Closed boxes that share at least a point.
bool overlaps(const Aabb& a, const Aabb& b) { return !Aabb::intersect(a, b).empty(); }

Aabb triangleBox(const Mesh& m, uint32_t t) {
  Aabb b;
  for (int k = 0; k < 3; ++k) b.extend(Vec3(m.positions[m.indices[3 * size_t(t) + size_t(k)]]));
  return b;
}

/// The edge collapses of collapseRemainingIntersections, over the triangles near the pairs.
class EdgeCollapser {
 public:
  EdgeCollapser(Mesh& m, const std::vector<TrianglePair>& pairs, double reach) : m_(m), removed_(m.triangleCount(), 0) {
    // The neighbourhood: every triangle whose box meets a pair triangle's box grown by `reach`.
    std::vector<Aabb> grown;
    for (const TrianglePair& p : pairs)
      for (uint32_t t : {p.a, p.b}) grown.push_back(triangleBox(m, t).expanded(reach));
    for (size_t t = 0; t < m.triangleCount(); ++t) {
      const Aabb b = triangleBox(m, uint32_t(t));
      if (std::any_of(grown.begin(), grown.end(), [&](const Aabb& g) { return overlaps(g, b); })) near_.push_back(uint32_t(t));
    }
    for (uint32_t t : near_)
      for (int k = 0; k < 3; ++k) fan_[corner(t, k)].push_back(t);
  }

  /// Rounds over the live triangles that still intersect, until none is left, no collapse helps
  /// or `maxCollapses` have been made; returns the collapses.
  size_t run(size_t maxCollapses) {
    size_t collapses = 0, neutral = 0;
    for (bool progress = true; progress && collapses < maxCollapses;) {
      progress = false;
      std::vector<uint32_t> bad;
      for (uint32_t t : near_)
        if (!removed_[t] && partners(t) > 0) bad.push_back(t);
      for (uint32_t t : bad)
        if (!removed_[t] && partners(t) > 0 && collapseAnEdgeOf(t)) ++collapses, progress = true;
      if (progress || bad.empty() || neutral >= 4 * bad.size()) continue;
      // Stuck: one collapse that keeps the count (every collapse removes a vertex, so this ends),
      // which may open the way for one that lowers it.
      allowEqual_ = true;
      for (uint32_t t : bad)
        if (!removed_[t] && partners(t) > 0 && collapseAnEdgeOf(t)) {
          ++collapses, ++neutral, progress = true;
          break;
        }
      allowEqual_ = false;
    }
    return collapses;
  }

  const std::vector<uint8_t>& removed() const { return removed_; }

 private:
  uint32_t& corner(uint32_t t, int k) { return m_.indices[3 * size_t(t) + size_t(k)]; }
  bool holds(uint32_t t, uint32_t v) { return corner(t, 0) == v || corner(t, 1) == v || corner(t, 2) == v; }
  bool intersect(uint32_t a, uint32_t b) {
    return overlaps(triangleBox(m_, a), triangleBox(m_, b)) && trianglesIntersect(m_, a, b);
  }
  /// Intersecting partners of t among the live neighbourhood.
  size_t partners(uint32_t t) {
    size_t n = 0;
    for (uint32_t s : near_) n += s != t && !removed_[s] && intersect(t, s);
    return n;
  }
  /// Intersecting pairs with at least one triangle in ts (each pair once).
  size_t pairsAround(const std::vector<uint32_t>& ts) {
    size_t n = 0;
    for (size_t i = 0; i < ts.size(); ++i) {
      n += partners(ts[i]);
      for (size_t j = 0; j < i; ++j) n -= intersect(ts[i], ts[j]);  // counted from both sides
    }
    return n;
  }
  /// The vertices of v's live triangles (v included), sorted.
  std::vector<uint32_t> ring(uint32_t v) {
    std::vector<uint32_t> r;
    for (uint32_t s : fan_[v])
      if (!removed_[s])
        for (int j = 0; j < 3; ++j) r.push_back(corner(s, j));
    std::sort(r.begin(), r.end());
    r.erase(std::unique(r.begin(), r.end()), r.end());
    return r;
  }

  /// Tries t's edges, shortest first, each merged at its midpoint or at either end; keeps the first
  /// collapse that is allowed and lowers the pairs around it.
  bool collapseAnEdgeOf(uint32_t t) {
    const uint32_t v[3] = {corner(t, 0), corner(t, 1), corner(t, 2)};
    auto len = [&](int k) { return glm::length(Vec3(m_.positions[v[(k + 1) % 3]]) - Vec3(m_.positions[v[k]])); };
    int order[3] = {0, 1, 2};
    std::sort(order, order + 3, [&](int a, int b) { return len(a) < len(b); });
    for (int k : order)
      if (collapse(v[k], v[(k + 1) % 3])) return true;
    return false;
  }

  /// Collapses edge (u, w) into u when that is allowed and lowers the pairs around it.
  bool collapse(uint32_t u, uint32_t w) {
    const std::vector<uint32_t> nu = ring(u), nw = ring(w);
    // Link condition: u and w share exactly the two opposite vertices, so the mesh stays a
    // closed 2-manifold (and not a tetrahedron folded flat: at least 10 ring entries).
    std::vector<uint32_t> common;
    std::set_intersection(nu.begin(), nu.end(), nw.begin(), nw.end(), std::back_inserter(common));
    common.erase(std::remove_if(common.begin(), common.end(), [&](uint32_t x) { return x == u || x == w; }), common.end());
    std::vector<uint32_t> edge, moved;  // the two triangles of the edge; w's other triangles
    for (uint32_t s : fan_[w])
      if (!removed_[s]) (holds(s, u) ? edge : moved).push_back(s);
    if (common.size() != 2 || edge.size() != 2 || nu.size() + nw.size() < 10) return false;
    std::vector<uint32_t> around = moved;  // every live triangle whose corners change or move
    for (uint32_t s : fan_[u])
      if (!removed_[s] && !holds(s, w)) around.push_back(s);
    std::vector<uint32_t> before = around;
    before.insert(before.end(), edge.begin(), edge.end());
    const size_t pairsBefore = pairsAround(before);
    const Vec3f pu = m_.positions[u], pw = m_.positions[w];
    for (const Vec3f& q : {Vec3f(0.5f * (pu + pw)), pu, pw}) {
      for (uint32_t s : moved)
        for (int j = 0; j < 3; ++j)
          if (corner(s, j) == w) corner(s, j) = u;
      for (uint32_t s : edge) removed_[s] = 1;
      m_.positions[u] = q;
      const size_t after = allowed(around, nu, nw, u, w, q) ? pairsAround(around) : SIZE_MAX;
      if (after < pairsBefore || (allowEqual_ && after == pairsBefore)) {
        for (uint32_t s : moved) fan_[u].push_back(s);
        return true;
      }
      for (uint32_t s : moved)  // undo
        for (int j = 0; j < 3; ++j)
          if (corner(s, j) == u) corner(s, j) = w;
      for (uint32_t s : edge) removed_[s] = 0;
      m_.positions[u] = pu;
    }
    return false;
  }

  /// No degenerate triangle around the merged vertex, and no other vertex at its position q.
  bool allowed(const std::vector<uint32_t>& around, const std::vector<uint32_t>& nu, const std::vector<uint32_t>& nw,
               uint32_t u, uint32_t w, const Vec3f& q) {
    for (uint32_t s : around) {
      const Vec3f& a = m_.positions[corner(s, 0)];
      if (!(doubleArea(a, m_.positions[corner(s, 1)], m_.positions[corner(s, 2)]) > 1e-12 * (1.0 + glm::dot(Vec3(a), Vec3(a)))))
        return false;
    }
    for (const std::vector<uint32_t>* r : {&nu, &nw})
      for (uint32_t x : *r)
        if (x != u && x != w && m_.positions[x] == q) return false;
    return true;
  }

  Mesh& m_;
  bool allowEqual_ = false;  // also keep a collapse that leaves the count as it is
  std::vector<uint32_t> near_;
  std::vector<uint8_t> removed_;
  std::unordered_map<uint32_t, std::vector<uint32_t>> fan_;  // vertex -> triangles of the neighbourhood
};

/// Drops the removed triangles (and their materials) and the vertices no triangle uses any more
/// (with their normals and colours); returns how many vertices went.
size_t compactRemoved(Mesh& m, const std::vector<uint8_t>& removed) {
  std::vector<uint32_t> idx;
  std::vector<int32_t> mats;
  idx.reserve(m.indices.size());
  const bool perTriangle = m.triangleMaterial.size() == m.triangleCount();
  for (size_t t = 0; t < m.triangleCount(); ++t) {
    if (removed[t]) continue;
    idx.insert(idx.end(), m.indices.begin() + std::ptrdiff_t(3 * t), m.indices.begin() + std::ptrdiff_t(3 * t + 3));
    if (perTriangle) mats.push_back(m.triangleMaterial[t]);
  }
  std::vector<uint32_t> remap(m.positions.size(), UINT32_MAX);
  for (uint32_t i : idx) remap[i] = 0;
  uint32_t next = 0;
  for (size_t i = 0; i < remap.size(); ++i) {
    if (remap[i] != 0) continue;
    remap[i] = next;
    m.positions[next] = m.positions[i];
    if (!m.normals.empty()) m.normals[next] = m.normals[i];
    if (!m.colors.empty()) m.colors[next] = m.colors[i];
    ++next;
  }
  const size_t gone = m.positions.size() - next;
  m.positions.resize(next);
  if (!m.normals.empty()) m.normals.resize(next);
  if (!m.colors.empty()) m.colors.resize(next);
  for (uint32_t& i : idx) i = remap[i];
  m.indices = std::move(idx);
  if (perTriangle) m.triangleMaterial = std::move(mats);
  return gone;
}

}  // namespace

CollapseStats collapseRemainingIntersections(Mesh& m, double reach, int maxCollapses) {
  CollapseStats st;
  const std::vector<TrianglePair> pairs = selfIntersectingPairs(m);
  st.initialPairs = st.remainingPairs = pairs.size();
  if (pairs.empty()) return st;
  EdgeCollapser collapser(m, pairs, reach);
  st.collapses = collapser.run(size_t(std::max(0, maxCollapses)));
  if (st.collapses == 0) return st;
  st.removedVertices = compactRemoved(m, collapser.removed());
  st.remainingPairs = selfIntersectingPairs(m).size();  // verified over the whole mesh
  return st;
}

}  // namespace sdfkit::mesh
