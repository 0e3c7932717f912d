#pragma once
// One definition per op: the formula of every instruction of a Program, written once as a
// template over the scalar type T (float, double, Dual). Every evaluator is generated from it:
//  - the batch kernels (program.cpp: float and double, generic and AVX2 clones) run each
//    formula in one loop over a batch;
//  - analytic gradients are the same kernels instantiated with Dual (forward mode);
//  - the pointwise double path (primitiveAt, used by the local bounds of interval.cpp) calls
//    the primitive formulas on one point;
//  - the facts the other evaluators need (local bounds, pruning, rendered normals) are traits
//    of the formula (see "traits" below).
// The op -> formula table is visitOp() at the end of this file: the one switch over Op that
// names a formula, without a default, so an op without a formula does not compile. Everything
// else that depends on the op (in lib/eval and lib/render) goes through visitOp.
//
// Byte identity: each formula does exactly the operations, in the same order, of the kernel it
// replaced, and the files holding batch kernels are compiled with -ffp-contract=off and
// -fno-math-errno (lib/CMakeLists.txt), so float and double results are bitwise those of
// before and equal between the kernel clones. One exception on purpose: the pyramid's value below
// its base (y < 0) was corrected after the move (commit b8c5226; no example scene holds a
// pyramid, so the recorded scene hashes did not change). Keep it so: reordering an
// expression here changes output bytes of every scene that uses the op.
//
// Parameters: each formula is built from the op's parameter block (Program::params() at
// Instr::param, laid out by compile.cpp) and converts what it needs to T once, in its
// constructor; the call operator is the per-point work.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

#include "eval/dual.h"
#include "eval/noise.h"
#include "eval/program.h"

