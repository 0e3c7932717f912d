// Closest points, ray casts, sphere sweeps and shape casts over a compiled SDF (query/query.h).
//
// One marcher serves rays and sweeps: the centre of a sphere of radius R moves along a segment,
// and a step from s is safe as long as f stays above L R (then the distance from the centre to
// the surface, at least f / L, stays above R). The global bound gives the sphere-tracing step
// f / L - R; over a trial segment, the directional bound lambda of eval::LocalBounds gives
// (f - L R) / lambda, and an interval whose low end is above L R clears the whole segment.
// Shape casts refine the moving shape's surface into cells, each swept as its bounding sphere
// by the same marcher (docs/queries.md).
#include "core/parallel.h"
#include "query/query.h"

#include <glm/gtc/quaternion.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <queue>

#include "core/error.h"
#include "eval/interval.h"

namespace sdfkit::query {

const char* statusName(Status status) {
  switch (status) {
    case Status::Hit: return "hit";
    case Status::Miss: return "miss";
    case Status::Unknown: return "unknown";
  }
  return "?";
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
/// Steps of plain sphere tracing before a march uses eval::LocalBounds.
constexpr int kPlainSteps = 8;

/// A program with one task's scratch state. Not thread-safe: one per task.
struct Field {
  const eval::Program& program;
  eval::Workspace ws;
  eval::LocalBounds bounds;
  double L;

  explicit Field(const eval::Program& p)
      : program(p), ws(p.workspace()), bounds(p), L(p.lipschitz() > 0 ? p.lipschitz() : 1.0) {}

  double value(const Vec3& q) {
    double f = 0;
    program.eval(&q.x, &q.y, &q.z, 1, &f, ws);
    return f;
  }
  double valueGradient(const Vec3& q, Vec3& g, int32_t* material = nullptr) {
    double f = 0;
    program.analyticGradients(&q, 1, &f, &g, ws, material);
    return f;
  }
};

Vec3 unit(const Vec3& v) {
  double n = glm::length(v);
  return n > 0 && std::isfinite(n) ? v / n : Vec3(0.0);
}

/// Clips the parameter range [s0, s1] of o + s u to a box; false when it misses the box.
bool clipToBox(const Vec3& o, const Vec3& u, const Aabb& box, double& s0, double& s1) {
  if (box.empty()) return false;
  for (int a = 0; a < 3; ++a) {
    if (u[a] == 0.0) {
      if (o[a] < box.min[a] || o[a] > box.max[a]) return false;
      continue;
    }
    double inv = 1.0 / u[a];
    double ta = (box.min[a] - o[a]) * inv, tb = (box.max[a] - o[a]) * inv;
    if (ta > tb) std::swap(ta, tb);
    if (!std::isnan(ta)) s0 = std::max(s0, ta);
    if (!std::isnan(tb)) s1 = std::min(s1, tb);
    if (s0 > s1) return false;
  }
  return true;
}

struct March {
  Status status = Status::Miss;
  double s = 0;  ///< Hit: the contact parameter; Unknown: proven clear up to here
  int steps = 0;
  double f = 0;  ///< sign * f at s (Hit)
};

/// First s in [s0, len] at which sign * f(o + s u) <= L (radius + tol), u a unit vector, by
/// steps that each keep sign * f > L radius (proof that nothing in between is within radius of
/// the zero set). `len` may be infinite.
March march(Field& F, const Vec3& o, const Vec3& u, double s0, double len, double radius, double sign,
            const MarchOptions& mo) {
  March m;
  double s = s0, seg = std::isfinite(len) ? len - s0 : 1.0, lastFinite = s0;
  const double L = F.L, LR = L * radius;
  while (true) {
    if (m.steps >= mo.maxSteps || !std::isfinite(s)) {
      m.status = Status::Unknown;
      m.s = std::isfinite(s) ? s : lastFinite;  // proven clear up to here
      return m;
    }
    lastFinite = s;
    const Vec3 p = o + s * u;
    const double f = sign * F.value(p);
    ++m.steps;
    if (std::isnan(f)) {
      m.status = Status::Unknown;
      m.s = s;
      return m;
    }
    const double clear = f / L - radius;
    if (clear <= mo.tolerance) {
      m.status = Status::Hit;
      m.s = s;
      m.f = f;
      return m;
    }
    if (s >= len) return m;  // the end point itself is clear
    double step = clear;
    // Local bounds cost a walk over the program per step: only for marches that plain sphere
    // tracing does not finish quickly (grazing rays, long clear stretches).
    if (mo.localBounds && m.steps > kPlainSteps && F.bounds.complete()) {
      const double sl = std::min(std::max(seg, clear), len - s);
      if (sl > 0 && std::isfinite(sl)) {
        const eval::LocalBound b = F.bounds.segment(p, p + sl * u);
        const double lo = sign > 0 ? b.lo : -b.hi;
        if (lo > LR) {
          step = sl;  // the interval clears the whole trial segment
        } else {
          const double lam = std::min(b.lipschitz, L);
          if (lam > 0) step = std::max(step, std::min(sl, (f - LR) / lam));
          else step = sl;
        }
      }
    }
    s += step;
    seg = 2.0 * step;
    if (s > len) return m;  // [s - step, len] is clear
  }
}

/// One ray or sweep: the march's input (the segment clipped to the bounds) and its result.
struct Lane {
  Vec3 o{0.0}, u{1.0, 0.0, 0.0};
  double s0 = 0, len = 0, radius = 0;
  double sign = 1.0;     ///< march on sign * f (-1: from inside, towards the outside)
  bool reaches = false;  ///< the segment meets the box holding the surface (else: a miss, no march)
  March m;
};

/// Marches every lane. Plain sphere tracing runs the lanes together, one batch evaluation of
/// the live lanes' points per step (the same steps and values as march(), which the local
/// bounds use lane by lane).
void marchLanes(Field& F, std::vector<Lane>& lanes, const MarchOptions& mo) {
  if (mo.localBounds) {
    for (Lane& l : lanes)
      if (l.reaches) l.m = march(F, l.o, l.u, l.s0, l.len, l.radius, l.sign, mo);
    return;
  }
  std::vector<size_t> live, next;
  std::vector<double> s(lanes.size()), lastFinite(lanes.size());
  for (size_t i = 0; i < lanes.size(); ++i)
    if (lanes[i].reaches) {
      live.push_back(i);
      s[i] = lastFinite[i] = lanes[i].s0;
    }
  std::vector<double> x, y, z, f;
  const double L = F.L;
  while (!live.empty()) {
    next.clear();
    x.clear(), y.clear(), z.clear();
    for (size_t i : live) {
      March& m = lanes[i].m;
      if (m.steps >= mo.maxSteps || !std::isfinite(s[i])) {
        m.status = Status::Unknown;
        m.s = std::isfinite(s[i]) ? s[i] : lastFinite[i];
        continue;
      }
      lastFinite[i] = s[i];
      const Vec3 p = lanes[i].o + s[i] * lanes[i].u;
      x.push_back(p.x), y.push_back(p.y), z.push_back(p.z);
      next.push_back(i);
    }
    f.resize(next.size());
    if (!next.empty()) F.program.eval(x.data(), y.data(), z.data(), next.size(), f.data(), F.ws);
    live.clear();
    for (size_t k = 0; k < next.size(); ++k) {
      const size_t i = next[k];
      Lane& l = lanes[i];
      ++l.m.steps;
      f[k] *= l.sign;
      if (std::isnan(f[k])) {
        l.m.status = Status::Unknown;
        l.m.s = s[i];
        continue;
      }
      const double clear = f[k] / L - l.radius;
      if (clear <= mo.tolerance) {
        l.m.status = Status::Hit;
        l.m.s = s[i];
        l.m.f = f[k];
        continue;
      }
      if (s[i] >= l.len) continue;  // Miss: the end point itself is clear
      s[i] += clear;
      if (s[i] > l.len) continue;   // Miss: [s - step, len] is clear
      live.push_back(i);
    }
  }
}

/// Runs fn(field, begin, end) over blocks of [0, n) in parallel, one Field per block. Blocks
/// hold at most `grain` queries, so that results never depend on how TBB splits the range.
template <class Fn>
void parallelRanges(const eval::Program& program, size_t n, size_t grain, Fn fn) {
  const size_t blocks = (n + grain - 1) / grain;
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, blocks, 1), [&](const tbb::blocked_range<size_t>& r) {
    Field F(program);
    for (size_t k = r.begin(); k != r.end(); ++k) fn(F, k * grain, std::min(n, (k + 1) * grain));
  });
}

