#include "core/parallel.h"
#include "mesh/postprocess.h"
#include "core/progress.h"

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModHausdorffT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include <algorithm>
#include <functional>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <cstdlib>
#include <cstring>
#include <iterator>
#include <unordered_map>

#include "core/error.h"
#include "core/process.h"
#include "core/versions.h"
#include "mesh/self_intersections.h"
#include "mesh/vdb_mesher.h"

namespace sdfkit::mesh {

namespace {

struct Traits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
  VertexAttributes(OpenMesh::Attributes::Status);
  FaceAttributes(OpenMesh::Attributes::Status | OpenMesh::Attributes::Normal);
  EdgeAttributes(OpenMesh::Attributes::Status);
  HalfedgeAttributes(OpenMesh::Attributes::PrevHalfedge);
};
/// OpenMesh's mesh, with its topological test of a collapse (is_collapse_ok, which the decimater
/// calls on this type) remembered for the edges of one vertex until the next collapse: the
/// intersection module asks it for every edge of a vertex when it ranks them (setPeers), and the
/// decimater asks again for the same edges; the test was a third of decimation's time, half of
/// it repeated. Each decimation builds its mesh afresh (decimateOnce), and while it runs every
/// change of the connectivity is the decimater's collapse().
struct OMesh : OpenMesh::TriMesh_ArrayKernelT<Traits> {
  using Base = OpenMesh::TriMesh_ArrayKernelT<Traits>;
  bool is_collapse_ok(HalfedgeHandle h) {
    const VertexHandle v0 = from_vertex_handle(h);
    if (v0 != okV0_) okV0_ = v0, ok_.clear();
    for (const auto& e : ok_)
      if (e.first == h) return e.second;
    const bool r = Base::is_collapse_ok(h);
    ok_.emplace_back(h, r);
    return r;
  }
  void collapse(HalfedgeHandle h) {
    ok_.clear();
    Base::collapse(h);
  }

 private:
  VertexHandle okV0_;
  std::vector<std::pair<HalfedgeHandle, bool>> ok_;  // okV0_'s edges tested since the last collapse
};

struct Converted {
  OMesh om;
  OpenMesh::FPropHandleT<int32_t> material;
  OpenMesh::VPropHandleT<uint32_t> original;  // the vertex's index in the input mesh
  size_t rejected = 0;
};

void toOpenMesh(const Mesh& m, Converted& c) {
  c.om.add_property(c.material);
  c.om.add_property(c.original);
  std::vector<OMesh::VertexHandle> vh(m.positions.size());
  for (size_t i = 0; i < m.positions.size(); ++i) {
    vh[i] = c.om.add_vertex(OMesh::Point(m.positions[i].x, m.positions[i].y, m.positions[i].z));
    c.om.property(c.original, vh[i]) = uint32_t(i);
  }
  for (size_t t = 0; t < m.triangleCount(); ++t) {
    const uint32_t* v = &m.indices[t * 3];
    auto fh = c.om.add_face(vh[v[0]], vh[v[1]], vh[v[2]]);
    if (!fh.is_valid()) {
      ++c.rejected;
      continue;
    }
    c.om.property(c.material, fh) = m.triangleMaterial.size() == m.triangleCount() ? m.triangleMaterial[t] : 0;
  }
}

void fromOpenMesh(Converted& c, Mesh& m, std::vector<uint32_t>* original = nullptr) {
  c.om.garbage_collection();
  m.positions.clear();
  m.indices.clear();
  m.triangleMaterial.clear();
  m.positions.reserve(c.om.n_vertices());
  if (original) original->clear();
  for (auto v : c.om.vertices()) {
    auto p = c.om.point(v);
    m.positions.emplace_back(float(p[0]), float(p[1]), float(p[2]));
    if (original) original->push_back(c.om.property(c.original, v));
  }
  for (auto f : c.om.faces()) {
    for (auto v : c.om.fv_range(f)) m.indices.push_back(uint32_t(v.idx()));
    m.triangleMaterial.push_back(c.om.property(c.material, f));
  }
}

/// A binary decimation module: refuses a collapse after which a triangle around the kept vertex
/// would intersect another triangle (mesh/self_intersections.h: exact predicates). Candidates come
/// from a grid of face boxes, updated after every collapse (stale entries are skipped by checking
/// the face's current box).
template <class MeshT>
class ModIntersectionT : public OpenMesh::Decimater::ModBaseT<MeshT> {
 public:
  DECIMATING_MODULE(ModIntersectionT, MeshT, Intersection);
  explicit ModIntersectionT(MeshT& mesh) : Base(mesh, true) {}