namespace sdfkit::eval::formula {

using std::abs;
using std::acos;
using std::atan2;
using std::cos;
using std::exp2;
using std::floor;
using std::log;
using std::log2;
using std::pow;
using std::sin;
using std::sqrt;

// ---- shared pieces --------------------------------------------------------------------------

/// Distance to the box |q| <= 0 from the componentwise offsets q = |p| - b (IQ sdBox).
template <typename T> inline T boxOffsets(T qx, T qy, T qz) {
  T mx = std::max(qx, T(0)), my = std::max(qy, T(0)), mz = std::max(qz, T(0));
  return sqrt(mx * mx + my * my + mz * mz) + std::min(std::max(qx, std::max(qy, qz)), T(0));
}
/// The 2D version: distance to the rectangle from its offsets (dx, dy). Used by the capped
/// cylinders, prisms and extrusions (IQ's "w = vec2(d2, |z| - h)" step).
template <typename T> inline T rectOffsets(T dx, T dy) {
  T mx = std::max(dx, T(0)), my = std::max(dy, T(0));
  return std::min(std::max(dx, dy), T(0)) + sqrt(mx * mx + my * my);
}
template <typename T> inline T signOf(T v) { return v > T(0) ? T(1) : v < T(0) ? T(-1) : T(0); }

/// A primitive's core set, for the local bounds of eval/interval.h: outside the set S the value
/// is f = dist(p, S) - r, with S inside the box [kmin, kmax]. A primitive that declares one
/// (a static core(params)) is bounded by LocalBounds; the others give the global bound.
struct CoreSet {
  Vec3 kmin{0.0}, kmax{0.0};
  double r = 0.0;
  double depth = 0.0;      ///< f >= -(r + depth) everywhere
  bool convex = true;      ///< S convex: f is convex, its maximum on a segment is at an end
  bool pointCore = false;  ///< S is the origin (sphere): exact directional bound
};

// ---- traits: what the other evaluators know of each op ----------------------------------------
// Every formula states, as static constexpr members, the facts about its op that the evaluators
// not generated from the formula itself need. They are read through visitOp (formulaTrait below),
// never by a switch over Op, and a formula lacking one does not compile:
//  - kBounder (every formula): how LocalBounds (eval/interval.cpp) bounds the op. None gives any
//    program holding the op the global bound (LocalBounds::complete() is false, and pruneForBox
//    leaves such a program whole); CoreSet requires a static core(params) (checked there).
//  - kAnalyticNormal (every formula): whether the renderer (render/sdf_tracer.cpp) may shade a
//    program holding the op with its analytic gradient, or takes footprint differences. Every op
//    has an analytic gradient; the flag keeps the choice the reference images were rendered with
//    (tests/data/scene-hashes.txt): setting it on an op changes the rendered bytes of every scene
//    holding it (smoother normals than a footprint difference, which filters detail finer than a
//    pixel: fractals, noise, dense lattices) and needs the hashes re-recorded.
//  - kPrune (binary formulas): which operand test lets pruneForBox (eval/prune.cpp) drop an
//    operand that cannot win in a box; Never keeps both. The registers an instruction reads and
//    writes follow from its kind in visitOp (as in the kernels), so liveness needs nothing more.

/// How LocalBounds bounds an op (kBounder).
enum class Bounder : uint8_t {
  None, CoreSet, Plane, Affine, Mirror, Scale, ClampAbove, BoxFloor, Min, Max, Subtract, SmoothMin, SmoothMax,
  SmoothSubtract
};
/// When pruneForBox may replace a binary op by one operand (kPrune).
enum class Prune : uint8_t { Never, Min, Max, Subtract, SmoothMin, SmoothMax, SmoothSubtract };

// ---- primitives: d = f(x, y, z) at the local point --------------------------------------------

template <typename T> struct Sphere {
  static constexpr Bounder kBounder = Bounder::CoreSet;
  static constexpr bool kAnalyticNormal = true;
  T r;
  explicit Sphere(const double* pr) : r(T(pr[0])) {}
  T operator()(T x, T y, T z) const { return sqrt(x * x + y * y + z * z) - r; }
  static CoreSet core(const double* pr) {
    CoreSet c;
    c.r = pr[0];
    c.pointCore = true;
    return c;
  }
};

/// Box (rounding 0) and round box (params: half extents, rounding).
template <typename T, bool Round> struct BoxT {
  static constexpr Bounder kBounder = Bounder::CoreSet;
  static constexpr bool kAnalyticNormal = true;
  T rr, bx, by, bz;
  explicit BoxT(const double* pr)
      : rr(Round ? T(pr[3]) : T(0)), bx(T(pr[0]) - rr), by(T(pr[1]) - rr), bz(T(pr[2]) - rr) {}
  T operator()(T x, T y, T z) const { return boxOffsets(abs(x) - bx, abs(y) - by, abs(z) - bz) - rr; }
  static CoreSet core(const double* pr) {
    CoreSet c;
    if (Round) {
      c.r = pr[3];
      c.kmax = glm::max(Vec3(pr[0], pr[1], pr[2]) - Vec3(pr[3]), Vec3(0.0));
      c.depth = std::min({c.kmax.x, c.kmax.y, c.kmax.z});
    } else {
      c.kmax = Vec3(pr[0], pr[1], pr[2]);
      c.depth = std::min({pr[0], pr[1], pr[2]});
    }
    c.kmin = -c.kmax;
    return c;
  }
};
template <typename T> using Box = BoxT<T, false>;
template <typename T> using RoundBox = BoxT<T, true>;

template <typename T> struct Torus {
  static constexpr Bounder kBounder = Bounder::CoreSet;
  static constexpr bool kAnalyticNormal = true;
  T R, r;
  explicit Torus(const double* pr) : R(T(pr[0])), r(T(pr[1])) {}
  T operator()(T x, T y, T z) const {
    T qx = sqrt(x * x + z * z) - R;
    return sqrt(qx * qx + y * y) - r;
  }
  static CoreSet core(const double* pr) {  // the core circle
    CoreSet c;
    c.r = pr[1];
    c.kmax = Vec3(pr[0], 0.0, pr[0]);
    c.kmin = -c.kmax;
    c.convex = false;
    return c;
  }
};

template <typename T> struct Capsule {
  static constexpr Bounder kBounder = Bounder::CoreSet;
  static constexpr bool kAnalyticNormal = true;
  T ax, ay, az, bax, bay, baz, inv, r;
  explicit Capsule(const double* pr)
      : ax(T(pr[0])), ay(T(pr[1])), az(T(pr[2])), bax(T(pr[3] - pr[0])), bay(T(pr[4] - pr[1])), baz(T(pr[5] - pr[2])) {
    const double len2 = (pr[3] - pr[0]) * (pr[3] - pr[0]) + (pr[4] - pr[1]) * (pr[4] - pr[1]) +
                        (pr[5] - pr[2]) * (pr[5] - pr[2]);
    inv = len2 > 0 ? T(1.0 / len2) : T(0);
    r = T(pr[6]);
  }
  T operator()(T x, T y, T z) const {
    T pax = x - ax, pay = y - ay, paz = z - az;
    T h = std::min(std::max((pax * bax + pay * bay + paz * baz) * inv, T(0)), T(1));
    T ex = pax - bax * h, ey = pay - bay * h, ez = paz - baz * h;
    return sqrt(ex * ex + ey * ey + ez * ez) - r;
  }
  static CoreSet core(const double* pr) {  // the segment ab
    CoreSet c;
    Vec3 a(pr[0], pr[1], pr[2]), b(pr[3], pr[4], pr[5]);
    c.kmin = glm::min(a, b);
    c.kmax = glm::max(a, b);
    c.r = pr[6];
    return c;
  }
};

template <typename T> struct Cylinder {
  static constexpr Bounder kBounder = Bounder::CoreSet;
  static constexpr bool kAnalyticNormal = true;
  T r, h;
  explicit Cylinder(const double* pr) : r(T(pr[0])), h(T(pr[1])) {}
  T operator()(T x, T y, T z) const { return rectOffsets(sqrt(x * x + z * z) - r, abs(y) - h); }
  static CoreSet core(const double* pr) {
    CoreSet c;
    c.kmax = Vec3(pr[0], pr[1], pr[0]);
    c.kmin = -c.kmax;
    c.depth = std::min(pr[0], pr[1]);
    return c;
  }
};

template <typename T> struct Plane {
  static constexpr Bounder kBounder = Bounder::Plane;
  static constexpr bool kAnalyticNormal = true;
  T nx, ny, nz, o;
  explicit Plane(const double* pr) : nx(T(pr[0])), ny(T(pr[1])), nz(T(pr[2])), o(T(pr[3])) {}
  T operator()(T x, T y, T z) const { return x * nx + y * ny + z * nz + o; }
};

/// Thickened gyroid sheet (params: k = 2 pi / period, 1 / (sqrt(3) k), thickness).
template <typename T> struct Gyroid {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T k, inv, th;
  explicit Gyroid(const double* pr) : k(T(pr[0])), inv(T(pr[1])), th(T(pr[2])) {}
  T operator()(T x, T y, T z) const {
    T sx = sin(k * x), cx = cos(k * x), sy = sin(k * y), cy = cos(k * y);
    T sz = sin(k * z), cz = cos(k * z);
    return abs(sx * cy + sy * cz + sz * cx) * inv - th;
  }
};

/// Thickened Schwarz P sheet (params as the gyroid).
template <typename T> struct SchwarzP {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T k, inv, th;
  explicit SchwarzP(const double* pr) : k(T(pr[0])), inv(T(pr[1])), th(T(pr[2])) {}
  T operator()(T x, T y, T z) const { return abs(cos(k * x) + cos(k * y) + cos(k * z)) * inv - th; }
};

template <typename T> struct BoxFrame {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T bx, by, bz, e;
  explicit BoxFrame(const double* pr) : bx(T(pr[0])), by(T(pr[1])), bz(T(pr[2])), e(T(pr[3])) {}
  T operator()(T x, T y, T z) const {
    T px = abs(x) - bx, py = abs(y) - by, pz = abs(z) - bz;
    T qx = abs(px + e) - e, qy = abs(py + e) - e, qz = abs(pz + e) - e;
    return std::min(std::min(boxOffsets(px, qy, qz), boxOffsets(qx, py, qz)), boxOffsets(qx, qy, pz));
  }
};

/// Capped torus in the xy plane (params: sin and cos of the half aperture, R, r).
template <typename T> struct CappedTorus {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T scx, scy, ra, rb;
  explicit CappedTorus(const double* pr) : scx(T(pr[0])), scy(T(pr[1])), ra(T(pr[2])), rb(T(pr[3])) {}
  T operator()(T x, T y, T z) const {
    T px = abs(x), py = y, pz = z;
    T k = (scy * px > scx * py) ? px * scx + py * scy : sqrt(px * px + py * py);
    T q = px * px + py * py + pz * pz + ra * ra - T(2) * ra * k;
    return sqrt(std::max(q, T(0))) - rb;
  }
};

template <typename T> struct Link {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T le, r1, r2;
  explicit Link(const double* pr) : le(T(pr[0])), r1(T(pr[1])), r2(T(pr[2])) {}
  T operator()(T x, T y, T z) const {
    T qy = std::max(abs(y) - le, T(0));
    T a = sqrt(x * x + qy * qy) - r1;
    return sqrt(a * a + z * z) - r2;
  }
};

template <typename T> struct InfiniteCylinder {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T r;
  explicit InfiniteCylinder(const double* pr) : r(T(pr[0])) {}
  T operator()(T x, T y, T z) const { return sqrt(x * x + z * z) - r; }
};

template <typename T> struct RoundedCylinder {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T r, rb, h;
  explicit RoundedCylinder(const double* pr) : r(T(pr[0])), rb(T(pr[1])), h(T(pr[2])) {}
  T operator()(T x, T y, T z) const { return rectOffsets(sqrt(x * x + z * z) - r + rb, abs(y) - h + rb) - rb; }
};

/// Capped cone (params: half height, bottom radius, top radius).
template <typename T> struct Cone {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T h, r1, r2, k2x, k2y, invk2;
  explicit Cone(const double* pr)
      : h(T(pr[0])), r1(T(pr[1])), r2(T(pr[2])), k2x(r2 - r1), k2y(T(2) * h),
        invk2(T(1.0 / ((pr[2] - pr[1]) * (pr[2] - pr[1]) + 4 * pr[0] * pr[0]))) {}
  T operator()(T x, T y, T z) const {
    T qx = sqrt(x * x + z * z), qy = y;
    T cax = qx - std::min(qx, qy < T(0) ? r1 : r2), cay = abs(qy) - h;
    T t = std::min(std::max(((r2 - qx) * k2x + (h - qy) * k2y) * invk2, T(0)), T(1));
    T cbx = qx - r2 + k2x * t, cby = qy - h + k2y * t;
    T s = (cbx < T(0) && cay < T(0)) ? T(-1) : T(1);
    return s * sqrt(std::min(cax * cax + cay * cay, cbx * cbx + cby * cby));
  }
};

/// Round cone (params: r1, r2, height, and the slope terms b, a of compile.cpp).
template <typename T> struct RoundCone {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T r1, r2, h, bb, aa;
  explicit RoundCone(const double* pr) : r1(T(pr[0])), r2(T(pr[1])), h(T(pr[2])), bb(T(pr[3])), aa(T(pr[4])) {}
  T operator()(T x, T y, T z) const {
    T qx = sqrt(x * x + z * z), qy = y;
    T k = -qx * bb + qy * aa;
    if (k < T(0)) return sqrt(qx * qx + qy * qy) - r1;
    if (k > aa * h) return sqrt(qx * qx + (qy - h) * (qy - h)) - r2;
    return qx * aa + qy * bb - r1;
  }
};

template <typename T> struct HexPrism {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T kx, ky, kz, hx, hy;
  explicit HexPrism(const double* pr)
      : kx(T(-0.8660254037844386)), ky(T(0.5)), kz(T(0.5773502691896258)), hx(T(pr[0])), hy(T(pr[1])) {}
  T operator()(T x, T y, T z) const {
    T px = abs(x), py = abs(y), pz = abs(z);
    T m = T(2) * std::min(kx * px + ky * py, T(0));
    px = px - m * kx;
    py = py - m * ky;
    T cx = std::min(std::max(px, -kz * hx), kz * hx);
    T ex = px - cx, ey = py - hx;
    return rectOffsets(sqrt(ex * ex + ey * ey) * signOf(ey), pz - hy);
  }
};

template <typename T> struct TriPrism {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T hx, hy;
  explicit TriPrism(const double* pr) : hx(T(pr[0])), hy(T(pr[1])) {}
  T operator()(T x, T y, T z) const {
    return std::max(abs(z) - hy, std::max(abs(x) * T(0.8660254037844386) + y * T(0.5), -y) - hx * T(0.5));
  }
};

/// Pyramid with a unit square base at y = 0 (param: height).
template <typename T> struct Pyramid {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T h, m2;
  explicit Pyramid(const double* pr) : h(T(pr[0])), m2(T(pr[0] * pr[0] + 0.25)) {}
  T operator()(T x, T y, T z) const {
    if (y < T(0)) {
      // Below the base the nearest point is on the base square (the pyramid lies in the prism
      // over it). IQ's formula measures the slanted faces' planes there, which overshoots the
      // distance just below the base (up to 0.17 for height 1.2; tests/eval/conformance_test.cpp).
      T bx = std::max(abs(x) - T(0.5), T(0)), bz = std::max(abs(z) - T(0.5), T(0));
      return sqrt(bx * bx + y * y + bz * bz);
    }
    T px = abs(x), pz = abs(z), py = y;
    if (pz > px) std::swap(px, pz);
    px = px - T(0.5);
    pz = pz - T(0.5);
    T qx = pz, qy = h * py - T(0.5) * px, qz = h * px + T(0.5) * py;
    T s = std::max(-qx, T(0));
    T t = std::min(std::max((qy - T(0.5) * pz) / (m2 + T(0.25)), T(0)), T(1));
    T a = m2 * (qx + s) * (qx + s) + qy * qy;
    T b2 = m2 * (qx + T(0.5) * t) * (qx + T(0.5) * t) + (qy - m2 * t) * (qy - m2 * t);
    T d2 = std::min(qy, -qx * m2 - qy * T(0.5)) > T(0) ? T(0) : std::min(a, b2);
    T f = sqrt((d2 + qz * qz) / m2) * signOf(std::max(qz, -py));
    // IQ's interior value measures the slanted faces only: the base (y = 0) bounds it too
    return f > T(0) ? f : std::max(f, -py);
  }
};

template <typename T> struct Octahedron {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T s;
  explicit Octahedron(const double* pr) : s(T(pr[0])) {}
  T operator()(T x, T y, T z) const {
    T px = abs(x), py = abs(y), pz = abs(z);
    T m = px + py + pz - s;
    T qx, qy, qz;
    if (T(3) * px < m) { qx = px; qy = py; qz = pz; }
    else if (T(3) * py < m) { qx = py; qy = pz; qz = px; }
    else if (T(3) * pz < m) { qx = pz; qy = px; qz = py; }
    else return m * T(0.5773502691896258);
    T k = std::min(std::max(T(0.5) * (qz - qy + s), T(0)), s);
    T ey = qy - s + k, ez = qz - k;
    return sqrt(qx * qx + ey * ey + ez * ez);
  }
};

/// Rhombus (params: half diagonals la (x), lb (z), half height (y), rounding).
template <typename T> struct Rhombus {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T la, lb, h, ra, inv;
  explicit Rhombus(const double* pr)
      : la(T(pr[0])), lb(T(pr[1])), h(T(pr[2])), ra(T(pr[3])), inv(T(1.0 / (pr[0] * pr[0] + pr[1] * pr[1]))) {}
  T operator()(T x, T y, T z) const {
    T px = abs(x), py = abs(y), pz = abs(z);
    T f = std::min(std::max((la * (la - T(2) * px) - lb * (lb - T(2) * pz)) * inv, T(-1)), T(1));
    T ex = px - T(0.5) * la * (T(1) - f), ez = pz - T(0.5) * lb * (T(1) + f);
    T sv = px * lb + pz * la - la * lb;
    return rectOffsets(sqrt(ex * ex + ez * ez) * signOf(sv) - ra, py - h);
  }
};

/// (|p / r| - 1) min(r): the notes' non-uniform scale correction applied to the unit sphere.
/// IQ's k0 (k0 - 1) / k1 is closer to the distance but overshoots (slope 1.7 measured).
template <typename T> struct Ellipsoid {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T ix, iy, iz, rmin;
  explicit Ellipsoid(const double* pr) : ix(T(1 / pr[0])), iy(T(1 / pr[1])), iz(T(1 / pr[2])), rmin(T(pr[3])) {}
  T operator()(T x, T y, T z) const {
    T ax = x * ix, ay = y * iy, az = z * iz;
    return (sqrt(ax * ax + ay * ay + az * az) - T(1)) * rmin;
  }
};

/// Mandelbulb distance estimator (params: power, iterations, bailout).
template <typename T> struct Mandelbulb {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  double power;
  int iters;
  T bail, tiny;
  // bailout nudged up so that points projected onto the |p| = 2 sphere (below) iterate
  // consistently instead of sitting on the escape test's razor edge
  explicit Mandelbulb(const double* pr) : power(pr[0]), iters(int(pr[1])), bail(T(pr[2] * (1 + 1e-9))), tiny(T(1e-20)) {}
  T operator()(T x, T y, T z) const {
    // The set lies in the ball |p| <= 2. Beyond it, estimate at the projection p' onto the
    // ball (non-expansive, so DE(p') <= dist(p', set) <= dist(p, set)) and take the max with
    // |p| - 2: the bare estimator grows like r log r far away and would overshoot.
    T r0 = sqrt(x * x + y * y + z * z);
    T cx = x, cy = y, cz = z;
    if (r0 > T(2)) {
      T f = T(2) / r0;
      cx = cx * f; cy = cy * f; cz = cz * f;
    }
    T wx = cx, wy = cy, wz = cz;
    T dr(1), r = sqrt(wx * wx + wy * wy + wz * wz);
    for (int it = 0; it < iters && r <= bail; ++it) {
      T rs = std::max(r, tiny);
      T th = acos(std::min(std::max(wz / rs, T(-1)), T(1))) * T(power);
      T ph = atan2(wy, wx) * T(power);
      dr = pow(rs, power - 1.0) * T(power) * dr + T(1);
      T zr = pow(rs, power);
      wx = zr * sin(th) * cos(ph) + cx;
      wy = zr * sin(th) * sin(ph) + cy;
      wz = zr * cos(th) + cz;
      r = sqrt(wx * wx + wy * wy + wz * wz);
    }
    T rs = std::max(r, tiny);
    // 0.5 log(r) r / dr, halved again: the estimator is not Lipschitz-1 (slope 1.7 measured
    // across the escape-count seams); the factor is checked by tests/eval/catalogue_test.cpp
    // The estimator measures the exterior only: interior values are clamped to -1e-4 (sign only).
    return std::max(std::max(T(0.25) * log(rs) * rs / dr, T(-1e-4)), r0 - T(2));
  }
};

/// Menger sponge (params: iterations, half size).
template <typename T> struct Menger {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  int iters;
  T hs, inv;
  explicit Menger(const double* pr) : iters(int(pr[0])), hs(T(pr[1])), inv(T(1.0 / pr[1])) {}
  T operator()(T x, T y, T z) const {
    T p[3] = {x * inv, y * inv, z * inv};
    T dist = boxOffsets(abs(p[0]) - T(1), abs(p[1]) - T(1), abs(p[2]) - T(1));
    double s = 1.0;
    for (int m = 0; m < iters; ++m) {
      T r[3];
      for (int c = 0; c < 3; ++c) {
        T ps = p[c] * T(s);
        T a = ps - T(2) * floor(ps * T(0.5)) - T(1);
        r[c] = abs(T(1) - T(3) * abs(a));
      }
      s *= 3.0;
      T da = std::max(r[0], r[1]), db = std::max(r[1], r[2]), dc = std::max(r[2], r[0]);
      T c = (std::min(da, std::min(db, dc)) - T(1)) * T(1.0 / s);
      dist = std::max(dist, c);
    }
    return dist * hs;
  }
};

// 2D primitives: read x and y only (an infinite prism along z in 3D).
template <typename T> struct Circle {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T r;
  explicit Circle(const double* pr) : r(T(pr[0])) {}
  T operator()(T x, T y, T) const { return sqrt(x * x + y * y) - r; }
};

template <typename T> struct Rect {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T bx, by;
  explicit Rect(const double* pr) : bx(T(pr[0])), by(T(pr[1])) {}
  T operator()(T x, T y, T) const { return rectOffsets(abs(x) - bx, abs(y) - by); }
};

/// Simple polygon (params: vertex count, then x, y per vertex): distance to the nearest edge,
/// negative inside (crossing-number parity).
template <typename T> struct Polygon {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  int nv;
  const double* v;
  explicit Polygon(const double* pr) : nv(int(pr[0])), v(pr + 1) {}
  T operator()(T px, T py, T) const {
    T w0x = px - T(v[0]), w0y = py - T(v[1]);
    T dd = w0x * w0x + w0y * w0y;
    bool inside = false;
    for (int a = 0, b2 = nv - 1; a < nv; b2 = a, ++a) {
      T ex = T(v[2 * b2] - v[2 * a]), ey = T(v[2 * b2 + 1] - v[2 * a + 1]);
      T wx = px - T(v[2 * a]), wy = py - T(v[2 * a + 1]);
      T ee = ex * ex + ey * ey;
      T t = std::min(std::max((wx * ex + wy * ey) / ee, T(0)), T(1));
      T bx = wx - ex * t, by = wy - ey * t;
      dd = std::min(dd, bx * bx + by * by);
      bool c1 = py >= T(v[2 * a + 1]), c2 = py < T(v[2 * b2 + 1]), c3 = ex * wy > ey * wx;
      if ((c1 && c2 && c3) || (!c1 && !c2 && !c3)) inside = !inside;
    }
    return inside ? -sqrt(dd) : sqrt(dd);
  }
};

/// A custom node (sdf/custom.h). Not a per-point formula: the batch kernels call the function
/// once per batch (program.cpp, Kernel::custom); the call operator, which only the pointwise
/// evaluator could reach, gives NaN. No local bound (its box and Lipschitz bound are the
/// program's global bound) and footprint normals (no Dual path through user code).
template <typename T> struct Custom {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  explicit Custom(const double*) {}
  T operator()(T, T, T) const { return T(std::numeric_limits<double>::quiet_NaN()); }
};

// ---- point ops: (ox, oy, oz) = g(x, y, z) ------------------------------------------------------

template <typename T> struct Point {
  T x, y, z;
};

/// p' = p + t (params as Affine: 9 matrix entries, then t).
template <typename T> struct Translate {
  static constexpr Bounder kBounder = Bounder::Affine;
  static constexpr bool kAnalyticNormal = true;
  T tx, ty, tz;
  explicit Translate(const double* pr) : tx(T(pr[9])), ty(T(pr[10])), tz(T(pr[11])) {}
  Point<T> operator()(T x, T y, T z) const { return {x + tx, y + ty, z + tz}; }
};

/// p' = M p + t (params: M row-major, then t).
template <typename T> struct Affine {
  static constexpr Bounder kBounder = Bounder::Affine;
  static constexpr bool kAnalyticNormal = true;
  T m00, m01, m02, m10, m11, m12, m20, m21, m22, tx, ty, tz;
  explicit Affine(const double* pr)
      : m00(T(pr[0])), m01(T(pr[1])), m02(T(pr[2])), m10(T(pr[3])), m11(T(pr[4])), m12(T(pr[5])), m20(T(pr[6])),
        m21(T(pr[7])), m22(T(pr[8])), tx(T(pr[9])), ty(T(pr[10])), tz(T(pr[11])) {}
  Point<T> operator()(T a, T b, T c) const { return apply(a, b, c, m00, m01, m02, m10, m11, m12, m20, m21, m22, tx, ty, tz); }
  /// The formula on scalars: the batch kernel calls it with the matrix in local constants (GCC
  /// keeps twelve locals in registers in the AVX2 clone, but spills the members of `*this`).
  [[gnu::always_inline]] static Point<T> apply(T a, T b, T c, T m00, T m01, T m02, T m10, T m11, T m12, T m20, T m21,
                                               T m22, T tx, T ty, T tz) {
    return {m00 * a + m01 * b + m02 * c + tx, m10 * a + m11 * b + m12 * c + ty, m20 * a + m21 * b + m22 * c + tz};
  }
};

/// Dihedral fold around y into the wedge 0 <= angle <= pi / n (param: sector angle 2 pi / n).
template <typename T> struct PolarFold {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  double sector;
  explicit PolarFold(const double* pr) : sector(pr[0]) {}
  Point<T> operator()(T x, T y, T z) const {
    T r = sqrt(x * x + z * z);
    T a = atan2(z, x);
    a = abs(a - T(sector * std::round(val(a) / sector)));
    return {r * cos(a), y, r * sin(a)};
  }
};

/// p' = p - clamp(p, -h, h) (params: h).
template <typename T> struct Elongate {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T hx, hy, hz;
  explicit Elongate(const double* pr) : hx(T(pr[0])), hy(T(pr[1])), hz(T(pr[2])) {}
  Point<T> operator()(T x, T y, T z) const {
    return {x - std::min(std::max(x, -hx), hx), y - std::min(std::max(y, -hy), hy), z - std::min(std::max(z, -hz), hz)};
  }
};

/// Twist: rotate (x, z) by -k y; bend: rotate (x, y) by -k x (IQ opTwist, opCheapBend). The
/// point is first clamped radially to the cylinder of radius R holding the child, which bounds
/// the map's Jacobian (ClampCylinder restores the outside). Params: k, R.
template <typename T, bool Twist> struct TwistBend {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T k, R;
  explicit TwistBend(const double* pr) : k(T(pr[0])), R(T(pr[1])) {}
  Point<T> operator()(T x, T y, T z) const {
    T u = x, v = Twist ? z : y, w = Twist ? y : z;
    T r = sqrt(u * u + v * v);
    if (r > R) {
      T f = R / r;
      u = u * f;
      v = v * f;
    }
    T ang = k * (Twist ? w : u);
    T c = cos(ang), sn = sin(ang);
    T ru = c * u + sn * v, rv = -sn * u + c * v;
    if (Twist) return {ru, w, rv};
    return {ru, rv, w};
  }
};
template <typename T> using Twist = TwistBend<T, true>;
template <typename T> using Bend = TwistBend<T, false>;

/// p' = (|p.xz| - o, p.y, 0) (param: o).
template <typename T> struct Revolve {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T o;
  explicit Revolve(const double* pr) : o(T(pr[0])) {}
  Point<T> operator()(T x, T y, T z) const { return {sqrt(x * x + z * z) - o, y, T(0)}; }
};

/// p' = p + A fbm3(w p) (params: A, w, octaves, lacunarity, gain, seed).
template <typename T> struct Warp {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T A, w;
  int oct, seed;
  double lac, gain;
  explicit Warp(const double* pr) : A(T(pr[0])), w(T(pr[1])), oct(int(pr[2])), seed(int(pr[5])), lac(pr[3]), gain(pr[4]) {}
  Point<T> operator()(T x, T y, T z) const {
    T sx = x * w, sy = y * w, sz = z * w;
    return {x + A * noise::fbm(sx, sy, sz, oct, lac, gain, seed), y + A * noise::fbm(sx, sy, sz, oct, lac, gain, seed + 101),
            z + A * noise::fbm(sx, sy, sz, oct, lac, gain, seed + 202)};
  }
};

// ---- axis ops: each coordinate folded on its own (p'.axis = g_axis(p.axis)) -------------------

/// p'.axis = |p.axis| for the axes in the mask (param: mask).
template <typename T> struct Mirror {
  static constexpr Bounder kBounder = Bounder::Mirror;
  static constexpr bool kAnalyticNormal = true;
  unsigned mask;
  explicit Mirror(const double* pr) : mask(static_cast<unsigned>(pr[0])) {}
  struct Axis {
    bool identity;
    T operator()(T s) const { return abs(s); }
  };
  Axis axis(int a) const { return {!(mask & (1u << a))}; }
};

/// The cell (or neighbour cell) of a lattice: p'.axis = p.axis - s c, c = round(p.axis / s),
/// optionally limited to |c| <= limit and mirrored in odd cells. Params: spacing (3), limit
/// (3, < 0 = none), neighbour bits, mirrored.
template <typename T> struct RepeatCell {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  const double* pr;
  explicit RepeatCell(const double* p) : pr(p) {}
  struct Axis {
    bool identity;
    double sp, lim;
    T tsp;
    bool shift, mirrored;
    T operator()(T s) const {
      double u = val(s) / sp;
      double c = std::round(u);
      if (shift) c += (u - c >= 0) ? 1.0 : -1.0;
      if (lim >= 0) c = std::min(std::max(c, -lim), lim);
      T q = s - tsp * T(c);
      if (mirrored && std::fmod(std::abs(c), 2.0) == 1.0) q = -q;
      return q;
    }
  };
  Axis axis(int a) const {
    return {false, pr[a], pr[3 + a], T(pr[a]), ((unsigned(pr[6]) >> a) & 1u) != 0, pr[7] != 0};
  }
};

// ---- value ops: d' = g(d) or g(d, x, y, z) --------------------------------------------------------

template <typename T> struct Scale {
  static constexpr Bounder kBounder = Bounder::Scale;
  static constexpr bool kAnalyticNormal = true;
  T s;
  explicit Scale(const double* pr) : s(T(pr[0])) {}
  T operator()(T d) const { return d * s; }
};

/// Rounding: d - r.
template <typename T> struct Offset {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T r;
  explicit Offset(const double* pr) : r(T(pr[0])) {}
  T operator()(T d) const { return d - r; }
};

template <typename T> struct Onion {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T t;
  explicit Onion(const double* pr) : t(T(pr[0])) {}
  T operator()(T d) const { return abs(d) - t; }
};

/// min(d, c): the clamp of plain repetition at half the smallest spacing.
template <typename T> struct ClampAbove {
  static constexpr Bounder kBounder = Bounder::ClampAbove;
  static constexpr bool kAnalyticNormal = false;
  T c;
  explicit ClampAbove(const double* pr) : c(T(pr[0])) {}
  T operator()(T d) const { return std::min(d, c); }
};

/// Extrusion of the 2D value along z by half height h.
template <typename T> struct Extrude {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T h;
  explicit Extrude(const double* pr) : h(T(pr[0])) {}
  T operator()(T d, T, T, T z) const { return rectOffsets(d, abs(z) - h); }
};

template <typename T> struct DisplaceSine {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T A, w;
  explicit DisplaceSine(const double* pr) : A(T(pr[0])), w(T(pr[1])) {}
  T operator()(T d, T x, T y, T z) const { return d + A * sin(w * x) * sin(w * y) * sin(w * z); }
};

template <typename T> struct DisplaceNoise {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T A, w;
  int oct, seed;
  double lac, gain;
  explicit DisplaceNoise(const double* pr)
      : A(T(pr[0])), w(T(pr[1])), oct(int(pr[2])), seed(int(pr[5])), lac(pr[3]), gain(pr[4]) {}
  T operator()(T d, T x, T y, T z) const { return d + A * noise::fbm(x * w, y * w, z * w, oct, lac, gain, seed); }
};

/// max(d, |p.(x, z or y)| - R): restores the outside of a twist or bend (params: R, around y).
template <typename T> struct ClampCylinder {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  T R;
  bool aroundY;  // else around z
  explicit ClampCylinder(const double* pr) : R(T(pr[0])), aroundY(pr[1] == 1.0) {}
  T operator()(T d, T x, T y, T z) const {
    T v = aroundY ? z : y;
    return std::max(d, sqrt(x * x + v * v) - R);
  }
};

/// max(d, box(p - c)) (params: centre, half extents): floors a bound by its box distance.
template <typename T> struct BoxFloor {
  static constexpr Bounder kBounder = Bounder::BoxFloor;
  static constexpr bool kAnalyticNormal = false;
  T cx, cy, cz, bx, by, bz;
  explicit BoxFloor(const double* pr)
      : cx(T(pr[0])), cy(T(pr[1])), cz(T(pr[2])), bx(T(pr[3])), by(T(pr[4])), bz(T(pr[5])) {}
  T operator()(T d, T x, T y, T z) const {
    return std::max(d, boxOffsets(abs(x - cx) - bx, abs(y - cy) - by, abs(z - cz) - bz));
  }
};

// ---- binary ops: d = op(a, b) --------------------------------------------------------------------
// Each also says which operand's material wins (takeB; the difference keeps a's material where
// b is the void, material 0).

template <typename T> struct Min {
  static constexpr Bounder kBounder = Bounder::Min;
  static constexpr bool kAnalyticNormal = true;
  static constexpr Prune kPrune = Prune::Min;
  explicit Min(const double*) {}
  static constexpr bool kSubtract = false;
  T operator()(T a, T b) const { return std::min(a, b); }
  static bool takeB(T a, T b) { return b < a; }
};
template <typename T> struct Max {
  static constexpr Bounder kBounder = Bounder::Max;
  static constexpr bool kAnalyticNormal = true;
  static constexpr Prune kPrune = Prune::Max;
  explicit Max(const double*) {}
  static constexpr bool kSubtract = false;
  T operator()(T a, T b) const { return std::max(a, b); }
  static bool takeB(T a, T b) { return b > a; }
};
template <typename T> struct Subtract {
  static constexpr Bounder kBounder = Bounder::Subtract;
  static constexpr bool kAnalyticNormal = true;
  static constexpr Prune kPrune = Prune::Subtract;
  explicit Subtract(const double*) {}
  static constexpr bool kSubtract = true;
  T operator()(T a, T b) const { return std::max(a, -b); }
  static bool takeB(T a, T b) { return -b > a; }
};
template <typename T> struct Xor {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  static constexpr Prune kPrune = Prune::Never;
  explicit Xor(const double*) {}
  static constexpr bool kSubtract = false;
  T operator()(T a, T b) const { return std::max(std::min(a, b), -std::max(a, b)); }
  static bool takeB(T a, T b) { return abs(b) < abs(a); }
};

/// hg_sdf fOpUnionChamfer: min(min(a, b), (a + b - r) sqrt(1/2)); intersection = -union(-a, -b);
/// difference = intersection(a, -b). Param: r. Sg: sign applied to both operands, Sb: extra sign of b.
template <typename T, int Sg, int Sb> struct ChamferT {
  static constexpr Bounder kBounder = Bounder::None;
  static constexpr bool kAnalyticNormal = false;
  static constexpr Prune kPrune = Prune::Never;
  static constexpr bool kSubtract = Sb < 0;
  T r, h, sg, sb;
  explicit ChamferT(const double* pr) : r(T(pr[0])), h(T(std::sqrt(0.5))), sg(T(Sg)), sb(T(Sb)) {}
  /// The operands as the union sees them.
  std::pair<T, T> operands(T a, T b) const { return {sg * a, sg * sb * b}; }
  T operator()(T av, T bv) const { return sg * std::min(std::min(av, bv), (av + bv - r) * h); }
};
template <typename T> using ChamferMin = ChamferT<T, 1, 1>;
template <typename T> using ChamferMax = ChamferT<T, -1, 1>;
template <typename T> using ChamferSubtract = ChamferT<T, -1, -1>;

/// A smooth blend's value and the weight h of operand a in it (materials blend with h too).
template <typename T> struct Blended {
  T value, h;
};

/// Smooth blends. polynomial: smin(a, b) = mix(b, a, h) - k h (1 - h), h = clamp(0.5 + 0.5 (b - a) / k, 0, 1);
/// exponential: smin(a, b) = -k log2(2^(-a/k) + 2^(-b/k)), h = 2^(-a/k) / (2^(-a/k) + 2^(-b/k)).
/// smax(a, b) = -smin(-a, -b); smooth difference = smax(a, -b). Param: k.
template <typename T, bool Expo, int Sg, int Sb> struct SmoothT {
  // the walker and the pruning know the polynomial blends only
  static constexpr Bounder kBounder =
      Expo ? Bounder::None : (Sg > 0 ? Bounder::SmoothMin : (Sb > 0 ? Bounder::SmoothMax : Bounder::SmoothSubtract));
  static constexpr bool kAnalyticNormal = !Expo;
  static constexpr Prune kPrune =
      Expo ? Prune::Never : (Sg > 0 ? Prune::SmoothMin : (Sb > 0 ? Prune::SmoothMax : Prune::SmoothSubtract));
  static constexpr bool kSubtract = Sb < 0;
  T k, invk, sg, sb;
  explicit SmoothT(const double* pr) : k(T(pr[0])), invk(T(1.0 / pr[0])), sg(T(Sg)), sb(T(Sb)) {}
  Blended<T> operator()(T a, T b) const {
    T av = sg * a, bv = sg * sb * b;
    T h, r;
    if constexpr (Expo) {
      T m = std::min(av, bv);
      T ea = exp2(-(av - m) * invk), eb = exp2(-(bv - m) * invk);
      h = ea / (ea + eb);
      r = m - k * log2(ea + eb);
    } else {
      h = std::min(std::max(T(0.5) + T(0.5) * (bv - av) * invk, T(0)), T(1));
      r = bv + (av - bv) * h - k * h * (T(1) - h);
    }
    return {sg * r, h};
  }
};
template <typename T> using SmoothMin = SmoothT<T, false, 1, 1>;
template <typename T> using SmoothMax = SmoothT<T, false, -1, 1>;
template <typename T> using SmoothSubtract = SmoothT<T, false, -1, -1>;
template <typename T> using ExpMin = SmoothT<T, true, 1, 1>;
template <typename T> using ExpMax = SmoothT<T, true, -1, 1>;
template <typename T> using ExpSubtract = SmoothT<T, true, -1, -1>;

}  // namespace sdfkit::eval::formula