/// Runs fn(field, i) for i in [0, n) in parallel, one Field per task.
template <class Fn>
void parallelQueries(const eval::Program& program, size_t n, size_t grain, Fn fn) {
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, n, grain), [&](const tbb::blocked_range<size_t>& r) {
    Field F(program);
    for (size_t i = r.begin(); i != r.end(); ++i) fn(F, i);
  });
}

// ---------------------------------------------------------------------------------------------
// Closest points

struct Closest {
  const ClosestOptions& o;
  Field& F;

  /// Newton projection onto the zero set along the gradient; false when it does not converge.
  bool project(Vec3 q, Vec3& out, int iterations) {
    for (int k = 0; k < iterations; ++k) {
      Vec3 g;
      const double f = F.valueGradient(q, g);
      if (!std::isfinite(f)) return false;
      if (std::abs(f) <= o.tolerance * F.L) {
        out = q;
        return true;
      }
      const double gg = glm::dot(g, g);
      if (!(gg > 1e-30)) return false;
      q -= (f / gg) * g;
    }
    return false;
  }

  /// From a surface point, slide along the surface towards a local minimum of |p - q|:
  /// the tangential part of p - q, then back onto the surface (halving when it does not help).
  Vec3 slide(const Vec3& p, Vec3 q) {
    double best = glm::length(p - q);
    for (int it = 0; it < o.maxIterations; ++it) {
      Vec3 g;
      F.valueGradient(q, g);
      const Vec3 n = unit(g);
      const Vec3 r = p - q;
      const Vec3 rt = r - glm::dot(r, n) * n;
      if (glm::length(rt) <= o.tolerance + 1e-13 * glm::length(r)) break;
      bool improved = false;
      for (double a = 1.0; a > 1e-4; a *= 0.5) {
        Vec3 q2;
        if (!project(q + a * rt, q2, 16)) continue;
        const double d2 = glm::length(p - q2);
        if (d2 < best) {
          best = d2;
          q = q2;
          improved = true;
          break;
        }
      }
      if (!improved) break;
    }
    return q;
  }

