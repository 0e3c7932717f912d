// Pass 3 of the contour mesher, mc: the cells' loops themselves, triangulated. Triangles as
// they are, quads along the diagonal closer to the surface, longer loops as a fan around a
// centre vertex projected onto the surface. See contour_passes.h.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/parallel.h"
#include "mesh/cell_topology.h"
#include "mesh/contour_passes.h"

namespace sdfkit::mesh::detail {

namespace {

/// One leaf's output before it is placed: triangles (indices into the mesh), quads still to be
/// split, and the centre vertices of long loops with their cells.
struct LeafPolygons {
  std::vector<std::array<uint32_t, 4>> quads;
  std::vector<Vec3> cp, cg;  // centre positions, gradients
  std::vector<glm::ivec3> cCell;
};

/// The loops of the leaf's cells: triangles into out, quads and centre vertices into P. Centre
/// vertices are numbered after all crossings, leaf by leaf (LeafData::extraBase).
void triangulateLoops(const Context& ctx, size_t li, const std::vector<Vec3f>& pos, const Totals& totals, const float* B,
                      LeafPolygons& P, std::vector<uint32_t>& out) {
  const LeafData& L = ctx.leaves[li];
  const Neighbourhood& N = ctx.nbrs[li];
  float v[8];
  CellLoops scratch;
  for (uint16_t cell : L.cells) {
    int x, y, z;
    unpackCell(cell, x, y, z);
    cellCorners(B, x, y, z, v);
    const CellLoops& cl = cellLoops(v, scratch);
    uint32_t cid[12];
    cellCrossings(ctx.leaves, N, cl.next, x, y, z, cid);
    for (int i = 0; i < cl.count; ++i) {
      uint32_t ids[12];
      int n = cl.len(i);
      bool ok = true;
      for (int k = 0; k < n; ++k) {
        ids[k] = cid[cl.edges[cl.start[i] + k]];
        ok = ok && ids[k] != kNone;
      }
      if (!ok) continue;
      if (n == 3) {
        out.insert(out.end(), {ids[0], ids[1], ids[2]});
      } else if (n == 4) {
        P.quads.push_back({ids[0], ids[1], ids[2], ids[3]});
      } else {
        uint32_t c = totals.crossings + L.extraBase + uint32_t(P.cp.size());
        Vec3 centre(0.0);
        for (int k = 0; k < n; ++k) centre += Vec3(pos[ids[k]]);
        P.cp.push_back(centre / double(n));
        P.cCell.push_back(L.origin + glm::ivec3(x, y, z));
        for (int k = 0; k < n; ++k) out.insert(out.end(), {c, ids[k], ids[(k + 1) % n]});
      }
    }
  }
}

/// Where the clip box is the larger term of the clipped field (d, the clipped distances), its
/// gradient replaces the program's.
void clippedGradients(const Context& ctx, const std::vector<Vec3>& cp, const std::vector<float>& d, std::vector<Vec3>& cg) {
  if (!ctx.clip) return;
  for (size_t i = 0; i < cp.size(); ++i)
    if (boxDistance(*ctx.clip, cp[i]) >= d[i]) cg[i] = boxGradient(*ctx.clip, cp[i]);
}

/// Centre vertices of long loops: Newton steps onto the surface, kept inside their cell; their
/// normals from the final gradient.
void projectCentres(const Context& ctx, size_t li, Scratch& t, LeafPolygons& P) {
  std::vector<Vec3>& cp = P.cp;
  std::vector<Vec3>& cg = P.cg;
  const double h = ctx.h;
  cg.assign(cp.size(), Vec3(0.0));
  if (!ctx.program || cp.empty()) return;
  const eval::Program& prog = ctx.progFor(li);
  for (int it = 0; it < 2; ++it) {
    t.active.resize(cp.size());
    for (size_t i = 0; i < cp.size(); ++i) t.active[i] = uint32_t(i);
    ctx.evalActive(li, t, cp);
    prog.gradients(cp.data(), cp.size(), cg.data(), *t.ws);
    clippedGradients(ctx, cp, t.d, cg);
    for (size_t i = 0; i < cp.size(); ++i) {
      double g2 = glm::dot(cg[i], cg[i]);
      if (g2 > 1e-12) cp[i] -= double(t.d[i]) * cg[i] / g2;
      const glm::ivec3& o = P.cCell[i];
      cp[i] = glm::clamp(cp[i], Vec3(o.x, o.y, o.z) * h, Vec3(o.x + 1, o.y + 1, o.z + 1) * h);
    }
  }
  prog.gradients(cp.data(), cp.size(), cg.data(), *t.ws);
  if (ctx.clip) {
    ctx.evalActive(li, t, cp);
    clippedGradients(ctx, cp, t.d, cg);
  }
}

}  // namespace

void marchingCubes(const Context& ctx, Crossings&& xs, const Totals& totals, Mesh& mesh, std::vector<Vec3f>& fallback) {
  // The crossings are the first vertices (computeCrossings() reserved room for the centres).
  mesh.positions = std::move(xs.pos);
  mesh.normals = std::move(xs.nrm);
  mesh.positions.resize(size_t(totals.crossings) + totals.extra);
  mesh.normals.resize(size_t(totals.crossings) + totals.extra);
  fallback.resize(mesh.positions.size());
  std::copy(mesh.positions.begin(), mesh.positions.begin() + totals.crossings, fallback.begin());
  // Threads read the crossings' entries and write their own leaf's centres: no reallocation.
  const std::vector<Vec3f>& pos = mesh.positions;
  std::vector<std::vector<uint32_t>> tris(ctx.leaves.size());
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, ctx.leaves.size(), 4), [&](const tbb::blocked_range<size_t>& r) {
    Scratch& t = ctx.local();
    float B[kB * kB * kB];
    LeafPolygons P;
    for (size_t li = r.begin(); li < r.end(); ++li) {
      const LeafData& L = ctx.leaves[li];
      if (L.cells.empty()) continue;
      fillBlock(ctx.leaves, ctx.nbrs[li], B);
      auto& out = tris[li];
      P.quads.clear(), P.cp.clear(), P.cCell.clear();
      triangulateLoops(ctx, li, pos, totals, B, P, out);
      for (size_t i = 0; i < P.cp.size(); ++i) fallback[totals.crossings + L.extraBase + i] = Vec3f(P.cp[i]);
      projectCentres(ctx, li, t, P);
      for (size_t i = 0; i < P.cp.size(); ++i) {
        const size_t c = totals.crossings + L.extraBase + i;
        mesh.positions[c] = Vec3f(P.cp[i]);
        double l = glm::length(P.cg[i]);
        mesh.normals[c] = l > 1e-12 ? Vec3f(P.cg[i] / l) : Vec3f(0, 1, 0);
      }
      // Quads: the diagonal whose midpoint lies closer to the surface (shorter without an SDF).
      const size_t at = out.size();
      out.resize(at + 6 * P.quads.size());
      splitQuads(P.quads, pos, ctx.program ? &ctx.progFor(li) : nullptr, t.ws ? &*t.ws : nullptr, out.data() + at, ctx.clip);
    }
  });
  size_t total = 0;
  for (auto& t : tris) total += t.size();
  mesh.indices.reserve(total);
  for (auto& t : tris) mesh.indices.insert(mesh.indices.end(), t.begin(), t.end());
}

}  // namespace sdfkit::mesh::detail