  using Module = OpenMesh::Decimater::ModBaseT<MeshT>;
  /// The decimater keeps, per vertex, the first of its outgoing edges with the lowest priority
  /// among those every module allows (heap_vertex). Given what it asks too (its topological
  /// test, the other binary modules, the priority module), this module, asked first, decides
  /// for the whole vertex at its first edge: it ranks the vertex's edges that the others allow by
  /// (priority, order) and tests them for intersections in that order up to the first free of
  /// them, the edge the decimater would choose; it answers "legal" for that edge and "illegal"
  /// for every other, so the decimater makes the same choice while the intersection test runs
  /// about once per vertex update instead of once per edge, and the other modules are asked
  /// again for the chosen edge only.
  void setPeers(std::function<bool(const CollapseInfo&)> topologicallyLegal, std::vector<Module*> otherBinary,
                Module* priority) {
    legal_ = std::move(topologicallyLegal), others_ = std::move(otherBinary), priority_ = priority;
  }

  void initialize() override {
    stamp_.assign(this->mesh().n_faces(), 0);
    box_.assign(this->mesh().n_faces(), Box{});
    build();
    ++state_;
  }

  /// The grid of the live faces, cells 4 times their mean extent. Rebuilt each time half of the
  /// faces have gone: the faces grow as they go, and with cells of the input's size a late query
  /// visited thousands of cells and the stale entries of collapsed faces (csg at 128 to 1,038
  /// triangles: 50 s). The candidates of a query are every live face whose box meets it whatever
  /// the cells, so the answers, and the result, do not change.
  void build() {
    Mesh& m = this->mesh();
    double extent = 0.0;
    size_t n = 0;
    for (auto f : m.faces()) {
      const Box b = boxOf(f);
      extent += double(std::max({b.hi.x - b.lo.x, b.hi.y - b.lo.y, b.hi.z - b.lo.z}));
      ++n;
    }
    cell_ = n ? std::max(4.0 * extent / double(n), 1e-30) : 1.0;
    grid_.clear();
    for (auto f : m.faces()) insert(f);
    live_ = builtWith_ = n;
  }

  float collapse_priority(const CollapseInfo& ci) override {
    if (!priority_) return test(ci);
    if (rankedV0_ != ci.v0 || rankedState_ != state_) rank(ci.v0);
    return ci.v0v1 == chosen_ ? float(Base::LEGAL_COLLAPSE) : float(Base::ILLEGAL_COLLAPSE);
  }

  void postprocess_collapse(const CollapseInfo& ci) override {
    ++state_;
    live_ -= std::min<size_t>(live_, size_t(ci.fl.is_valid()) + size_t(ci.fr.is_valid()));
    if (2 * live_ < builtWith_) {
      build();
      return;
    }
    for (auto f : this->mesh().vf_range(ci.v1)) insert(f);
  }

 private:
  /// v0's edge that heap_vertex will keep (see setPeers).
  void rank(typename Mesh::VertexHandle v0) {
    Mesh& m = this->mesh();
    struct Candidate {
      float priority;
      int order;
      typename Mesh::HalfedgeHandle h;
    };
    std::vector<Candidate> cand;
    int order = 0;
    for (auto h : m.voh_range(v0)) {
      const CollapseInfo c(m, h);
      ++order;
      if (!legal_(c)) continue;
      const float pr = priority_->collapse_priority(c);  // cheap; the others only as needed, below
      if (pr >= 0.0f) cand.push_back({pr, order, h});
    }
    std::sort(cand.begin(), cand.end(), [](const Candidate& a, const Candidate& b) {
      return a.priority < b.priority || (a.priority == b.priority && a.order < b.order);
    });
    chosen_ = typename Mesh::HalfedgeHandle();
    for (const Candidate& c : cand) {
      const CollapseInfo ci(m, c.h);
      bool ok = true;
      for (Module* b : others_) ok = ok && b->collapse_priority(ci) >= 0.0f;
      if (ok && test(ci) >= 0.0f) {
        chosen_ = c.h;
        break;
      }
    }
    rankedV0_ = v0, rankedState_ = state_;
  }