  ClosestResult run(const Vec3& p) {
    ClosestResult res;
    Vec3 g0;
    const double f0 = F.valueGradient(p, g0);
    const double sign = f0 < 0 ? -1.0 : 1.0;
    res.lowerBound = std::abs(f0) / F.L;
    const double slack = 10.0 * o.tolerance + 1e-12 * (1.0 + std::abs(f0) + glm::length(p));
    Vec3 best(0.0);
    double bestD = kInf;
    auto consider = [&](const Vec3& q) {
      const double d = glm::length(p - q);
      if (d < bestD) {
        bestD = d;
        best = q;
      }
    };
    if (std::abs(f0) <= o.tolerance * F.L) {
      consider(p);
    } else {
      Vec3 q;
      if (project(p, q, o.maxIterations)) consider(q);
    }
    if (!(bestD <= res.lowerBound + slack)) {
      // Local search: rays from p (through the field's sign) in many directions, each hit
      // slid towards a local minimum of the distance; the nearest wins.
      res.searched = true;
      if (std::isfinite(bestD)) consider(slide(p, best));
      MarchOptions mo;
      mo.tolerance = o.tolerance;
      mo.maxSteps = 2000;
      const int n = std::max(o.searchDirections, 0);
      const double golden = M_PI * (3.0 - std::sqrt(5.0));
      std::vector<Lane> lanes;
      for (int k = -2; k < n; ++k) {
        Lane l;
        if (k < 0) {
          l.u = unit(g0) * (k == -2 ? -sign : sign);
          if (glm::length(l.u) == 0) continue;
        } else {
          const double z = 1.0 - (2.0 * k + 1.0) / n, rad = std::sqrt(std::max(0.0, 1.0 - z * z));
          l.u = Vec3(rad * std::cos(golden * k), rad * std::sin(golden * k), z);
        }
        l.o = p;
        l.sign = sign;
        double s0 = 0.0, s1 = std::isfinite(bestD) ? bestD : kInf;
        l.reaches = clipToBox(p, l.u, F.program.bounds().expanded(o.tolerance), s0, s1);
        l.s0 = s0;
        l.len = s1;
        lanes.push_back(l);
      }
      marchLanes(F, lanes, mo);  // all directions together
      for (const Lane& l : lanes) {
        if (!l.reaches || l.m.status != Status::Hit) continue;
        Vec3 q;
        if (!project(p + l.m.s * l.u, q, 16)) continue;
        if (glm::length(p - q) >= bestD) continue;
        consider(slide(p, q));
      }
    }
    if (!std::isfinite(bestD)) {
      res.found = false;
      res.point = p;
      res.distance = sign * kInf;
      return res;
    }
    if (res.searched && F.bounds.complete()) {
      // A local Lipschitz bound over the cube of half size bestD around p (which holds the
      // nearest surface point): no zero of f is nearer than |f(p)| / lambda.
      const eval::LocalBound lb = F.bounds.box(Aabb{p - Vec3(bestD), p + Vec3(bestD)});
      const double lam = std::min(lb.lipschitz, F.L);
      if (lam > 0) res.lowerBound = std::max(res.lowerBound, std::min(bestD, std::abs(f0) / lam));
    }
    Vec3 g;
    F.valueGradient(best, g, &res.material);
    res.point = best;
    res.distance = sign * bestD;
    res.normal = unit(g);
    res.certified = bestD <= res.lowerBound + slack;
    return res;
  }
};

