// Local interval and Lipschitz bounds over segments and boxes (see interval.h).
#include "eval/interval.h"

#include "eval/formulas.h"

#include <algorithm>
#include <cmath>
#include <type_traits>
#include <vector>

namespace sdfkit::eval {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Points of a point register over the query: a segment p(t) = a + t v, t in [0, len]
/// (v = dp/dt, |v| = speed) or, after a fold that breaks linearity, a box.
struct PointState {
  bool isSegment = true;
  Vec3 a{0.0}, v{0.0};
  double len = 0.0;
  Vec3 bmin{0.0}, bmax{0.0};  ///< bounding box of the points
  double speed = 1.0;         ///< bound on |dp/dt| (segment) or on local/world distance ratio (box)
  void boxFromSegment() {
    Vec3 b = a + len * v;
    bmin = glm::min(a, b);
    bmax = glm::max(a, b);
  }
};

struct ValueState {
  double lo = -kInf, hi = kInf, lam = kInf;
};

using Core = formula::CoreSet;

using formula::Bounder;

/// The core set that the formula of primitive `op` declares (an empty one when it has none).
/// kBounder CoreSet and a static core(params) go together.
struct CoreOf {
  const double* pr;
  template <typename F, typename = void> struct Has : std::false_type {};
  template <typename F> struct Has<F, std::void_t<decltype(F::core(nullptr))>> : std::true_type {};
  template <template <typename> class F> Core primitive() const {
    static_assert(Has<F<double>>::value == (F<double>::kBounder == Bounder::CoreSet),
                  "a primitive bounded through its core set (kBounder CoreSet) declares static CoreSet core(params)");
    if constexpr (Has<F<double>>::value) return F<double>::core(pr);
    else return Core{};
  }
  template <template <typename> class F> Core pointOp() const { return {}; }
  template <template <typename> class F> Core axisOp() const { return {}; }
  template <template <typename> class F> Core valueOp() const { return {}; }
  template <template <typename> class F> Core valuePointOp() const { return {}; }
  template <template <typename> class F> Core select() const { return {}; }
  template <template <typename> class F> Core blend() const { return {}; }
  template <template <typename> class F> Core chamfer() const { return {}; }
};
Core coreOf(Op op, const double* pr) { return visitOp(op, CoreOf{pr}); }

// How the walker bounds each op is its formula's kBounder (eval/formulas.h, read by bounderOf):
// a program holding an op with Bounder::None gets the global bound (LocalBounds::complete() is
// false).

/// Exact value of a primitive at a local point: its formula (eval/formulas.h) in double.
double primitiveValue(Op op, const double* pr, const Vec3& p) { return primitiveAt<double>(op, pr, p.x, p.y, p.z); }

/// Exact distance from the segment a + t v (t in [0, len]) to the box [kmin, kmax]: the
/// squared distance is a convex piecewise quadratic in t; minimise it piece by piece.
double segmentBoxDistance(const Vec3& a, const Vec3& v, double len, const Vec3& kmin, const Vec3& kmax) {
  auto dist2 = [&](double t) {
    double s = 0.0;
    for (int i = 0; i < 3; ++i) {
      double p = a[i] + t * v[i];
      double e = p < kmin[i] ? kmin[i] - p : (p > kmax[i] ? p - kmax[i] : 0.0);
      s += e * e;
    }
    return s;
  };
  double ts[8];
  int n = 0;
  ts[n++] = 0.0;
  ts[n++] = len;
  for (int i = 0; i < 3; ++i) {
    if (v[i] == 0.0) continue;
    for (double bound : {kmin[i], kmax[i]}) {
      double t = (bound - a[i]) / v[i];
      if (t > 0.0 && t < len) ts[n++] = t;
    }
  }
  // At most 8 values: an insertion sort (std::sort's threshold of 16 made GCC 12's
  // -Warray-bounds see reads past the array that never happen).
  for (int i = 1; i < n; ++i)
    for (int j = i; j > 0 && ts[j] < ts[j - 1]; --j) std::swap(ts[j], ts[j - 1]);
  double best = std::min(dist2(0.0), dist2(len));
  for (int j = 0; j + 1 < n; ++j) {
    double t0 = ts[j], t1 = ts[j + 1];
    if (!(t1 > t0)) continue;
    double tm = 0.5 * (t0 + t1), num = 0.0, den = 0.0;
    for (int i = 0; i < 3; ++i) {
      double p = a[i] + tm * v[i];
      double bound = p < kmin[i] ? kmin[i] : (p > kmax[i] ? kmax[i] : p);
      if (bound == p) continue;  // inactive axis on this piece
      num -= (a[i] - bound) * v[i];
      den += v[i] * v[i];
    }
    if (den == 0.0) return 0.0;  // the whole piece lies inside the box (its ends may round outward)
    double t = std::clamp(num / den, t0, t1);
    best = std::min({best, dist2(t), dist2(t1)});
  }
  return std::sqrt(best);
}

double boxBoxDistance(const Vec3& amin, const Vec3& amax, const Vec3& bmin, const Vec3& bmax) {
  Vec3 gap = glm::max(glm::max(bmin - amax, amin - bmax), Vec3(0.0));
  return glm::length(gap);
}

/// Spectral norm of a 3x3 matrix (power iteration on M^T M), slightly rounded up.
double spectralNorm(const double* m) {
  Mat3 M(m[0], m[3], m[6], m[1], m[4], m[7], m[2], m[5], m[8]);  // column-major from row-major
  Mat3 A = glm::transpose(M) * M;
  // Fast path: a scaled rotation (every translate/rotate/scale chain), M^T M = c I.
  {
    double c = A[0][0], off = 0.0;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) off = std::max(off, std::abs(A[i][j] - (i == j ? c : 0.0)));
    if (off <= 1e-12 * std::max(1.0, c)) return std::sqrt(c) * (1.0 + 1e-9);
  }
  Vec3 x(1.0, 0.7, 0.3);
  double lam = 0.0;
  for (int i = 0; i < 60; ++i) {
    Vec3 y = A * x;
    double n = glm::length(y);
    if (n == 0.0) return 0.0;
    lam = n / glm::length(x);
    x = y / n;
  }
  // Frobenius norm is a safe upper bound; power iteration converges from below.
  double fro = 0.0;
  for (int i = 0; i < 9; ++i) fro += m[i] * m[i];
  return std::min(std::sqrt(fro), std::sqrt(lam) * (1.0 + 1e-6) + 1e-12);
}