  /// Whether collapsing ci makes two triangles intersect (ILLEGAL) or not (LEGAL).
  float test(const CollapseInfo& ci) {
    Mesh& m = this->mesh();
    // The triangles around v0 as they would be after the collapse (v0 -> v1, at p1).
    tris_.clear();
    Box all{Vec3f(std::numeric_limits<float>::max()), Vec3f(-std::numeric_limits<float>::max())};
    for (auto f : m.vf_range(ci.v0)) {
      if (f == ci.fl || f == ci.fr) continue;
      Tri t;
      int k = 0;
      for (auto v : m.fv_range(f)) {
        const auto vv = v == ci.v0 ? ci.v1 : v;
        t.id[k] = uint32_t(vv.idx());
        const auto& p = m.point(vv);
        t.p[k++] = Vec3f(float(p[0]), float(p[1]), float(p[2]));
      }
      const Vec3 n = glm::cross(Vec3(t.p[1]) - Vec3(t.p[0]), Vec3(t.p[2]) - Vec3(t.p[0]));
      if (glm::dot(n, n) == 0.0) return Base::ILLEGAL_COLLAPSE;  // a zero-area triangle
      t.box = {glm::min(t.p[0], glm::min(t.p[1], t.p[2])), glm::max(t.p[0], glm::max(t.p[1], t.p[2]))};
      all.lo = glm::min(all.lo, t.box.lo), all.hi = glm::max(all.hi, t.box.hi);
      tris_.push_back(t);
    }
    for (size_t i = 0; i < tris_.size(); ++i)
      for (size_t j = i + 1; j < tris_.size(); ++j)
        if (overlap(tris_[i].box, tris_[j].box) && trianglesIntersect(tris_[i].id, tris_[i].p, tris_[j].id, tris_[j].p))
          return Base::ILLEGAL_COLLAPSE;
    ++epoch_;
    for (auto f : m.vf_range(ci.v0)) stamp_[size_t(f.idx())] = epoch_;  // replaced by tris_
    const int64_t x0 = cellOf(all.lo.x), x1 = cellOf(all.hi.x), y0 = cellOf(all.lo.y), y1 = cellOf(all.hi.y),
                  z0 = cellOf(all.lo.z), z1 = cellOf(all.hi.z);
    for (int64_t x = x0; x <= x1; ++x)
      for (int64_t y = y0; y <= y1; ++y)
        for (int64_t z = z0; z <= z1; ++z) {
          auto it = grid_.find(key(x, y, z));
          if (it == grid_.end()) continue;
          for (int fi : it->second) {
            if (stamp_[size_t(fi)] == epoch_) continue;
            stamp_[size_t(fi)] = epoch_;
            const typename Mesh::FaceHandle g(fi);
            if (m.status(g).deleted() || !overlap(box_[size_t(fi)], all)) continue;
            Tri o;
            int k = 0;
            for (auto v : m.fv_range(g)) {
              o.id[k] = uint32_t(v.idx());
              const auto& p = m.point(v);
              o.p[k++] = Vec3f(float(p[0]), float(p[1]), float(p[2]));
            }
            o.box = box_[size_t(fi)];
            for (const Tri& t : tris_)
              if (overlap(t.box, o.box) && trianglesIntersect(t.id, t.p, o.id, o.p)) return Base::ILLEGAL_COLLAPSE;
          }
        }
    return Base::LEGAL_COLLAPSE;
  }