// ---------------------------------------------------------------------------------------------
// Rays and sweeps

Lane sweepLane(const eval::Program& program, const SphereSweep& q, const MarchOptions& mo) {
  Lane l;
  const Vec3 d = q.to - q.from;
  const double len = glm::length(d);
  l.o = q.from;
  l.u = len > 0 ? d / len : Vec3(1.0, 0.0, 0.0);
  l.radius = q.radius;
  double s0 = 0.0, s1 = len;
  l.reaches = clipToBox(q.from, l.u, program.bounds().expanded(q.radius + mo.tolerance), s0, s1);
  l.s0 = s0;
  l.len = s1;
  return l;
}

SweepHit sweepResult(Field& F, const SphereSweep& q, const Lane& l) {
  SweepHit h;
  const March& m = l.m;
  const double len = glm::length(q.to - q.from);
  h.steps = m.steps;
  h.status = l.reaches ? m.status : Status::Miss;
  if (h.status == Status::Miss) {  // the sphere never reaches the surface
    h.time = 1.0;
    h.centre = q.to;
    return h;
  }
  h.time = len > 0 ? std::min(1.0, m.s / len) : 0.0;
  h.centre = q.from + m.s * l.u;
  if (m.status == Status::Hit) {
    Vec3 g;
    const double f = F.valueGradient(h.centre, g, &h.material);
    h.normal = unit(g);
    h.contact = h.centre - (f / F.L) * h.normal;
    h.initiallyOverlapping = m.s <= l.s0 && l.s0 == 0.0;
  }
  return h;
}

Lane rayLane(const eval::Program& program, const QueryRay& ray, const MarchOptions& mo) {
  Lane l;
  l.o = ray.origin;
  l.u = unit(ray.direction);
  double s0 = 0.0, s1 = ray.maxDistance;
  l.reaches = clipToBox(ray.origin, l.u, program.bounds().expanded(mo.tolerance), s0, s1);
  l.s0 = s0;
  l.len = s1;
  return l;
}

