// Pass 3 of the contour mesher, dc: the dual of the cells' loops. One vertex per (sub)loop,
// placed by the QEF of its crossings' Hermite data, and one polygon per crossing joining the
// vertices of its four cells. See contour_passes.h.
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <unordered_map>

#include "core/parallel.h"
#include "mesh/cell_topology.h"
#include "mesh/contour_passes.h"
#include "mesh/qef.h"

namespace sdfkit::mesh::detail {

namespace {

// ---------------------------------------------------------------------------------------
// Vertices.

/// One leaf's vertices, in numbering order (from LeafData::loopBase): QEF point, normal (the
/// loop's average Hermite normal) and the box the projection onto the surface stays in.
struct LeafVertices {
  std::vector<Vec3> vp, vn, vlo, vhi, vm;  // vm: the mass point (the repair's fallback)
  std::vector<uint8_t> feature;             // 0 smooth, 1 crease (QEF rank 2), 2 corner (rank 3)
  void clear() { vp.clear(), vn.clear(), vlo.clear(), vhi.clear(), vm.clear(), feature.clear(); }
};

inline bool insideBox(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  return p.x >= lo.x && p.y >= lo.y && p.z >= lo.z && p.x <= hi.x && p.y <= hi.y && p.z <= hi.z;
}

/// Whether a QEF point q of rank rk may be the vertex of the cell [lo, hi]: inside it, or a corner
/// (rank 3) poking up to half a voxel into a neighbouring cell that has no surface of its own
/// (the tip misses every edge of that cell): it is followed there.
bool acceptable(const Context& ctx, const LeafData& L, const Neighbourhood& N, const Vec3& lo, const Vec3& hi, const Vec3& q,
                int rk) {
  const double h = ctx.h;
  if (insideBox(q, lo, hi)) return true;
  if (rk < 3 || !insideBox(q, lo - Vec3(0.5 * h), hi + Vec3(0.5 * h))) return false;
  const int cx = int(std::floor(q.x / h)) - L.origin.x, cy = int(std::floor(q.y / h)) - L.origin.y,
            cz = int(std::floor(q.z / h)) - L.origin.z;
  float nv[8];
  for (int cc = 0; cc < 8; ++cc) nv[cc] = valueAt(ctx.leaves, N, cx + (cc & 1), cy + ((cc >> 1) & 1), cz + ((cc >> 2) & 1));
  return !mixedCell(nv);
}

/// The QEF over the Hermite data of the edges around the cell at local (x, y, z) (its 4x4x4
/// neighbourhood of edges), for features that cross the cell while its own edges see only part
/// of them.
Vec3 surroundingQef(const Context& ctx, const Neighbourhood& N, const Crossings& xs, Scratch& t, int x, int y, int z, int* rank) {
  std::vector<Vec3>& NP = t.nbrP;
  std::vector<Vec3>& NN = t.nbrN;
  NP.clear(), NN.clear();
  for (int dx = -1; dx <= 2; ++dx)
    for (int dy = -1; dy <= 2; ++dy)
      for (int dz = -1; dz <= 2; ++dz)
        for (int ax = 0; ax < 3; ++ax) {
          uint32_t id = crossingAt(ctx.leaves, N, x + dx, y + dy, z + dz, ax);
          if (id == kNone) continue;
          NP.push_back(Vec3(xs.pos[id]));
          NN.push_back(Vec3(xs.nrm[id]));
        }
  return solveQefUnclamped(NP.data(), NN.data(), int(NP.size()), ctx.opt->qefTruncation, rank);
}

/// One cell's sub-loops and the quad corners they give its crossings.
struct CellDual {
  int x, y, z;
  const CellLoops* cl;
  SubLoop subs[12];
  int ns;
  uint32_t ids[12];             // crossing ids of the cell's edges
  int32_t loopOnFace[12][6];    // the sub-loop holding the segment at crossing e on face f
  Vec3 lo, hi;                  // the cell's box
};

/// The vertex of sub-loop s of the cell (appended to V); records the faces of its segments in
/// C.loopOnFace.
void placeVertex(const Context& ctx, size_t li, const Crossings& xs, Scratch& t, CellDual& C, int s, LeafVertices& V) {
  const LeafData& L = ctx.leaves[li];
  const Neighbourhood& N = ctx.nbrs[li];
  const SubLoop& S = C.subs[s];
  Vec3 P[12], Nm[12];  // loop Hermite data
  Vec3 navg(0.0), mass(0.0);
  int k = 0;
  for (int i = 0; i < S.n; ++i) {
    int e = S.edges[i];
    if (C.ids[e] != kNone) {
      P[k] = Vec3(xs.pos[C.ids[e]]);
      Nm[k] = Vec3(xs.nrm[C.ids[e]]);
      navg += Nm[k];
      mass += P[k];
      ++k;
    }
    if (!S.chordAfter[i]) {  // real segment e -> next[e] on face segFace[e]
      int f = C.cl->segFace[e];
      C.loopOnFace[e][f] = s;
      C.loopOnFace[S.edges[(i + 1) % S.n]][f] = s;
    }
  }
  const Vec3 lo = C.lo, hi = C.hi;
  int rank = 0;
  Vec3 pos = k ? solveQefUnclamped(P, Nm, k, ctx.opt->qefTruncation, &rank) : 0.5 * (lo + hi);
  bool ok = acceptable(ctx, L, N, lo, hi, pos, rank);
  if (rank == 2 || !ok) {  // (rank 3 cannot be improved on)
    // Solve again with the Hermite data of the surrounding edges and keep that solution when
    // it has a higher rank and an acceptable position.
    int nrank = 0;
    Vec3 npos = surroundingQef(ctx, N, xs, t, C.x, C.y, C.z, &nrank);
    if (nrank > rank && acceptable(ctx, L, N, lo, hi, npos, nrank)) pos = npos, rank = nrank, ok = true;
  }
  if (!ok) pos = glm::clamp(pos, lo, hi);
  double l = glm::length(navg);
  V.vp.push_back(pos);
  V.vm.push_back(k ? mass / double(k) : 0.5 * (lo + hi));
  V.feature.push_back(uint8_t(rank >= 3 ? 2 : rank == 2 ? 1 : 0));
  V.vn.push_back(l > 1e-12 ? navg / l : Vec3(0, 1, 0));
  // The projection stays in the cell, or in the box spanned by the cell and the QEF point for
  // the corners that were allowed to poke into an empty neighbour cell.
  V.vlo.push_back(glm::min(lo, pos));
  V.vhi.push_back(glm::max(hi, pos));
}

/// Quad corners of the cell's crossings: the cell is corner `pos` of the quad around each of
/// its crossings; the vertex there is the sub-loop holding both of the crossing's segments on
/// the cell's faces, or two vertices (kSplit) when a chord separates them.
void linkQuadCorners(const CellDual& C, uint32_t firstId, size_t li, DualTopology& topo) {
  const CubeTables& T = cube();
  for (int e = 0; e < 12; ++e) {
    if (C.ids[e] == kNone) continue;
    int a = T.edgeAxis[e], b = (a + 1) % 3, c = (a + 2) % 3;
    int db = T.edgeOffset[e][b], dcc = T.edgeOffset[e][c];
    static const uint8_t posOf[2][2] = {{0, 3}, {1, 2}};  // [db][dc]
    uint8_t pos = posOf[db][dcc];
    int fb = 2 * b + db, fc = 2 * c + dcc;
    int32_t lb = C.loopOnFace[e][fb], lc = C.loopOnFace[e][fc];
    if (lb < 0 || lc < 0) continue;
    if (lb == lc) topo.slots[size_t(C.ids[e]) * 4 + pos] = firstId + uint32_t(lb);
    else {
      topo.slots[size_t(C.ids[e]) * 4 + pos] = kSplit;
      topo.splits[li].push_back({C.ids[e], pos, firstId + uint32_t(lb), firstId + uint32_t(lc)});
    }
  }
}

/// Every vertex is pulled onto the surface along its average Hermite normal by two Newton steps
/// (a no-op for QEF points already on a crease or corner; it fixes smooth but strongly curved
/// cells whose tangent planes look like a feature).
void projectVertices(const Context& ctx, size_t li, Scratch& t, LeafVertices& V) {
  if (!ctx.program) return;
  t.active.resize(V.vp.size());
  for (size_t i = 0; i < V.vp.size(); ++i) t.active[i] = uint32_t(i);
  for (int it = 0; it < 2 && !t.active.empty(); ++it) {
    ctx.evalActive(li, t, V.vp);
    size_t keep = 0;
    for (size_t j = 0; j < t.active.size(); ++j) {
      const uint32_t i = t.active[j];
      if (std::abs(t.d[j]) < ctx.tolerance) continue;  // on the surface already
      V.vp[i] = glm::clamp(V.vp[i] - double(t.d[j]) * V.vn[i], V.vlo[i], V.vhi[i]);
      t.active[keep++] = i;
    }
    t.active.resize(keep);
  }
}

/// The vertices of one leaf's cells and their quad corners.
void leafVertices(const Context& ctx, size_t li, const Crossings& xs, Scratch& t, const float* B, LeafVertices& V,
                  DualTopology& topo) {
  const LeafData& L = ctx.leaves[li];
  const Neighbourhood& N = ctx.nbrs[li];
  float v[8];
  CellLoops scratch;
  CellDual C;
  for (uint16_t cell : L.cells) {
    unpackCell(cell, C.x, C.y, C.z);
    cellCorners(B, C.x, C.y, C.z, v);
    const CellLoops& cl = cellLoops(v, scratch);
    C.cl = &cl;
    const glm::ivec3 o = L.origin + glm::ivec3(C.x, C.y, C.z);
    bool split[3] = {false, false, false};
    if (cl.ambiguous) splitFaces(cl, B, C.x, C.y, C.z, split);  // only ambiguous faces can be doubled
    C.ns = buildSubLoops(cl, split, C.subs);
    cellCrossings(ctx.leaves, N, cl.next, C.x, C.y, C.z, C.ids);
    for (auto& row : C.loopOnFace)
      for (int32_t& q : row) q = -1;
    C.lo = Vec3(o.x, o.y, o.z) * ctx.h, C.hi = C.lo + Vec3(ctx.h);
    const uint32_t firstId = L.loopBase + uint32_t(V.vp.size());
    for (int s = 0; s < C.ns; ++s) placeVertex(ctx, li, xs, t, C, s, V);
    linkQuadCorners(C, firstId, li, topo);
  }
}

// ---------------------------------------------------------------------------------------
// Polygons. Written straight into the mesh grouped by material (stable: leaf order, then
// crossing order), so sortByMaterial() has nothing to do: a first pass counts each leaf's
// triangles per material, a second writes them at their offsets.

/// A leaf's triangles of one material.
struct Run {
  int32_t material;
  uint32_t count;  // triangles
  size_t at;       // first triangle in the mesh
};

struct PolygonPlan {
  std::vector<std::vector<Run>> runs;  // per leaf, by material
  std::vector<std::vector<std::pair<uint32_t, std::vector<uint32_t>>>> polys;  // per leaf: fans (k > 4 corners)
  std::vector<uint32_t> fanBase;  // per leaf: the first fan centre vertex
  std::vector<uint64_t> unresolved;
};

/// The quad around crossing g: whether a corner is missing (kNone) or split (kSplit).
inline void slotState(const std::vector<uint32_t>& slots, uint32_t g, bool& missing, bool& anySplit) {
  const uint32_t* sl = &slots[size_t(g) * 4];
  missing = anySplit = false;
  for (int k = 0; k < 4; ++k) {
    missing = missing || sl[k] == kNone;
    anySplit = anySplit || sl[k] == kSplit;
  }
}
inline int32_t quadMaterial(const Crossings& xs, uint32_t g) { return xs.materials ? xs.mat[g] : kDefaultMaterial; }

/// First pass: per leaf, the triangle count of each material, and the polygons next to split
/// loops (rings of five or more corners, oriented like the quads).
void planPolygons(const Context& ctx, const Crossings& xs, const std::vector<uint32_t>& slots,
                  const std::unordered_map<uint64_t, std::pair<uint32_t, uint32_t>>& splitMap, PolygonPlan& plan) {
  const size_t nl = ctx.leaves.size();
  plan.runs.resize(nl), plan.polys.resize(nl), plan.unresolved.assign(nl, 0);
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, nl, 4), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t li = r.begin(); li < r.end(); ++li) {
      const LeafData& L = ctx.leaves[li];
      std::vector<Run>& runs = plan.runs[li];
      auto add = [&](int32_t m, uint32_t n) {
        auto it = std::find_if(runs.begin(), runs.end(), [&](const Run& x) { return x.material == m; });
        if (it == runs.end()) runs.push_back({m, n, 0});
        else it->count += n;
      };
      for (uint32_t g = L.crossingBase; g < L.crossingBase + L.crossingCount; ++g) {
        bool missing, anySplit;
        slotState(slots, g, missing, anySplit);
        if (missing) {
          plan.unresolved[li]++;
          continue;
        }
        if (!anySplit) {
          add(quadMaterial(xs, g), 2);
          continue;
        }
        const uint32_t* sl = &slots[size_t(g) * 4];
        std::vector<uint32_t> ring;
        for (int k = 0; k < 4; ++k) {
          if (sl[k] != kSplit) {
            ring.push_back(sl[k]);
            continue;
          }
          auto [idB, idC] = splitMap.at(uint64_t(g) * 4 + uint64_t(k));
          if (k % 2 == 0) ring.insert(ring.end(), {idC, idB});
          else ring.insert(ring.end(), {idB, idC});
        }
        if (xs.minInside[g] == 0) std::reverse(ring.begin(), ring.end());
        add(quadMaterial(xs, g), uint32_t(ring.size()));
        plan.polys[li].emplace_back(g, std::move(ring));
      }
      std::sort(runs.begin(), runs.end(), [](const Run& a, const Run& b) { return a.material < b.material; });
    }
  });
}