  struct Box {
    Vec3f lo, hi;
  };
  struct Tri {
    uint32_t id[3];
    Vec3f p[3];
    Box box;
  };
  static bool overlap(const Box& a, const Box& b) {
    return a.lo.x <= b.hi.x && b.lo.x <= a.hi.x && a.lo.y <= b.hi.y && b.lo.y <= a.hi.y && a.lo.z <= b.hi.z &&
           b.lo.z <= a.hi.z;
  }
  Box boxOf(typename Mesh::FaceHandle f) {
    Box b{Vec3f(std::numeric_limits<float>::max()), Vec3f(-std::numeric_limits<float>::max())};
    for (auto v : this->mesh().fv_range(f)) {
      const auto& p = this->mesh().point(v);
      const Vec3f q{float(p[0]), float(p[1]), float(p[2])};
      b.lo = glm::min(b.lo, q), b.hi = glm::max(b.hi, q);
    }
    return b;
  }
  int64_t cellOf(float c) const { return int64_t(std::floor(double(c) / cell_)); }
  static uint64_t key(int64_t x, int64_t y, int64_t z) {
    return (uint64_t(x & 0x1fffff) << 42) | (uint64_t(y & 0x1fffff) << 21) | uint64_t(z & 0x1fffff);
  }
  /// Files f by its box, and keeps the box: a face's corners change only in the collapses that
  /// insert it again (the faces around v1), so box_ stays exact for every live face.
  void insert(typename Mesh::FaceHandle f) {
    const Box b = boxOf(f);
    box_[size_t(f.idx())] = b;
    for (int64_t x = cellOf(b.lo.x); x <= cellOf(b.hi.x); ++x)
      for (int64_t y = cellOf(b.lo.y); y <= cellOf(b.hi.y); ++y)
        for (int64_t z = cellOf(b.lo.z); z <= cellOf(b.hi.z); ++z) {
          auto& l = grid_[key(x, y, z)];
          if (l.empty() || l.back() != f.idx()) l.push_back(f.idx());
        }
  }
  double cell_ = 1.0;
  size_t live_ = 0, builtWith_ = 0;  // faces now, and when the grid was built
  std::function<bool(const CollapseInfo&)> legal_;
  std::vector<Module*> others_;  // the other binary modules
  Module* priority_ = nullptr;
  uint64_t state_ = 0, rankedState_ = ~uint64_t(0);  // collapses so far; when ranked_ was made
  typename Mesh::VertexHandle rankedV0_;
  typename Mesh::HalfedgeHandle chosen_;  // rankedV0_'s edge the decimater will keep (none: invalid)
  std::unordered_map<uint64_t, std::vector<int>> grid_;
  std::vector<Box> box_;  // per face, as filed
  std::vector<uint32_t> stamp_;
  uint32_t epoch_ = 0;
  std::vector<Tri> tris_;
};

}  // namespace

constexpr uint32_t kNoVertex = 0xffffffffu;

namespace {

/// Welds bit-identical positions (the first of each keeps its normal) and drops the triangles
/// that the weld makes degenerate; the material list gets one entry per kept triangle.
void weldIdenticalPositions(Mesh& mesh, PostStats& stats) {
  const bool normals = mesh.normals.size() == mesh.positions.size();
  std::unordered_map<uint64_t, std::vector<uint32_t>> buckets;
  std::vector<uint32_t> remap(mesh.positions.size());
  std::vector<Vec3f> kept;
  std::vector<Vec3f> keptNormals;
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    const Vec3f& p = mesh.positions[i];
    uint32_t bits[3];
    std::memcpy(bits, &p.x, 12);
    uint64_t key = (uint64_t(bits[0]) * 73856093ull) ^ (uint64_t(bits[1]) * 19349663ull) ^ (uint64_t(bits[2]) * 83492791ull);
    auto& b = buckets[key];
    uint32_t found = UINT32_MAX;
    for (uint32_t j : b)
      if (kept[j] == p) found = j;
    if (found == UINT32_MAX) {
      found = uint32_t(kept.size());
      kept.push_back(p);
      if (normals) keptNormals.push_back(mesh.normals[i]);
      b.push_back(found);
    } else {
      stats.weldedVertices++;
    }
    remap[i] = found;
  }
  mesh.positions.swap(kept);
  if (normals) mesh.normals.swap(keptNormals);
  std::vector<uint32_t> idx;
  std::vector<int32_t> mat;
  const bool mats = mesh.triangleMaterial.size() == mesh.triangleCount();
  for (size_t t = 0; t < mesh.triangleCount(); ++t) {
    uint32_t a = remap[mesh.indices[t * 3]], b = remap[mesh.indices[t * 3 + 1]], c = remap[mesh.indices[t * 3 + 2]];
    if (a == b || b == c || a == c) {
      stats.degenerateRemoved++;
      continue;
    }
    idx.insert(idx.end(), {a, b, c});
    mat.push_back(mats ? mesh.triangleMaterial[t] : 0);
  }
  mesh.indices.swap(idx);
  mesh.triangleMaterial.swap(mat);
}