RayHit rayResult(Field& F, const QueryRay& ray, const Lane& l) {
  RayHit h;
  const March& m = l.m;
  if (!l.reaches) return h;
  h.status = m.status;
  h.steps = m.steps;
  if (m.status == Status::Miss) return h;
  h.distance = m.s;
  h.point = ray.origin + m.s * l.u;
  if (m.status == Status::Hit) {
    Vec3 g;
    const double f = F.valueGradient(h.point, g, &h.material);
    h.normal = unit(g);
    h.inside = m.s == 0.0 && f <= 0.0;
  }
  return h;
}

// ---------------------------------------------------------------------------------------------
// Shape casts

struct Cell {
  Vec3 centre;  ///< in the moving shape's frame
  double half;
  double tLo;
  uint64_t id;  ///< creation order: a deterministic tie-break
};
struct LaterFirst {
  bool operator()(const Cell& a, const Cell& b) const { return a.tLo != b.tLo ? a.tLo > b.tLo : a.id > b.id; }
};

/// A rigid motion of the moving frame over t in [0, 1] (ShapeCastPath).
struct Motion {
  Vec3 from, d;
  double len;
  Vec3 u;
  bool rotates;
  Vec3 axis;
  double radians;

  explicit Motion(const ShapeCastPath& p)
      : from(p.from), d(p.to - p.from), len(glm::length(d)), u(len > 0 ? d / len : Vec3(1.0, 0.0, 0.0)),
        rotates(p.degrees != 0.0), axis(unit(p.axis)), radians(p.degrees * M_PI / 180.0) {}
  Vec3 at(const Vec3& y, double t) const {
    const Vec3 r = rotates ? glm::angleAxis(radians * t, axis) * y : y;
    return from + t * d + r;
  }
};

/// Conservative advancement of a ball (centre y, radius r in the moving frame) along a rotating
/// motion: its centre moves at most at speed |d| + |omega| |y| per unit of time, so from a time
/// where f / L - r = c > 0 no contact happens for a time c / speed.
March marchMotion(Field& F, const Motion& m, const Vec3& y, double r, double t0, const MarchOptions& mo) {
  March out;
  const double speed = m.len + std::abs(m.radians) * glm::length(y);
  double t = t0;
  while (true) {
    if (out.steps >= mo.maxSteps) {
      out.status = Status::Unknown;
      out.s = t;
      return out;
    }
    const double f = F.value(m.at(y, t));
    ++out.steps;
    if (std::isnan(f)) {
      out.status = Status::Unknown;
      out.s = t;
      return out;
    }
    const double clear = f / F.L - r;
    if (clear <= mo.tolerance) {
      out.status = Status::Hit;
      out.s = t;
      out.f = f;
      return out;
    }
    if (t >= 1.0 || !(speed > 0)) return out;  // clear at the end (or not moving at all)
    t += clear / speed;
    if (t > 1.0) return out;
  }
}

/// One shape cast (the best-first subdivision of the moving shape's bounds by earliest possible
/// contact): the cells in a queue, the earliest contact found so far (an upper bound).
class ShapeCaster {
 public:
  ShapeCaster(Field& A, Field& B, const ShapeCastPath& path, const ShapeCastOptions& o)
      : A_(A), B_(B), path_(path), o_(o), motion_(path) {
    mo_.tolerance = o.tolerance;
    const Vec3 half = 0.5 * B.program.bounds().size();
    rootHalf_ = std::max({half.x, half.y, half.z}) * (1.0 + 1e-9) + 1e-300;
  }

