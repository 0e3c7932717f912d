// Cone pre-pass of the SDF tile tracer (docs/rendering.md, "Cone pre-pass"): the rays of a tile
// are grouped into cones, each cone is sphere-traced along its axis with the distance shrunk by
// the cone's width, and every ray starts where its cone stopped. A cone that stops is split in
// two halves that go on from there, down to cones of at most kMinRays rays.
//
// The certificate. A cone has an axis origin o and unit axis direction u (the centres of its
// rays' origin and direction boxes), rho = max |o_i - o| and theta = max |d_i - u| over its rays.
// For s >= 0 the point of ray i at distance s, o_i + s d_i, is within rho + s theta + |s - t| of
// the axis point a(t) = o + t u (t >= 0). When the field's bound at a(t) is R = f / L, every point
// of every ray with s in [t, t + delta] therefore has f / L >= R - rho - s theta - (s - t), and with
//   delta = (R - rho - t (theta + e) - m) / (1 + theta + e),
// (e = epsilon * footprint, m = the threshold's floor) that stays at or above e s + m >= the hit
// threshold max(e s, m) on the whole interval: no point of it can be a hit of any marcher. The
// accepted intervals chain from the cone's start, so each ray's [tMin, start] holds no hit.
#include <algorithm>
#include <cmath>
#include <memory>

#include "render/detail.h"

namespace sdfkit::render::detail {
namespace {

constexpr size_t kMinRays = 4;   // cones of at most this many rays are not split
constexpr int kMaxConeSteps = 24;
constexpr double kStop = 0.5;    // a cone stops when its step falls under kStop * its width

struct Cone {
  uint32_t begin = 0, end = 0;  // its rays: order[begin, end)
  Vec3 o{0.0}, w{0.0, 0.0, -1.0};  // the axis: origin and unit direction (u in the comment above)
  double rho = 0.0, theta = 0.0, t = 0.0, tEnd = 0.0;
  double r = std::numeric_limits<double>::quiet_NaN();  // f / L at the axis point at t (NaN: not known)
  Vec3 spreadO{0.0}, spreadD{0.0};  // extents of the rays' origins and directions
  int steps = 0;
  bool done = false;
};

struct Scratch {
  std::vector<uint32_t> order, live;
  std::vector<Cone> level, next, finished;
  std::vector<double> xs, ys, zs, ds;
  std::vector<std::pair<double, uint32_t>> keys;
};

/// Fills a cone's axis (the centres of the boxes of its rays' origins and directions: they do not
/// depend on the order of the rays, which std::nth_element leaves unspecified) and its spreads
/// (the largest distances of the rays' origins and directions from them, also order-free), and
/// the extents of the boxes (the split axis); starts it at max(t, its rays' first tMin).
void shape(Cone& c, const std::vector<Ray>& rays, const std::vector<uint32_t>& order, double t) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  Vec3 olo(inf), ohi(-inf), dlo(inf), dhi(-inf);
  double t0 = inf, t1 = -inf;
  for (uint32_t k = c.begin; k < c.end; ++k) {
    const Ray& r = rays[order[k]];
    olo = glm::min(olo, r.origin), ohi = glm::max(ohi, r.origin);
    dlo = glm::min(dlo, r.direction), dhi = glm::max(dhi, r.direction);
    t0 = std::min(t0, r.tMin);
    t1 = std::max(t1, r.tMax);
  }
  c.o = 0.5 * (olo + ohi);
  const Vec3 dc = 0.5 * (dlo + dhi);
  const double lw = glm::length(dc);
  c.w = lw > 0 ? dc / lw : rays[order[c.begin]].direction;
  c.spreadO = ohi - olo, c.spreadD = dhi - dlo;
  double rho2 = 0.0, theta2 = 0.0;
  for (uint32_t k = c.begin; k < c.end; ++k) {
    const Ray& r = rays[order[k]];
    const Vec3 a = r.origin - c.o, b = r.direction - c.w;
    rho2 = std::max(rho2, glm::dot(a, a));
    theta2 = std::max(theta2, glm::dot(b, b));
  }
  // Rounding: the spreads grow by a relative 1e-12, and rho also by 1e-13 of the axis point's
  // magnitude at the cone's far end (a(t) is computed in floating point: a relative error of a
  // few 1e-16 of |o| + t), far above the rounding and far below any cone's width.
  const double scale = glm::length(c.o) + (std::isfinite(t1) ? t1 : 0.0);
  c.rho = std::sqrt(rho2) * (1.0 + 1e-12) + 1e-13 * scale + 1e-300;
  c.theta = std::sqrt(theta2) * (1.0 + 1e-12) + 1e-15;
  c.t = std::max(t, t0);
  c.tEnd = t1;
  c.r = std::numeric_limits<double>::quiet_NaN();
  c.steps = 0;
  c.done = !(c.t < c.tEnd);
}

}  // namespace

