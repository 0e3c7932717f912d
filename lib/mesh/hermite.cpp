// Pass 2 of the contour mesher: the Hermite data. Every crossing's position, refined on the
// analytic SDF, and its unit normal. See contour_passes.h.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "core/parallel.h"
#include "mesh/contour_passes.h"

namespace sdfkit::mesh::detail {

namespace {

// Programs of at least this many instructions get finite-difference crossing normals (see
// differenceNormals()).
constexpr size_t kDifferenceNormalsFrom = 48;

/// One leaf's crossings while they are refined (index k: the leaf's k-th crossing). Each lies
/// on the edge from p0 along axisOf, at parameter t in [ta, tb] (values fa, fb at the ends).
struct EdgeBatch {
  std::vector<double> ta, fa, tb, fb, dd;
  std::vector<int8_t> side;  // Illinois: which end moved last (-1: a, 1: b)
  std::vector<Vec3> p0, pts, grads;
  std::vector<uint8_t> axisOf;

  double tOf(size_t i) const {
    double den = fb[i] - fa[i];
    double tt = den != 0.0 ? ta[i] - fa[i] * (tb[i] - ta[i]) / den : 0.5 * (ta[i] + tb[i]);
    return std::clamp(tt, ta[i], tb[i]);
  }
  Vec3 along(size_t i, double tt, double h) const {
    Vec3 q = p0[i];
    q[axisOf[i]] += h * tt;
    return q;
  }
  /// The next leaf's gathered crossings after these (groups of leaves, computeCrossings).
  void append(const EdgeBatch& o) {
    auto cat = [](auto& a, const auto& b) { a.insert(a.end(), b.begin(), b.end()); };
    cat(ta, o.ta), cat(fa, o.fa), cat(tb, o.tb), cat(fb, o.fb), cat(side, o.side), cat(p0, o.p0), cat(axisOf, o.axisOf);
  }
};

/// The leaf's crossings in numbering order (leaf_block.h): their edges and end values into the
/// batch, their axes and inside flags into xs.
void gatherEdges(const Context& ctx, size_t li, EdgeBatch& E, Crossings& xs) {
  const LeafData& L = ctx.leaves[li];
  const Neighbourhood& N = ctx.nbrs[li];
  const double h = ctx.h;
  const size_t n = L.crossingCount;
  E.ta.assign(n, 0.0), E.tb.assign(n, 1.0), E.fa.resize(n), E.fb.resize(n), E.side.assign(n, 0);
  E.p0.resize(n), E.axisOf.resize(n);
  uint32_t k = 0;
  auto add = [&](int a, const glm::ivec3& c, float v0, float v1) {
    const uint32_t g = L.crossingBase + k;
    xs.axis[g] = uint8_t(a);
    xs.minInside[g] = v0 < 0.0f ? 1 : 0;
    E.p0[k] = Vec3(c.x, c.y, c.z) * h;
    E.axisOf[k] = uint8_t(a);
    E.fa[k] = v0;
    E.fb[k] = v1;
    ++k;
  };
  for (int row = 0; row < 64; ++row) {
    for (uint32_t bits = L.rowBits[row]; bits; bits &= bits - 1) {
      const int bit = __builtin_ctz(bits), x = row >> 3, y = row & 7, z = bit & 7, a = bit >> 3;
      const int off = localOffset(x, y, z);
      const float v0 = L.values[off];
      const int n1[3] = {x + (a == 0), y + (a == 1), z + (a == 2)};
      const float v1 = n1[a] < 8 ? L.values[off + kStride[a]] : valueAt(ctx.leaves, N, n1[0], n1[1], n1[2]);
      add(a, L.origin + glm::ivec3(x, y, z), v0, v1);
    }
  }
  for (int a = 0; a < 3; ++a)
    for (uint64_t bits = L.lowBits[a]; bits; bits &= bits - 1) {
      const int bit = __builtin_ctzll(bits);
      int u[3];
      u[a] = -1, u[a == 0 ? 1 : 0] = bit >> 3, u[a == 2 ? 1 : 2] = bit & 7;
      const float v0 = valueAt(ctx.leaves, N, u[0], u[1], u[2]);
      const float v1 = L.values[localOffset(u[0] + (a == 0), u[1] + (a == 1), u[2] + (a == 2))];
      add(a, L.origin + glm::ivec3(u[0], u[1], u[2]), v0, v1);
    }
}

/// Illinois regula falsi on the analytic SDF, bracketed by the voxel values; a crossing leaves
/// the batch once |f| < tolerance. Then the final positions into E.pts, kept strictly inside
/// their edge, so that two crossings never share a position (a value of exactly 0 at a voxel
/// would otherwise put several there).
void refineEdges(const Context& ctx, size_t li, Scratch& t, EdgeBatch& E) {
  const size_t n = E.p0.size();
  const double h = ctx.h;
  const int iters = ctx.program ? ctx.opt->refineIterations : 0;
  E.pts.resize(n);
  t.active.resize(n);
  for (size_t i = 0; i < n; ++i) t.active[i] = uint32_t(i);
  for (int it = 0; it < iters && !t.active.empty(); ++it) {
    for (uint32_t i : t.active) E.pts[i] = E.along(i, E.tOf(i), h);
    ctx.evalActive(li, t, E.pts);
    size_t keep = 0;
    for (size_t j = 0; j < t.active.size(); ++j) {
      const uint32_t i = t.active[j];
      const double fx = t.d[j], tt = E.tOf(i);
      if ((fx < 0.0) == (E.fa[i] < 0.0)) {
        E.ta[i] = tt, E.fa[i] = fx;
        if (E.side[i] == -1) E.fb[i] *= 0.5;
        E.side[i] = -1;
      } else {
        E.tb[i] = tt, E.fb[i] = fx;
        if (E.side[i] == 1) E.fa[i] *= 0.5;
        E.side[i] = 1;
      }
      if (std::abs(fx) < ctx.tolerance) E.ta[i] = E.tb[i] = tt;  // converged: the evaluated point is the crossing
      else t.active[keep++] = i;
    }
    t.active.resize(keep);
  }
  for (size_t i = 0; i < n; ++i) E.pts[i] = E.along(i, std::clamp(E.tOf(i), 1e-3, 1.0 - 1e-3), h);
}

/// Long programs: a forward-mode (Dual) evaluation costs about ten float ones, so the normal is
/// a float central difference on a tetrahedral stencil (4 evaluations, step h/20) instead. It is
/// kept only where it has unit length within 2e-3 (a distance field with no kink inside the
/// stencil); elsewhere (creases, blends, bounds) the analytic gradient is used, so features
/// still get the normal of the side they lie on. Materials (xs.materials) come from one more
/// float evaluation at the crossings.
void differenceNormals(const Context& ctx, size_t li, Scratch& t, EdgeBatch& E, Crossings& xs) {
  const LeafData& L = ctx.leaves[li];
  const eval::Program& P = ctx.progFor(li);
  const size_t n = E.pts.size();
  const std::vector<Vec3>& pts = E.pts;
  std::vector<Vec3>& grads = E.grads;
  static const int V[4][3] = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
  const double st = 0.05 * ctx.h;
  t.x.resize(4 * n), t.y.resize(4 * n), t.z.resize(4 * n), t.d.resize(4 * n);
  for (size_t i = 0; i < n; ++i)
    for (int k = 0; k < 4; ++k) {
      t.x[4 * i + size_t(k)] = float(pts[i].x + st * V[k][0]);
      t.y[4 * i + size_t(k)] = float(pts[i].y + st * V[k][1]);
      t.z[4 * i + size_t(k)] = float(pts[i].z + st * V[k][2]);
    }
  P.eval(t.x.data(), t.y.data(), t.z.data(), 4 * n, t.d.data(), *t.ws);
  t.active.clear();
  for (size_t i = 0; i < n; ++i) {
    Vec3 g(0.0);
    for (int k = 0; k < 4; ++k) g += double(t.d[4 * i + size_t(k)]) * Vec3(V[k][0], V[k][1], V[k][2]);
    g /= 4.0 * st;
    grads[i] = g;
    if (!(std::abs(glm::length(g) - 1.0) <= 2e-3)) t.active.push_back(uint32_t(i));
  }
  if (!t.active.empty()) {
    std::vector<Vec3> fp(t.active.size()), fg(t.active.size());
    for (size_t j = 0; j < fp.size(); ++j) fp[j] = pts[t.active[j]];
    P.analyticGradients(fp.data(), fp.size(), nullptr, fg.data(), *t.ws);
    for (size_t j = 0; j < fp.size(); ++j) grads[t.active[j]] = fg[j];
  }
  if (xs.materials) {
    for (size_t i = 0; i < n; ++i) t.x[i] = float(pts[i].x), t.y[i] = float(pts[i].y), t.z[i] = float(pts[i].z);
    P.eval(t.x.data(), t.y.data(), t.z.data(), n, t.d.data(), *t.ws, &xs.mat[L.crossingBase]);
  }
}

/// The clipped field max(f, box): at crossings where the box is the larger term, the box's normal
/// (the clip planes are sharp features like any other). f is evaluated only near the box.
void clipGradients(const Context& ctx, size_t li, Scratch& t, EdgeBatch& E) {
  const size_t n = E.pts.size();
  std::vector<float> b(n);
  t.active.clear();
  for (size_t i = 0; i < n; ++i) {
    b[i] = boxDistance(*ctx.clip, E.pts[i]);
    if (b[i] > -2.0 * ctx.h) t.active.push_back(uint32_t(i));
  }
  if (t.active.empty()) return;
  const size_t m = t.active.size();
  t.x.resize(m), t.y.resize(m), t.z.resize(m), t.d.resize(m);
  for (size_t j = 0; j < m; ++j) {
    const Vec3& q = E.pts[t.active[j]];
    t.x[j] = float(q.x), t.y[j] = float(q.y), t.z[j] = float(q.z);
  }
  ctx.progFor(li).eval(t.x.data(), t.y.data(), t.z.data(), m, t.d.data(), *t.ws);
  for (size_t j = 0; j < m; ++j) {
    const uint32_t i = t.active[j];
    if (b[i] >= t.d[j]) E.grads[i] = boxGradient(*ctx.clip, E.pts[i]);
  }
}

/// Unnormalised gradients at E.pts into E.grads: forward-mode analytic gradients, a difference
/// stencil for long programs, or the grid's gradient without a program.
void crossingGradients(const Context& ctx, size_t li, Scratch& t, EdgeBatch& E, Crossings& xs) {
  const size_t n = E.pts.size();
  E.grads.resize(n);
  if (ctx.program && ctx.progFor(li).code().size() >= kDifferenceNormalsFrom) {
    differenceNormals(ctx, li, t, E, xs);
  } else if (ctx.program) {
    E.dd.resize(n);
    ctx.progFor(li).analyticGradients(E.pts.data(), n, E.dd.data(), E.grads.data(), *t.ws,
                                      xs.materials ? &xs.mat[ctx.leaves[li].crossingBase] : nullptr);
  } else {
    gridGradients(t, E.pts.data(), n, ctx.h, E.grads.data());
  }
  if (ctx.program && ctx.clip) clipGradients(ctx, li, t, E);
}

}  // namespace

Crossings computeCrossings(const Context& ctx, const Totals& totals) {
  const uint32_t numCrossings = totals.crossings;
  Crossings xs;
  // mc appends its centre vertices to these (marchingCubes()).
  const size_t capacity = size_t(numCrossings) + (ctx.dc ? 0 : size_t(totals.extra));
  xs.pos.reserve(capacity), xs.nrm.reserve(capacity);
  xs.pos.resize(numCrossings), xs.nrm.resize(numCrossings);
  xs.axis.resize(numCrossings), xs.minInside.resize(numCrossings);
  // dc takes each quad's material from its crossing (found by the same evaluation as the normal).
  xs.materials = ctx.dc && ctx.program && ctx.opt->materials.size() > 1;
  xs.mat.resize(xs.materials ? numCrossings : 0);
  // Programs with custom functions (sdf/custom.h) refine 64 leaves per batch: a custom function
  // costs per call, and the leaves' crossings are numbered consecutively, so a group's crossings
  // are one range. (One program for all leaves: such programs are not pruned per leaf.)
  const size_t group = ctx.program && ctx.program->hasCustom() ? 64 : 1;
  const size_t groups = (ctx.leaves.size() + group - 1) / group;
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, groups, group > 1 ? 1 : 4), [&](const tbb::blocked_range<size_t>& r) {
    Scratch& t = ctx.local();
    EdgeBatch E, one;
    for (size_t gi = r.begin(); gi < r.end(); ++gi) {
      const size_t li = gi * group, end = std::min(ctx.leaves.size(), li + group);
      const LeafData& L = ctx.leaves[li];
      if (group == 1) {
        if (!L.crossingCount) continue;
        gatherEdges(ctx, li, E, xs);
      } else {
        E = EdgeBatch();
        for (size_t lj = li; lj < end; ++lj) {
          if (!ctx.leaves[lj].crossingCount) continue;
          gatherEdges(ctx, lj, one, xs);
          E.append(one);
        }
        if (E.p0.empty()) continue;
      }
      refineEdges(ctx, li, t, E);
      crossingGradients(ctx, li, t, E, xs);
      for (size_t i = 0; i < E.pts.size(); ++i) {
        uint32_t g = L.crossingBase + uint32_t(i);
        xs.pos[g] = Vec3f(E.pts[i]);
        double len = glm::length(E.grads[i]);
        Vec3 nn = len > 1e-12 ? E.grads[i] / len : Vec3(0.0);
        if (len <= 1e-12) nn[xs.axis[g]] = xs.minInside[g] ? 1.0 : -1.0;
        xs.nrm[g] = Vec3f(nn);
      }
    }
  });
  return xs;
}

}  // namespace sdfkit::mesh::detail