  ShapeCastHit run() {
    process(B_.program.bounds().center(), rootHalf_, 0.0);
    while (!queue_.empty()) {
      const Cell cell = queue_.top();
      queue_.pop();
      const Vec3 at = motion_.at(cell.centre, cell.tLo);
      if (haveUpper_ && cell.tLo >= tUpper_ - o_.timeTolerance) return finish(Status::Hit, cell.tLo, at);
      if (cell.half * std::sqrt(3.0) <= o_.tolerance || cell.half <= 1e-12 * rootHalf_)
        return finish(Status::Hit, cell.tLo, at);  // a contact within the tolerance
      if (hit_.cells >= o_.maxCells) return finish(haveUpper_ ? Status::Hit : Status::Unknown, cell.tLo, at);
      const double h = 0.5 * cell.half;
      for (int k = 0; k < 8; ++k) {
        const Vec3 c = cell.centre + Vec3(k & 1 ? h : -h, k & 2 ? h : -h, k & 4 ? h : -h);
        process(c, h, cell.tLo);
      }
    }
    if (haveUpper_) return finish(Status::Hit, tUpper_, contact_);  // not reached: the cell holding it stays
    hit_.status = Status::Miss;
    hit_.time = 1.0;
    return hit_;
  }

 private:
  /// A ball of the moving frame swept from time t0: its time of contact (Hit), or Miss / Unknown.
  Status sweepBall(const Vec3& y, double r, double t0, double& tHit) const {
    if (motion_.rotates) {
      const March m = marchMotion(A_, motion_, y, r, t0, mo_);
      tHit = std::min(1.0, m.s);
      return m.status;
    }
    const double len = motion_.len;
    const March m = march(A_, path_.from + y, motion_.u, t0 * len, len, r, 1.0, mo_);
    tHit = len > 0 ? std::min(1.0, m.s / len) : 0.0;
    return m.status;
  }

  /// The earliest contact of the moving frame's point y from time tLo on, kept when earlier.
  void offerContact(const Vec3& y, double tLo) {
    double t = 0.0;
    if (sweepBall(y, 0.0, tLo, t) == Status::Hit && (!haveUpper_ || t < tUpper_)) {
      haveUpper_ = true;
      tUpper_ = t;
      contact_ = motion_.at(y, t);
    }
  }

  /// A cell's sweep and, when a point of the moving shape lies in it, that point's ray.
  void process(const Vec3& c, double h, double tStart) {
    ++hit_.cells;
    const eval::LocalBound lb = B_.bounds.box(Aabb{c - Vec3(h), c + Vec3(h)});
    if (lb.lo > 0) return;  // no point of the moving shape in the cell
    if (lb.hi < 0) {
      // Inside the moving shape: a contact starts on its boundary (the boundary point ahead of
      // an interior point along the path gets there first), except at time 0, when the scene
      // may lie inside the moving shape. Such cells matter only at time 0.
      if (tStart > 0) return;
      const Vec3 at = path_.from + c;
      if (A_.bounds.box(Aabb{at - Vec3(h), at + Vec3(h)}).lo > 0) return;
      if (A_.value(at) <= o_.tolerance * A_.L) {  // the centre is a point of both at time 0
        haveUpper_ = true;
        tUpper_ = 0.0;
        contact_ = at;
      }
      queue_.push(Cell{c, h, 0.0, nextId_++});
      return;
    }
    const double r = h * std::sqrt(3.0) * (1.0 + 1e-12);
    double tLo = 0.0;
    if (sweepBall(c, r, tStart, tLo) == Status::Miss) return;
    // A point of the moving shape in the cell: the centre or a few Newton steps from it.
    Vec3 y = c, g;
    bool inside = false;
    for (int k = 0; k < 4; ++k) {
      const double v = B_.valueGradient(y, g);
      if (v <= 0) {
        inside = glm::all(glm::lessThanEqual(glm::abs(y - c), Vec3(h)));
        break;
      }
      const double gg = glm::dot(g, g);
      if (!(gg > 1e-30)) break;
      y -= ((v + o_.tolerance * B_.L) / gg) * g;
    }
    if (inside) offerContact(y, tLo);
    queue_.push(Cell{c, h, tLo, nextId_++});
  }

  ShapeCastHit finish(Status status, double tLo, const Vec3& at) {
    hit_.status = status;
    hit_.time = tLo;
    hit_.timeUpper = haveUpper_ ? tUpper_ : tLo;
    hit_.contact = haveUpper_ ? contact_ : at;
    Vec3 g;
    A_.valueGradient(hit_.contact, g, &hit_.material);
    hit_.normal = unit(g);
    return hit_;
  }