Vec3 cornerOf(const Mesh& mesh, size_t t, int k) { return Vec3(mesh.positions[mesh.indices[t * 3 + size_t(k)]]); }

bool zeroAreaTriangle(const Mesh& mesh, size_t t) {
  const Vec3 a = cornerOf(mesh, t, 0);
  return glm::length(glm::cross(cornerOf(mesh, t, 1) - a, cornerOf(mesh, t, 2) - a)) == 0.0;
}

/// The zero-area triangles in index order (a parallel scan in fixed chunks, concatenated in order).
std::vector<uint32_t> zeroAreaTriangles(const Mesh& mesh) {
  const size_t nt = mesh.triangleCount();
  const size_t chunk = 1 << 16, nChunks = (nt + chunk - 1) / chunk;
  std::vector<std::vector<uint32_t>> zeroOf(nChunks);
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, nChunks, 1), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t c = r.begin(); c < r.end(); ++c)
      for (size_t t = c * chunk; t < std::min(nt, (c + 1) * chunk); ++t)
        if (zeroAreaTriangle(mesh, t)) zeroOf[c].push_back(uint32_t(t));
  });
  std::vector<uint32_t> zero;
  for (const auto& z : zeroOf) zero.insert(zero.end(), z.begin(), z.end());
  return zero;
}

/// Collapses an edge of each zero-area triangle with distinct corners: the shortest edge that
/// passes the link condition (the vertices adjacent to both ends are exactly the two opposite
/// corners), which keeps a closed 2-manifold closed and 2-manifold. It works on the indexed mesh
/// with vertex-to-triangle lists (the lists of vertices touched by collapses kept aside), so
/// the cost follows the few degenerate triangles, not the mesh. Triangles are only marked dead;
/// dropDeadTriangles() removes them.
class ZeroAreaCollapser {
 public:
  explicit ZeroAreaCollapser(Mesh& mesh) : mesh_(mesh), dead_(mesh.triangleCount(), 0) {
    const size_t nv = mesh.positions.size(), nt = mesh.triangleCount();
    start_.assign(nv + 1, 0);
    list_.resize(3 * nt);
    for (uint32_t v : mesh.indices) start_[v + 1]++;
    for (size_t v = 0; v < nv; ++v) start_[v + 1] += start_[v];
    std::vector<uint32_t> fill(start_.begin(), start_.end() - 1);
    for (size_t t = 0; t < nt; ++t)
      for (int k = 0; k < 3; ++k) list_[fill[mesh.indices[t * 3 + size_t(k)]]++] = uint32_t(t);
  }

  /// Up to four passes over `zero` (and the triangles collapses flattened); returns the number
  /// of triangles collapsed.
  size_t run(std::vector<uint32_t> zero) {
    size_t removed = 0;
    for (int pass = 0; pass < 4 && !zero.empty(); ++pass) {
      size_t collapsed = 0;
      std::vector<uint32_t> again;
      for (uint32_t t : zero) {
        if (dead_[t] || !zeroAreaTriangle(mesh_, t)) continue;
        if (collapseShortestEdge(t)) ++collapsed;
        else again.push_back(t);
      }
      removed += collapsed;
      if (!collapsed) break;
      zero.swap(again);
      for (auto& [v, tris] : changed_)  // collapses may have flattened other triangles
        for (uint32_t t2 : tris)
          if (!dead_[t2] && zeroAreaTriangle(mesh_, t2)) zero.push_back(t2);
      std::sort(zero.begin(), zero.end());
      zero.erase(std::unique(zero.begin(), zero.end()), zero.end());
    }
    return removed;
  }

  const std::vector<uint8_t>& dead() const { return dead_; }