/// Between the passes: fan centres (polygons next to split loops; rare) become new vertices at
/// their crossing, and every run gets its offset (materials in order, leaves in order within
/// one). Returns the number of triangles.
size_t layoutPolygons(const Crossings& xs, PolygonPlan& plan, Mesh& mesh, ContourStats& stats) {
  const size_t nl = plan.runs.size();
  plan.fanBase.assign(nl, 0);
  for (size_t li = 0; li < nl; ++li) {
    stats.unresolvedEdges += plan.unresolved[li];
    plan.fanBase[li] = uint32_t(mesh.positions.size());
    for (auto& pr : plan.polys[li]) {
      mesh.positions.push_back(xs.pos[pr.first]);
      mesh.normals.push_back(xs.nrm[pr.first]);
    }
  }
  std::map<int32_t, size_t> cursor;  // material -> next triangle
  for (const auto& rl : plan.runs)
    for (const Run& run : rl) cursor[run.material] += run.count;
  size_t total = 0;
  for (auto& [m, c] : cursor) {
    const size_t n = c;
    c = total;
    total += n;
  }
  for (auto& rl : plan.runs)
    for (Run& run : rl) {
      run.at = cursor[run.material];
      cursor[run.material] += run.count;
    }
  return total;
}

/// Per-thread buffers of the second pass.
struct PolygonScratch {
  std::optional<eval::Workspace> ws;
  std::vector<std::array<uint32_t, 4>> quads;
  std::vector<int32_t> quadMat;
  std::vector<uint32_t> tri;
  std::vector<size_t> at;  // per run: next triangle
};

