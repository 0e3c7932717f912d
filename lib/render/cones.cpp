// Cone pre-pass of the SDF tile tracer (docs/rendering.md, "Cone pre-pass"): the rays of a tile
// are grouped into cones, each cone is sphere-traced along its axis with the distance shrunk by
// the cone's width, and every ray starts where its cone stopped. Groups are split in two, finest
// last, while a narrower cone can still get farther.
//
// The certificate. A cone is its rays' mean origin o and unit mean direction w, with
// rho = max |o_i - o| and theta = max |d_i - w| over its rays. A point of ray i at distance s,
// o_i + s d_i, is within rho + s theta + |s - t| of the axis point a(t) = o + t w. When the field's
// bound at a(t) is R = f / L, every point of every ray with s in [t, t + delta] therefore has
// f / L >= R - rho - s theta - (s - t), and with
//   delta = (R - rho - t (theta + e) - m) / (1 + theta + e),
// (e = epsilon * footprint, m = the threshold's floor) that stays at or above the hit threshold
// max(e s, m) on the whole interval: no point of it can be a hit of any marcher. The accepted
// intervals chain from the cone's start, so each ray's [tMin, start] holds no hit.
#include <algorithm>
#include <cmath>

#include "render/detail.h"

namespace sdfkit::render::detail {
namespace {

constexpr size_t kMinRays = 4;   // cones of at most this many rays are not split
constexpr int kMaxConeSteps = 24;
constexpr double kStop = 0.5;    // a cone stops when its step falls under kStop * its width

struct Cone {
  uint32_t begin = 0, end = 0;  // its rays: order[begin, end)
  Vec3 o{0.0}, w{0.0, 0.0, -1.0};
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

/// Fills a cone's axis (the rays' mean origin and direction) and its spreads (the largest
/// distances of the rays' origins and directions from them), and the extents of the rays' origins
/// and directions (the split axis); starts it at max(t, its rays' first tMin).
void shape(Cone& c, const std::vector<Ray>& rays, const std::vector<uint32_t>& order, double t) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  Vec3 o(0.0), w(0.0), olo(inf), ohi(-inf), dlo(inf), dhi(-inf);
  double t0 = inf, t1 = -inf;
  for (uint32_t k = c.begin; k < c.end; ++k) {
    const Ray& r = rays[order[k]];
    o += r.origin, w += r.direction;
    olo = glm::min(olo, r.origin), ohi = glm::max(ohi, r.origin);
    dlo = glm::min(dlo, r.direction), dhi = glm::max(dhi, r.direction);
    t0 = std::min(t0, r.tMin);
    t1 = std::max(t1, r.tMax);
  }
  c.o = o / double(c.end - c.begin);
  const double lw = glm::length(w);
  c.w = lw > 0 ? w / lw : rays[order[c.begin]].direction;
  c.spreadO = ohi - olo, c.spreadD = dhi - dlo;
  double rho2 = 0.0, theta2 = 0.0;
  for (uint32_t k = c.begin; k < c.end; ++k) {
    const Ray& r = rays[order[k]];
    const Vec3 a = r.origin - c.o, b = r.direction - c.w;
    rho2 = std::max(rho2, glm::dot(a, a));
    theta2 = std::max(theta2, glm::dot(b, b));
  }
  // rounding of the spreads: a relative 1e-12 is far above it and far below any cone's width
  c.rho = std::sqrt(rho2) * (1.0 + 1e-12) + 1e-15;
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
  // scratch kept per thread: the tracer is made per tile, and freeing these per tile made the
  // heap shrink and grow again (brk and its TLB flushes were 4 % of a render)
  thread_local Scratch scratch;
  std::vector<uint32_t>& order = scratch.order;
  order.clear();
  for (size_t i = 0; i < n; ++i) {
    start[i] = rays[i].tMin;
    if (rays[i].tMin <= rays[i].tMax && std::isfinite(rays[i].tMin)) order.push_back(uint32_t(i));
  }
  if (order.size() < 2) return;
  double footprint = 0.0;
  for (uint32_t i : order) footprint = std::max(footprint, rays[i].footprint);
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
    // split the cones that a narrower cone could take farther; the others are final
    next.clear();
    for (Cone& c : level) {
      const uint32_t count = c.end - c.begin;
      if (count <= kMinRays || c.t >= c.tEnd) {
        finished.push_back(c);
        continue;
      }
      // split across the largest spread of the rays' points at the cone's depth (index order
      // breaks ties: the same split on every platform and thread count)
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
      double& s = start[order[k]];
      s = std::max(s, c.t);
    }
}

}  // namespace sdfkit::render::detail