 private:
  std::vector<uint32_t> trisOf(uint32_t v) const {
    auto it = changed_.find(v);
    if (it != changed_.end()) return it->second;
    return std::vector<uint32_t>(list_.begin() + start_[v], list_.begin() + start_[v + 1]);
  }
  std::vector<uint32_t> ring(const std::vector<uint32_t>& tris, uint32_t self) const {
    std::vector<uint32_t> r;
    for (uint32_t t : tris)
      for (int k = 0; k < 3; ++k)
        if (mesh_.indices[t * 3 + size_t(k)] != self) r.push_back(mesh_.indices[t * 3 + size_t(k)]);
    std::sort(r.begin(), r.end());
    r.erase(std::unique(r.begin(), r.end()), r.end());
    return r;
  }
  /// Candidate edges k -> k+1 (collapsing corner k into k+1), shortest first.
  bool collapseShortestEdge(uint32_t t) {
    int order[3] = {0, 1, 2};
    double len[3];
    for (int k = 0; k < 3; ++k) len[k] = glm::length(cornerOf(mesh_, t, (k + 1) % 3) - cornerOf(mesh_, t, k));
    std::stable_sort(order, order + 3, [&](int a, int b) { return len[a] < len[b]; });
    for (int k : order) {
      const uint32_t from = mesh_.indices[t * 3 + size_t(k)], to = mesh_.indices[t * 3 + size_t((k + 1) % 3)];
      if (collapse(from, to)) return true;
    }
    return false;
  }
  /// Collapses `from` into `to` when the link condition holds.
  bool collapse(uint32_t from, uint32_t to) {
    std::vector<uint32_t> tf = trisOf(from), tt = trisOf(to), shared;
    for (uint32_t t : tf)
      if (std::find(tt.begin(), tt.end(), t) != tt.end()) shared.push_back(t);
    if (shared.size() != 2) return false;
    std::vector<uint32_t> opposite;
    for (uint32_t t : shared)
      for (int k = 0; k < 3; ++k) {
        uint32_t v = mesh_.indices[t * 3 + size_t(k)];
        if (v != from && v != to) opposite.push_back(v);
      }
    std::sort(opposite.begin(), opposite.end());
    if (opposite.size() != 2 || opposite[0] == opposite[1]) return false;
    std::vector<uint32_t> rf = ring(tf, from), rt = ring(tt, to), common;
    std::set_intersection(rf.begin(), rf.end(), rt.begin(), rt.end(), std::back_inserter(common));
    if (common != opposite) return false;
    for (uint32_t t : shared) dead_[t] = 1;
    std::vector<uint32_t> merged;
    for (uint32_t t : tt)
      if (!dead_[t]) merged.push_back(t);
    for (uint32_t t : tf) {
      if (dead_[t]) continue;
      for (int k = 0; k < 3; ++k)
        if (mesh_.indices[t * 3 + size_t(k)] == from) mesh_.indices[t * 3 + size_t(k)] = to;
      merged.push_back(t);
    }
    for (uint32_t v : opposite) {
      std::vector<uint32_t> l = trisOf(v);
      l.erase(std::remove_if(l.begin(), l.end(), [&](uint32_t t) { return dead_[t] != 0; }), l.end());
      changed_[v] = std::move(l);
    }
    changed_[to] = std::move(merged);
    changed_[from] = {};
    return true;
  }

  Mesh& mesh_;
  std::vector<uint32_t> start_, list_;                           // vertex -> triangles, as built
  std::unordered_map<uint32_t, std::vector<uint32_t>> changed_;  // lists of vertices touched by collapses
  std::vector<uint8_t> dead_;
};

/// Drops the dead triangles (order kept) and the vertices nothing uses any more (normals: the
/// mesh has one per vertex).
void dropDeadTriangles(Mesh& mesh, const std::vector<uint8_t>& dead, bool normals) {
  const size_t nt = mesh.triangleCount(), nv = mesh.positions.size();
  const bool mats = mesh.triangleMaterial.size() == nt;
  std::vector<uint32_t> remap(nv, kNoVertex);
  std::vector<uint32_t> idx;
  std::vector<int32_t> mat;
  idx.reserve(mesh.indices.size());
  for (size_t t = 0; t < nt; ++t) {
    if (dead[t]) continue;
    for (int k = 0; k < 3; ++k) idx.push_back(mesh.indices[t * 3 + size_t(k)]);
    if (mats) mat.push_back(mesh.triangleMaterial[t]);
  }
  uint32_t next = 0;
  for (uint32_t v : idx)
    if (remap[v] == kNoVertex) remap[v] = 0;
  for (size_t v = 0; v < nv; ++v)
    if (remap[v] != kNoVertex) {
      remap[v] = next;
      mesh.positions[next] = mesh.positions[v];
      if (normals) mesh.normals[next] = mesh.normals[v];
      ++next;
    }
  mesh.positions.resize(next);
  if (normals) mesh.normals.resize(next);
  for (uint32_t& v : idx) v = remap[v];
  mesh.indices.swap(idx);
  if (mats) mesh.triangleMaterial.swap(mat);
}

}  // namespace