// The smooth blends are monotone in both operands: their values at the ends of the operand
// intervals bound them. Their formulas are those of the kernels (eval/formulas.h).
double smin(double a, double b, double k) { return formula::SmoothMin<double>(&k)(a, b).value; }
double smax(double a, double b, double k) { return formula::SmoothMax<double>(&k)(a, b).value; }

/// Bound on |h a' + (1 - h) b'| when |a'| <= la, |b'| <= lb and h = clamp(1/2 + x / 2k)
/// for x in [xlo, xhi]: the bound h la + (1 - h) lb is linear in h, so take the ends.
double blendLipschitz(double la, double lb, double xlo, double xhi, double k) {
  double hlo = std::clamp(0.5 + 0.5 * xlo / k, 0.0, 1.0), hhi = std::clamp(0.5 + 0.5 * xhi / k, 0.0, 1.0);
  if (!(hlo <= hhi)) return std::max(la, lb);  // NaN from infinite intervals
  return std::max(hlo * la + (1.0 - hlo) * lb, hhi * la + (1.0 - hhi) * lb);
}

}  // namespace

struct LocalBounds::Impl {
  const Program& prog;
  std::vector<PointState> P;
  std::vector<ValueState> V;
  std::vector<double> affineNorm;  // per instruction (Affine only)
  bool complete = true;

  explicit Impl(const Program& p) : prog(p) {
    P.resize(size_t(p.pointRegisters()));
    V.resize(size_t(p.valueRegisters()));
    affineNorm.assign(p.code().size(), 0.0);
    for (size_t i = 0; i < p.code().size(); ++i) {
      const Instr& in = p.code()[i];
      if (bounderOf(in.op) == Bounder::None) complete = false;
      if (in.op == Op::Affine) affineNorm[i] = spectralNorm(p.params().data() + in.param);
      if (in.op == Op::Translate) affineNorm[i] = 1.0;
    }
  }