/// Second pass for one leaf: its quads split into triangles, and its fans, written at their runs'
/// offsets. Quads and fans interleave in crossing order within a material, as the mesher met them.
void writeLeafPolygons(const Context& ctx, const Crossings& xs, const std::vector<uint32_t>& slots, const PolygonPlan& plan,
                       size_t li, PolygonScratch& s, Mesh& mesh) {
  const LeafData& L = ctx.leaves[li];
  const std::vector<Run>& runs = plan.runs[li];
  const auto& polys = plan.polys[li];
  s.quads.clear(), s.quadMat.clear();
  for (uint32_t g = L.crossingBase; g < L.crossingBase + L.crossingCount; ++g) {
    bool missing, anySplit;
    slotState(slots, g, missing, anySplit);
    if (missing || anySplit) continue;
    const uint32_t* sl = &slots[size_t(g) * 4];
    if (xs.minInside[g] != 0) s.quads.push_back({sl[0], sl[1], sl[2], sl[3]});  // normal along +axis
    else s.quads.push_back({sl[3], sl[2], sl[1], sl[0]});
    s.quadMat.push_back(quadMaterial(xs, g));
  }
  s.tri.resize(6 * s.quads.size());
  splitQuads(s.quads, mesh.positions, ctx.program ? &ctx.progFor(li) : nullptr, s.ws ? &*s.ws : nullptr, s.tri.data(), ctx.clip);
  s.at.clear();
  for (const Run& run : runs) s.at.push_back(run.at);
  auto emit = [&](int32_t m, const uint32_t* t3) {
    size_t k = 0;
    while (runs[k].material != m) ++k;
    std::copy(t3, t3 + 3, mesh.indices.begin() + std::ptrdiff_t(3 * s.at[k]));
    mesh.triangleMaterial[s.at[k]] = m;
    ++s.at[k];
  };
  size_t qi = 0, pi = 0;
  for (uint32_t g = L.crossingBase; g < L.crossingBase + L.crossingCount; ++g) {
    if (pi < polys.size() && polys[pi].first == g) {
      const auto& ring = polys[pi].second;
      const uint32_t c = plan.fanBase[li] + uint32_t(pi);
      for (size_t k = 0; k < ring.size(); ++k) {
        const uint32_t t3[3] = {c, ring[k], ring[(k + 1) % ring.size()]};
        emit(quadMaterial(xs, g), t3);
      }
      ++pi;
      continue;
    }
    bool missing, anySplit;
    slotState(slots, g, missing, anySplit);
    if (missing || anySplit) continue;
    emit(s.quadMat[qi], &s.tri[6 * qi]);
    emit(s.quadMat[qi], &s.tri[6 * qi + 3]);
    ++qi;
  }
}

}  // namespace