void weldAndClean(Mesh& mesh, bool weld, PostStats* statsOut) {
  Stopwatch clock;
  PostStats stats;
  stats.trianglesBefore = mesh.triangleCount();
  const bool normals = mesh.normals.size() == mesh.positions.size();
  if (weld) weldIdenticalPositions(mesh, stats);
  std::vector<uint32_t> zero = zeroAreaTriangles(mesh);
  if (!zero.empty()) {
    ZeroAreaCollapser collapser(mesh);
    stats.degenerateRemoved += collapser.run(std::move(zero));
    dropDeadTriangles(mesh, collapser.dead(), normals);
  }
  sortByMaterial(mesh);
  stats.trianglesAfter = mesh.triangleCount();
  stats.seconds = clock.seconds();
  if (statsOut) *statsOut = stats;
}

namespace {
/// One decimation of `mesh` (OpenMesh Decimater) with the given vertices locked; `original`:
/// per result vertex, its index in the input.
void decimateOnce(Mesh& mesh, const DecimateOptions& opt, const std::vector<uint8_t>& locked,
                  std::vector<uint32_t>& original);
}  // namespace

void decimate(Mesh& mesh, const DecimateOptions& opt, const eval::Program* program, PostStats* statsOut) {
  // Progress in edge collapses (each takes two triangles): with a triangle budget, those it takes
  // to get there; with an error bound only, how many there will be is not known (the bar shows
  // the count and the time).
  ProgressStage progress("decimating", opt.maxTriangles > 0 && mesh.triangleCount() > opt.maxTriangles
                                           ? (mesh.triangleCount() - opt.maxTriangles) / 2
                                           : 0);
  Stopwatch clock;
  if (!(opt.maxError > 0.0) && opt.maxTriangles == 0)
    throwOptionError("decimate", "expected a maximum error or a maximum triangle count (max_triangles)");
  PostStats stats;
  stats.trianglesBefore = mesh.triangleCount();
  // Collapses that would make two triangles intersect are refused (ModIntersectionT), judged
  // when the decimater ranks them; a collapse elsewhere can make a ranking stale, so the result is
  // verified, and if a pair remains the decimation runs again from the input with the vertices
  // around that pair locked. If that still fails, the input is kept (it was intersection-free or
  // not, as it came): decimation never adds a self-intersection.
  const bool inputFree = selfIntersectingPairs(mesh).empty();
  std::vector<uint8_t> locked(mesh.positions.size(), 0);
  Mesh result;
  bool done = false;
  for (int attempt = 0; attempt < 4 && !done; ++attempt) {
    result = mesh;
    std::vector<uint32_t> original;
    decimateOnce(result, opt, locked, original);
    if (!inputFree) {  // nothing to keep: the module still refuses new intersections
      done = true;
      break;
    }
    const std::vector<TrianglePair> pairs = selfIntersectingPairs(result);
    if (pairs.empty()) {
      done = true;
      break;
    }
    // Lock the vertices of the offending triangles and their input neighbours.
    std::vector<uint8_t> mark(mesh.positions.size(), 0);
    for (const TrianglePair& p : pairs)
      for (uint32_t t : {p.a, p.b})
        for (int k = 0; k < 3; ++k) mark[original[result.indices[3 * size_t(t) + size_t(k)]]] = 1;
    for (size_t t = 0; t < mesh.triangleCount(); ++t) {
      const uint32_t* v = &mesh.indices[3 * t];
      if (mark[v[0]] || mark[v[1]] || mark[v[2]]) locked[v[0]] = locked[v[1]] = locked[v[2]] = 1;
    }
    stats.decimationRetries++;
  }
  stats.decimationKeptInput = !done;
  if (done) {
    mesh = std::move(result);
    if (program) {
      attachNormals(mesh, *program);
    } else {
      computeFaceWeightedNormals(mesh);
    }
  }
  sortByMaterial(mesh);
  stats.trianglesAfter = mesh.triangleCount();
  stats.seconds = clock.seconds();
  if (statsOut) *statsOut = stats;
}