  void primitive(const Instr& in, const double* pr) {
    const PointState& ps = P[in.a];
    ValueState& out = V[in.dst];
    if (in.op == Op::Plane) {
      Vec3 n(pr[0], pr[1], pr[2]);
      if (ps.isSegment) {
        double fa = primitiveValue(in.op, pr, ps.a), fb = primitiveValue(in.op, pr, ps.a + ps.len * ps.v);
        out = {std::min(fa, fb), std::max(fa, fb), std::abs(glm::dot(n, ps.v))};
      } else {
        Vec3 c = 0.5 * (ps.bmin + ps.bmax), h = 0.5 * (ps.bmax - ps.bmin);
        double fc = primitiveValue(in.op, pr, c), ext = glm::dot(glm::abs(n), h);
        out = {fc - ext, fc + ext, ps.speed * glm::length(n)};
      }
      return;
    }
    Core core = coreOf(in.op, pr);
    if (ps.isSegment) {
      Vec3 b = ps.a + ps.len * ps.v;
      double fa = primitiveValue(in.op, pr, ps.a), fb = primitiveValue(in.op, pr, b);
      double span = ps.speed * ps.len;  // 1-Lipschitz primitives: |f(a) - f(p)| <= |a - p|
      double lo = 0.5 * (fa + fb - span), hi = 0.5 * (fa + fb + span);
      if (core.convex) hi = std::min(hi, std::max(fa, fb));
      double dK = segmentBoxDistance(ps.a, ps.v, ps.len, core.kmin, core.kmax);
      lo = std::max(lo, dK > 0 ? dK - core.r : -(core.r + core.depth));
      double lam = ps.speed;
      if (core.pointCore) {
        // f = |p| - r: df/dt = (p.v)/|p| = speed * s / sqrt(s^2 + h^2), monotone in |s|.
        if (ps.speed > 0) {
          Vec3 w = ps.v / ps.speed;
          double s0 = glm::dot(ps.a, w), s1 = s0 + ps.len * ps.speed;
          double h2 = std::max(0.0, glm::dot(ps.a, ps.a) - s0 * s0);
          double m = std::max(std::abs(s0), std::abs(s1));
          double den = std::sqrt(m * m + h2);
          lam = den > 0 ? ps.speed * std::min(1.0, m / den) : ps.speed;
        }
      } else if (dK > 0) {
        // grad f = (p - c)/|p - c| with c in S (inside K): |grad f . v| <= max|(p - c).v| / dK
        double pa = glm::dot(ps.a, ps.v), pb = glm::dot(b, ps.v);
        double plo = std::min(pa, pb), phi = std::max(pa, pb), clo = 0.0, chi = 0.0;
        for (int i = 0; i < 3; ++i) {
          double x = core.kmin[i] * ps.v[i], y = core.kmax[i] * ps.v[i];
          clo += std::min(x, y);
          chi += std::max(x, y);
        }
        double mx = std::max(std::abs(plo - chi), std::abs(phi - clo));
        lam = std::min(ps.speed, mx / dK);
      }
      out = {lo, hi, lam};
    } else {
      Vec3 c = 0.5 * (ps.bmin + ps.bmax);
      double hd = 0.5 * glm::length(ps.bmax - ps.bmin);
      double fc = primitiveValue(in.op, pr, c);
      double dK = boxBoxDistance(ps.bmin, ps.bmax, core.kmin, core.kmax);
      double lo = std::max(fc - hd, dK > 0 ? dK - core.r : -(core.r + core.depth));
      out = {lo, fc + hd, ps.speed};
    }
  }

  /// value = max(value, box(p - c)) (params: c, half extents), as compiled after blends.
  void boxFloor(const Instr& in, const double* pr) {
    const PointState saved = P[in.a];
    PointState shifted = saved;
    const Vec3 c(pr[0], pr[1], pr[2]);
    shifted.a -= c;
    shifted.bmin -= c;
    shifted.bmax -= c;
    P[in.a] = shifted;
    const ValueState before = V[in.dst];
    Instr fake = in;
    fake.op = Op::Box;
    primitive(fake, pr + 3);
    const ValueState box = V[in.dst];
    P[in.a] = saved;
    ValueState& out = V[in.dst];
    out.lo = std::max(before.lo, box.lo);
    out.hi = std::max(before.hi, box.hi);
    out.lam = before.lo > box.hi ? before.lam : (box.lo > before.hi ? box.lam : std::max(before.lam, box.lam));
  }