void coneStarts(const std::vector<Ray>& rays, const MarchOptions& mo, double invL, const FieldFn& field,
                std::vector<double>& start, uint64_t* evaluations) {
  const size_t n = rays.size();
  start.resize(n);
  // Scratch kept per thread: the tracer is made per tile, and freeing these per tile made the
  // heap shrink and grow again (brk and its TLB flushes were 4 % of a render). The field may run
  // parallel work (a mesh node's distances) during which this thread can pick up another tile's
  // pre-pass: a nested call takes scratch of its own.
  thread_local Scratch perThread;
  thread_local bool busy = false;
  std::unique_ptr<Scratch> nested;
  if (busy) nested = std::make_unique<Scratch>();
  Scratch& scratch = nested ? *nested : perThread;
  struct Release {
    bool& flag;
    bool before;
    ~Release() { flag = before; }
  } release{busy, busy};
  busy = true;
  std::vector<uint32_t>& order = scratch.order;
  order.clear();
  auto finite = [](const Vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); };
  double footprint = 0.0;  // the largest of the cones' rays: the hit threshold grows no faster
  for (size_t i = 0; i < n; ++i) {
    const Ray& r = rays[i];
    start[i] = r.tMin;
    // the certificate needs s >= 0 and finite rays; others are left as they are
    if (r.tMin <= r.tMax && r.tMin >= 0 && std::isfinite(r.tMin) && finite(r.origin) && finite(r.direction) &&
        std::isfinite(r.footprint)) {
      order.push_back(uint32_t(i));
      footprint = std::max(footprint, r.footprint);
    }
  }
  if (order.size() < 2) return;
  const double e = mo.epsilon * footprint, m = mo.minEpsilon;

  std::vector<Cone>&level = scratch.level, &next = scratch.next, &finished = scratch.finished;
  level.assign(1, Cone{});
  finished.clear();
  level[0].begin = 0, level[0].end = uint32_t(order.size());
  shape(level[0], rays, order, -std::numeric_limits<double>::infinity());
  std::vector<double>&xs = scratch.xs, &ys = scratch.ys, &zs = scratch.zs, &ds = scratch.ds;
  std::vector<uint32_t>& live = scratch.live;
  std::vector<std::pair<double, uint32_t>>& keys = scratch.keys;
  while (!level.empty()) {
    // march every cone of the level together, one batch per step
    live.clear();
    for (uint32_t k = 0; k < level.size(); ++k)
      if (!level[k].done) live.push_back(k);
    while (!live.empty()) {
      const size_t q = live.size();
      xs.resize(q), ys.resize(q), zs.resize(q), ds.resize(q);
      for (size_t j = 0; j < q; ++j) {
        const Cone& c = level[live[j]];
        const Vec3 a = c.o + c.t * c.w;
        xs[j] = a.x, ys[j] = a.y, zs[j] = a.z;
      }
      field(xs.data(), ys.data(), zs.data(), q, ds.data());
      *evaluations += q;
      size_t keep = 0;
      for (size_t j = 0; j < q; ++j) {
        Cone& c = level[live[j]];
        ++c.steps;
        const double width = c.rho + c.t * (c.theta + e) + m;
        c.r = ds[j] * invL;
        const double delta = (c.r - width) / (1.0 + c.theta + e);
        if (!(delta > kStop * width)) {  // also NaN: stop where it is
          c.done = true;
          continue;
        }
        c.t += delta;
        c.r = std::numeric_limits<double>::quiet_NaN();
        if (c.t >= c.tEnd || c.steps >= kMaxConeSteps) {
          c.done = true;
          continue;
        }
        live[keep++] = live[j];
      }
      live.resize(keep);
    }
    // split every stopped cone of more than kMinRays rays that has not cleared its rays
    next.clear();
    for (Cone& c : level) {
      const uint32_t count = c.end - c.begin;
      if (count <= kMinRays || c.t >= c.tEnd) {
        finished.push_back(c);
        continue;
      }
      // split across the largest spread of the rays' points at the cone's depth, at the median
      // under (key, ray index), a total order: the halves hold the same rays whatever order
      // std::nth_element leaves them in, and shape() does not depend on that order
      const double depth = std::max(c.t, 1.0);
      const Vec3 ext = c.spreadO + depth * c.spreadD;  // the extent of the rays' points at that depth
      const int axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : (ext.y >= ext.z ? 1 : 2);
      keys.clear();
      for (uint32_t k = c.begin; k < c.end; ++k) {
        const Ray& r = rays[order[k]];
        keys.emplace_back(r.origin[axis] + depth * r.direction[axis], order[k]);
      }
      std::nth_element(keys.begin(), keys.begin() + count / 2, keys.end());  // (key, index): a total order
      for (uint32_t k = 0; k < count; ++k) order[c.begin + k] = keys[k].second;
      const uint32_t mid = c.begin + count / 2;
      Cone halves[2];
      halves[0].begin = c.begin, halves[0].end = mid;
      halves[1].begin = mid, halves[1].end = c.end;
      // The halves start where the cone stopped (its certificate holds for their rays), so each
      // ray ends in exactly one final cone, whose t is the farthest of the cones that held it.
      for (Cone& h : halves) {
        shape(h, rays, order, c.t);
        if (!h.done && c.r == c.r && h.t == c.t) {
          // The half's axis point at t is within gap of the cone's, so its bound there is within
          // gap of c.r: a half that could not step at all is final, and every half takes the
          // step that all values in that range allow without evaluating.
          const double gap = glm::length(h.o - c.o) + c.t * glm::length(h.w - c.w);
          const double width = h.rho + h.t * (h.theta + e) + m, den = 1.0 + h.theta + e;
          if (!((c.r + gap - width) / den > kStop * width)) {
            finished.push_back(h);
            continue;
          }
          const double skip = (c.r - gap - width) / den;
          if (skip > 0) h.t += skip;
          if (h.t >= h.tEnd) h.done = true;
        }
        if (h.done) finished.push_back(h);
        else next.push_back(h);
      }
    }
    level.swap(next);
  }
  for (const Cone& c : finished)
    for (uint32_t k = c.begin; k < c.end; ++k) {
      const Ray& r = rays[order[k]];
      double& s = start[order[k]];
      s = std::max(s, c.t);
      // covered up to and with tMax: past it, so that the marcher does not evaluate there
      if (s > r.tMin && s >= r.tMax) s = std::max(s, std::nextafter(r.tMax, std::numeric_limits<double>::infinity()));
    }
}

}  // namespace sdfkit::render::detail