namespace {

void decimateOnce(Mesh& mesh, const DecimateOptions& opt, const std::vector<uint8_t>& locked,
                  std::vector<uint32_t>& original) {
  Converted c;
  toOpenMesh(mesh, c);
  if (c.rejected)
    throw Error(ErrorKind::Internal, std::to_string(c.rejected) + " triangles are not 2-manifold; cannot decimate");
  for (auto v : c.om.vertices())
    if (locked[c.om.property(c.original, v)]) c.om.status(v).set_locked(true);
  c.om.update_face_normals();
  // The decimater's topological test made callable by the intersection module (setPeers).
  struct Decimater : OpenMesh::Decimater::DecimaterT<OMesh> {
    explicit Decimater(OMesh& m) : OpenMesh::Decimater::BaseDecimaterT<OMesh>(m), OpenMesh::Decimater::DecimaterT<OMesh>(m) {}
    bool topologicallyLegal(const OpenMesh::Decimater::CollapseInfoT<OMesh>& ci) { return this->is_collapse_legal(ci); }
  };
  Decimater dec(c.om);
  // OpenMesh asks the binary modules in the order they were added and stops at the first that
  // refuses, then the priority module. The intersection module is asked first and asks the
  // priority module and the others itself before its own costly test (setPeers).
  OpenMesh::Decimater::ModQuadricT<OMesh>::Handle quadric;
  OpenMesh::Decimater::ModNormalFlippingT<OMesh>::Handle flip;
  OpenMesh::Decimater::ModHausdorffT<OMesh>::Handle hausdorff;
  ModIntersectionT<OMesh>::Handle intersection;
  // First: it asks the others itself and decides for a whole vertex at once (setPeers).
  dec.add(intersection);
  dec.add(quadric);
  // Quadric error (squared distance to the original planes) as priority; with an error bound
  // it also rejects early the collapses that the Hausdorff check would refuse anyway.
  if (opt.maxError > 0.0) dec.module(quadric).set_max_err(opt.maxError * opt.maxError, false);
  else dec.module(quadric).unset_max_err();
  dec.add(flip);
  dec.module(flip).set_max_normal_deviation(opt.maxNormalDeviationDeg);
  if (opt.maxError > 0.0) {
    dec.add(hausdorff);
    dec.module(hausdorff).set_tolerance(opt.maxError);
  }
  {
    using Module = OpenMesh::Decimater::ModBaseT<OMesh>;
    // The other binary modules, cheap first (the priority module's error bound is checked by
    // the ranking, which asks the priority module before them).
    std::vector<Module*> others = {&dec.module(flip)};
    if (opt.maxError > 0.0) others.push_back(&dec.module(hausdorff));
    if (opt.testChosenEdgeOnly)
      dec.module(intersection).setPeers([&dec](const auto& ci) { return dec.topologicallyLegal(ci); }, others,
                                        &dec.module(quadric));
  }
  dec.initialize();
  // The "decimating" stage counts collapses (a retry from the input counts them again: the bar
  // is clamped at its end).
  struct Collapses final : OpenMesh::Decimater::Observer {
    Collapses() : Observer(1024) {}
    void notify(size_t) override { progressAdvance(1024); }
  } collapses;
  dec.set_observer(&collapses);
  if (opt.maxTriangles > 0) dec.decimate_to_faces(0, opt.maxTriangles);
  else dec.decimate();
  fromOpenMesh(c, mesh, &original);
}

}  // namespace

std::vector<LibraryVersion> libraryVersions() {
  return {{"OpenMesh", std::to_string(OM_GET_VER) + "." + std::to_string(OM_GET_MAJ) + "." + std::to_string(OM_GET_MIN)}};
}

}  // namespace sdfkit::mesh