  /// min (and max with `isMax`; difference is max(a, -b) with `negateB`): monotone in both
  /// operands, so the formulas at the ends bound them.
  void minMax(const Instr& in, bool isMax, bool negateB) {
    ValueState a = V[in.a], b = V[in.b];
    ValueState& out = V[in.dst];
    if (negateB) b = {-b.hi, -b.lo, b.lam};
    if (!isMax) {
      const formula::Min<double> f(nullptr);
      out.lo = f(a.lo, b.lo);
      out.hi = f(a.hi, b.hi);
      out.lam = a.hi < b.lo ? a.lam : (b.hi < a.lo ? b.lam : std::max(a.lam, b.lam));
    } else {
      const formula::Max<double> f(nullptr);
      out.lo = f(a.lo, b.lo);
      out.hi = f(a.hi, b.hi);
      out.lam = a.lo > b.hi ? a.lam : (b.lo > a.hi ? b.lam : std::max(a.lam, b.lam));
    }
  }

  /// Polynomial smooth union (and intersection with `isMax`; difference negates b).
  void smooth(const Instr& in, const double* pr, bool isMax, bool negateB) {
    ValueState a = V[in.a], b = V[in.b];
    ValueState& out = V[in.dst];
    if (negateB) b = {-b.hi, -b.lo, b.lam};
    const double k = pr[0];
    if (!isMax) {
      out.lo = smin(a.lo, b.lo, k);
      out.hi = smin(a.hi, b.hi, k);
      // df = h da + (1 - h) db with h = clamp(1/2 + (b - a) / 2k) over the interval of b - a
      out.lam = blendLipschitz(a.lam, b.lam, b.lo - a.hi, b.hi - a.lo, k);
    } else {
      out.lo = smax(a.lo, b.lo, k);
      out.hi = smax(a.hi, b.hi, k);
      // smax(a, b) = -smin(-a, -b): the weight of a is h = clamp(1/2 + (a - b) / 2k)
      out.lam = blendLipschitz(a.lam, b.lam, a.lo - b.hi, a.hi - b.lo, k);
    }
  }

  void affine(size_t index, const Instr& in, const double* m) {
    const PointState src = P[in.a];
    PointState& dst = P[in.dst];
    const formula::Affine<double> map(m);  // the kernel's formula (a translation runs it with M = I)
    auto apply = [&](const Vec3& p) {
      const formula::Point<double> q = map(p.x, p.y, p.z);
      return Vec3(q.x, q.y, q.z);
    };
    if (src.isSegment) {
      dst.isSegment = true;
      dst.a = apply(src.a);
      dst.v = apply(src.v) - apply(Vec3(0.0));
      dst.len = src.len;
      dst.speed = glm::length(dst.v);
      dst.boxFromSegment();
    } else {
      dst.isSegment = false;
      Aabb box;
      for (int c = 0; c < 8; ++c)
        box.extend(apply(Vec3((c & 1) ? src.bmax.x : src.bmin.x, (c & 2) ? src.bmax.y : src.bmin.y,
                              (c & 4) ? src.bmax.z : src.bmin.z)));
      dst.bmin = box.min;
      dst.bmax = box.max;
      dst.speed = src.speed * affineNorm[index];
    }
  }

  void mirror(const Instr& in, unsigned mask) {
    PointState s = P[in.a];
    for (int axis = 0; axis < 3; ++axis) {
      if (!(mask & (1u << axis))) continue;
      if (s.isSegment) {
        double p0 = s.a[axis], p1 = s.a[axis] + s.len * s.v[axis];
        if (p0 >= 0 && p1 >= 0) continue;
        if (p0 <= 0 && p1 <= 0) {
          s.a[axis] = -s.a[axis];
          s.v[axis] = -s.v[axis];
          s.boxFromSegment();
          continue;
        }
        s.isSegment = false;  // the fold bends the segment: continue with its box
      }
      if (s.bmin[axis] >= 0) continue;
      if (s.bmax[axis] <= 0) {
        double lo = -s.bmax[axis], hi = -s.bmin[axis];
        s.bmin[axis] = lo;
        s.bmax[axis] = hi;
      } else {
        s.bmax[axis] = std::max(-s.bmin[axis], s.bmax[axis]);
        s.bmin[axis] = 0.0;
      }
    }
    P[in.dst] = s;
  }