namespace sdfkit::eval {

/// The op -> formula table. Calls the visitor's member template for the op's kind with the
/// op's formula (a template over the scalar type):
///   primitive<F>()  d = F(x, y, z)          pointOp<F>()  p' = F(p)
///   axisOp<F>()     p'.axis = F.axis(a)(p.axis)
///   valueOp<F>()    d = F(d)                valuePointOp<F>()  d = F(d, x, y, z)
///   select<F>()     min / max / difference / xor
///   chamfer<F>()    chamfer blends          blend<F>()    smooth and exponential blends
/// Every member returns the same type, which visitOp returns. No default: a new Op must be
/// given its formula here, or nothing compiles.
template <typename V> [[gnu::always_inline]] inline decltype(auto) visitOp(Op op, V&& v) {
  namespace f = formula;
  switch (op) {
    case Op::Sphere: return v.template primitive<f::Sphere>();
    case Op::Box: return v.template primitive<f::Box>();
    case Op::RoundBox: return v.template primitive<f::RoundBox>();
    case Op::Torus: return v.template primitive<f::Torus>();
    case Op::Capsule: return v.template primitive<f::Capsule>();
    case Op::Cylinder: return v.template primitive<f::Cylinder>();
    case Op::Plane: return v.template primitive<f::Plane>();
    case Op::Gyroid: return v.template primitive<f::Gyroid>();
    case Op::SchwarzP: return v.template primitive<f::SchwarzP>();
    case Op::BoxFrame: return v.template primitive<f::BoxFrame>();
    case Op::CappedTorus: return v.template primitive<f::CappedTorus>();
    case Op::Link: return v.template primitive<f::Link>();
    case Op::InfiniteCylinder: return v.template primitive<f::InfiniteCylinder>();
    case Op::RoundedCylinder: return v.template primitive<f::RoundedCylinder>();
    case Op::Cone: return v.template primitive<f::Cone>();
    case Op::RoundCone: return v.template primitive<f::RoundCone>();
    case Op::HexPrism: return v.template primitive<f::HexPrism>();
    case Op::TriPrism: return v.template primitive<f::TriPrism>();
    case Op::Pyramid: return v.template primitive<f::Pyramid>();
    case Op::Octahedron: return v.template primitive<f::Octahedron>();
    case Op::Rhombus: return v.template primitive<f::Rhombus>();
    case Op::Ellipsoid: return v.template primitive<f::Ellipsoid>();
    case Op::Mandelbulb: return v.template primitive<f::Mandelbulb>();
    case Op::Menger: return v.template primitive<f::Menger>();
    case Op::Circle: return v.template primitive<f::Circle>();
    case Op::Rect: return v.template primitive<f::Rect>();
    case Op::Polygon: return v.template primitive<f::Polygon>();
    case Op::Custom: return v.template primitive<f::Custom>();
    case Op::Affine: return v.template pointOp<f::Affine>();
    case Op::Translate: return v.template pointOp<f::Translate>();
    case Op::Mirror: return v.template axisOp<f::Mirror>();
    case Op::RepeatCell: return v.template axisOp<f::RepeatCell>();
    case Op::PolarFold: return v.template pointOp<f::PolarFold>();
    case Op::Elongate: return v.template pointOp<f::Elongate>();
    case Op::Twist: return v.template pointOp<f::Twist>();
    case Op::Bend: return v.template pointOp<f::Bend>();
    case Op::Revolve: return v.template pointOp<f::Revolve>();
    case Op::Warp: return v.template pointOp<f::Warp>();
    case Op::Scale: return v.template valueOp<f::Scale>();
    case Op::Offset: return v.template valueOp<f::Offset>();
    case Op::Onion: return v.template valueOp<f::Onion>();
    case Op::Extrude: return v.template valuePointOp<f::Extrude>();
    case Op::DisplaceSine: return v.template valuePointOp<f::DisplaceSine>();
    case Op::DisplaceNoise: return v.template valuePointOp<f::DisplaceNoise>();
    case Op::ClampCylinder: return v.template valuePointOp<f::ClampCylinder>();
    case Op::BoxFloor: return v.template valuePointOp<f::BoxFloor>();
    case Op::ClampAbove: return v.template valueOp<f::ClampAbove>();
    case Op::Min: return v.template select<f::Min>();
    case Op::Max: return v.template select<f::Max>();
    case Op::Subtract: return v.template select<f::Subtract>();
    case Op::Xor: return v.template select<f::Xor>();
    case Op::SmoothMin: return v.template blend<f::SmoothMin>();
    case Op::SmoothMax: return v.template blend<f::SmoothMax>();
    case Op::SmoothSubtract: return v.template blend<f::SmoothSubtract>();
    case Op::ExpMin: return v.template blend<f::ExpMin>();
    case Op::ExpMax: return v.template blend<f::ExpMax>();
    case Op::ExpSubtract: return v.template blend<f::ExpSubtract>();
    case Op::ChamferMin: return v.template chamfer<f::ChamferMin>();
    case Op::ChamferMax: return v.template chamfer<f::ChamferMax>();
    case Op::ChamferSubtract: return v.template chamfer<f::ChamferSubtract>();
  }
  __builtin_unreachable();  // an Op value outside the enum
}

namespace detail {
/// Gives every kind of visitOp the same member: R::of<F>() for the op's formula F.
template <typename R> struct EveryKind {
  template <template <typename> class F> static constexpr auto primitive() { return R::template of<F>(); }
  template <template <typename> class F> static constexpr auto pointOp() { return R::template of<F>(); }
  template <template <typename> class F> static constexpr auto axisOp() { return R::template of<F>(); }
  template <template <typename> class F> static constexpr auto valueOp() { return R::template of<F>(); }
  template <template <typename> class F> static constexpr auto valuePointOp() { return R::template of<F>(); }
  template <template <typename> class F> static constexpr auto select() { return R::template of<F>(); }
  template <template <typename> class F> static constexpr auto blend() { return R::template of<F>(); }
  template <template <typename> class F> static constexpr auto chamfer() { return R::template of<F>(); }
};
struct BounderTrait {
  template <template <typename> class F> static constexpr formula::Bounder of() { return F<double>::kBounder; }
};
struct AnalyticNormalTrait {
  template <template <typename> class F> static constexpr bool of() { return F<double>::kAnalyticNormal; }
};
}  // namespace detail

/// A trait of op's formula, whatever the op's kind: R::of<F>() (see detail::BounderTrait).
template <typename R> inline auto formulaTrait(Op op) { return visitOp(op, detail::EveryKind<R>{}); }
/// The formula's kBounder: how LocalBounds bounds `op`.
inline formula::Bounder bounderOf(Op op) { return formulaTrait<detail::BounderTrait>(op); }
/// The formula's kAnalyticNormal: whether rendered normals of a program holding `op` may come from
/// its analytic gradient.
inline bool analyticNormalOf(Op op) { return formulaTrait<detail::AnalyticNormalTrait>(op); }

namespace detail {
template <typename T> struct PrimitiveAt {
  const double* pr;
  T x, y, z;
  template <template <typename> class F> T primitive() const { return F<T>(pr)(x, y, z); }
  template <template <typename> class F> T notPrimitive() const { return T(std::numeric_limits<double>::quiet_NaN()); }
  template <template <typename> class F> T pointOp() const { return notPrimitive<F>(); }
  template <template <typename> class F> T axisOp() const { return notPrimitive<F>(); }
  template <template <typename> class F> T valueOp() const { return notPrimitive<F>(); }
  template <template <typename> class F> T valuePointOp() const { return notPrimitive<F>(); }
  template <template <typename> class F> T select() const { return notPrimitive<F>(); }
  template <template <typename> class F> T blend() const { return notPrimitive<F>(); }
  template <template <typename> class F> T chamfer() const { return notPrimitive<F>(); }
};
}  // namespace detail

/// The pointwise evaluator of the primitives: the value of primitive `op` (parameters `pr`) at
/// the local point (x, y, z); NaN for an op that is not a primitive.
template <typename T> T primitiveAt(Op op, const double* pr, T x, T y, T z) {
  return visitOp(op, detail::PrimitiveAt<T>{pr, x, y, z});
}

}  // namespace sdfkit::eval