DualTopology placeDualVertices(const Context& ctx, const Crossings& xs, const Totals& totals, Mesh& mesh) {
  DualTopology topo;
  topo.slots.assign(size_t(totals.crossings) * 4, kNone);
  topo.splits.resize(ctx.leaves.size());
  mesh.positions.resize(totals.loops);
  mesh.normals.resize(totals.loops);
  topo.fallback.resize(totals.loops);
  topo.feature.resize(totals.loops);
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, ctx.leaves.size(), 4), [&](const tbb::blocked_range<size_t>& r) {
    Scratch& t = ctx.local();
    float B[kB * kB * kB];
    LeafVertices V;
    for (size_t li = r.begin(); li < r.end(); ++li) {
      const LeafData& L = ctx.leaves[li];
      if (L.cells.empty()) continue;
      fillBlock(ctx.leaves, ctx.nbrs[li], B);
      V.clear();
      leafVertices(ctx, li, xs, t, B, V, topo);
      projectVertices(ctx, li, t, V);
      for (size_t i = 0; i < V.vp.size(); ++i) {
        mesh.positions[L.loopBase + i] = Vec3f(V.vp[i]);
        mesh.normals[L.loopBase + i] = Vec3f(V.vn[i]);
        topo.fallback[L.loopBase + i] = Vec3f(V.vm[i]);
        topo.feature[L.loopBase + i] = V.feature[i];
      }
    }
  });
  return topo;
}