  LocalBound run(std::vector<LocalBounds::OperandIntervals>* trace = nullptr) {
    const double L = prog.lipschitz();
    if (!complete) return LocalBound{-kInf, kInf, L};
    const double* params = prog.params().data();
    const auto& code = prog.code();
    if (trace) trace->assign(code.size(), LocalBounds::OperandIntervals{});
    for (size_t i = 0; i < code.size(); ++i) {
      const Instr& in = code[i];
      const double* pr = params + in.param;
      if (trace && isBinaryOp(in.op)) {
        auto& t = (*trace)[i];
        t.aLo = V[in.a].lo, t.aHi = V[in.a].hi, t.bLo = V[in.b].lo, t.bHi = V[in.b].hi;
      }
      switch (bounderOf(in.op)) {
        case Bounder::CoreSet:
        case Bounder::Plane: primitive(in, pr); break;
        case Bounder::Affine: affine(i, in, pr); break;
        case Bounder::Mirror: mirror(in, static_cast<unsigned>(pr[0])); break;
        case Bounder::BoxFloor: boxFloor(in, pr); break;
        case Bounder::ClampAbove: {
          ValueState& v = V[in.dst];
          const formula::ClampAbove<double> f(pr);  // monotone: the ends map to the ends
          v = {f(v.lo), f(v.hi), v.lo > pr[0] ? 0.0 : v.lam};
          break;
        }
        case Bounder::Scale: {
          ValueState& v = V[in.dst];
          const formula::Scale<double> f(pr);  // monotone (either way): the ends map to the ends
          double lo = f(v.lo), hi = f(v.hi);
          v = {std::min(lo, hi), std::max(lo, hi), v.lam * std::abs(pr[0])};
          break;
        }
        case Bounder::Min: minMax(in, false, false); break;
        case Bounder::Max: minMax(in, true, false); break;
        case Bounder::Subtract: minMax(in, true, true); break;
        case Bounder::SmoothMin: smooth(in, pr, false, false); break;
        case Bounder::SmoothMax: smooth(in, pr, true, false); break;
        case Bounder::SmoothSubtract: smooth(in, pr, true, true); break;
        case Bounder::None: break;  // not reached: run() returns early for incomplete programs
      }
    }
    const ValueState& r = V[0];
    return LocalBound{r.lo, r.hi, std::min(r.lam, L)};
  }
};

LocalBounds::LocalBounds(const Program& program) : impl_(std::make_unique<Impl>(program)) {}
LocalBounds::~LocalBounds() = default;
LocalBounds::LocalBounds(LocalBounds&&) noexcept = default;

bool LocalBounds::complete() const { return impl_->complete; }

LocalBound LocalBounds::segment(const Vec3& a, const Vec3& b) {
  ++queries_;
  PointState& p = impl_->P[0];
  double len = glm::length(b - a);
  p.isSegment = true;
  p.a = a;
  p.len = len;
  p.v = len > 0 ? (b - a) / len : Vec3(0.0);
  p.speed = len > 0 ? 1.0 : 0.0;
  p.boxFromSegment();
  return impl_->run();
}

std::vector<LocalBounds::OperandIntervals> LocalBounds::boxOperands(const Aabb& boxWS) {
  ++queries_;
  PointState& p = impl_->P[0];
  p.isSegment = false;
  p.bmin = boxWS.min;
  p.bmax = boxWS.max;
  p.speed = 1.0;
  p.len = 0.0;
  std::vector<OperandIntervals> trace;
  impl_->run(&trace);
  return trace;
}

LocalBound LocalBounds::box(const Aabb& boxWS) {
  ++queries_;
  PointState& p = impl_->P[0];
  p.isSegment = false;
  p.bmin = boxWS.min;
  p.bmax = boxWS.max;
  p.speed = 1.0;
  p.len = 0.0;
  return impl_->run();
}

}  // namespace sdfkit::eval