  Field& A_;
  Field& B_;
  const ShapeCastPath& path_;
  const ShapeCastOptions& o_;
  const Motion motion_;
  MarchOptions mo_;
  double rootHalf_ = 0.0;
  ShapeCastHit hit_;
  std::priority_queue<Cell, std::vector<Cell>, LaterFirst> queue_;
  uint64_t nextId_ = 0;
  bool haveUpper_ = false;
  double tUpper_ = 1.0;
  Vec3 contact_{0.0};
};

ShapeCastHit castOne(Field& A, Field& B, const ShapeCastPath& path, const ShapeCastOptions& o) {
  return ShapeCaster(A, B, path, o).run();
}

}  // namespace

std::vector<ClosestResult> closestPoints(const eval::Program& program, const std::vector<Vec3>& pointsWS,
                                         const ClosestOptions& options) {
  std::vector<ClosestResult> out(pointsWS.size());
  parallelQueries(program, pointsWS.size(), 16, [&](Field& F, size_t i) {
    Closest c{options, F};
    out[i] = c.run(pointsWS[i]);
  });
  return out;
}

std::vector<RayHit> raycast(const eval::Program& program, const std::vector<QueryRay>& rays, const MarchOptions& options) {
  for (size_t i = 0; i < rays.size(); ++i)
    if (glm::length(unit(rays[i].direction)) == 0)
      throw Error(ErrorKind::InvalidInput, "ray " + std::to_string(i) + ": the direction must be nonzero and finite");
  std::vector<RayHit> out(rays.size());
  parallelRanges(program, rays.size(), 64, [&](Field& F, size_t b, size_t e) {
    std::vector<Lane> lanes;
    for (size_t i = b; i < e; ++i) lanes.push_back(rayLane(program, rays[i], options));
    marchLanes(F, lanes, options);
    for (size_t i = b; i < e; ++i) out[i] = rayResult(F, rays[i], lanes[i - b]);
  });
  return out;
}

std::vector<SweepHit> sweepSpheres(const eval::Program& program, const std::vector<SphereSweep>& sweeps,
                                   const MarchOptions& options) {
  for (size_t i = 0; i < sweeps.size(); ++i)
    if (!(sweeps[i].radius >= 0) || !std::isfinite(sweeps[i].radius))
      throw Error(ErrorKind::InvalidInput, "sweep " + std::to_string(i) + ": the radius must be a finite number >= 0");
  std::vector<SweepHit> out(sweeps.size());
  parallelRanges(program, sweeps.size(), 64, [&](Field& F, size_t b, size_t e) {
    std::vector<Lane> lanes;
    for (size_t i = b; i < e; ++i) lanes.push_back(sweepLane(program, sweeps[i], options));
    marchLanes(F, lanes, options);
    for (size_t i = b; i < e; ++i) out[i] = sweepResult(F, sweeps[i], lanes[i - b]);
  });
  return out;
}

std::vector<ShapeCastHit> shapeCast(const eval::Program& scene, const eval::Program& moving,
                                    const std::vector<ShapeCastPath>& paths, const ShapeCastOptions& options) {
  if (!moving.bounds().finite() || moving.bounds().empty())
    throw Error(ErrorKind::InvalidInput, "the moving shape needs finite, nonempty bounds (add \"bounds\" to its scene)");
  if (!(options.timeTolerance > 0)) throw Error(ErrorKind::InvalidInput, "time_tolerance", "expected a number > 0");
  for (size_t i = 0; i < paths.size(); ++i)
    if (paths[i].degrees != 0.0 && (glm::length(unit(paths[i].axis)) == 0 || !std::isfinite(paths[i].degrees)))
      throw Error(ErrorKind::InvalidInput, "path " + std::to_string(i) + ": a rotation needs a nonzero axis and finite degrees");
  std::vector<ShapeCastHit> out(paths.size());
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, paths.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
    Field A(scene), B(moving);
    for (size_t i = r.begin(); i != r.end(); ++i) out[i] = castOne(A, B, paths[i], options);
  });
  return out;
}

}  // namespace sdfkit::query