void writeDualPolygons(const Context& ctx, const Crossings& xs, DualTopology&& topo, Mesh& mesh, ContourStats& stats) {
  std::unordered_map<uint64_t, std::pair<uint32_t, uint32_t>> splitMap;  // (crossing, pos) -> (idB, idC)
  for (auto& v : topo.splits)
    for (const DualTopology::Split& s : v) splitMap[uint64_t(s.crossing) * 4 + s.pos] = {s.idB, s.idC};
  PolygonPlan plan;
  planPolygons(ctx, xs, topo.slots, splitMap, plan);
  const size_t total = layoutPolygons(xs, plan, mesh, stats);
  mesh.indices.resize(3 * total);
  mesh.triangleMaterial.resize(total);
  tbb::enumerable_thread_specific<PolygonScratch> scratch;
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, ctx.leaves.size(), 4), [&](const tbb::blocked_range<size_t>& r) {
    PolygonScratch& s = scratch.local();
    if (ctx.program && !s.ws) s.ws.emplace(ctx.program->workspace());
    for (size_t li = r.begin(); li < r.end(); ++li)
      if (!plan.runs[li].empty()) writeLeafPolygons(ctx, xs, topo.slots, plan, li, s, mesh);
  });
}

}  // namespace sdfkit::mesh::detail
