// Batch evaluation kernels. Each instruction is one loop over the batch with
// restrict-qualified arrays so that GCC vectorises it; the switch over opcodes runs once
// per instruction per batch, not per point.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <type_traits>

#include "eval/counter.h"
#include "eval/dual.h"
#include "eval/noise.h"
#include "eval/program.h"

namespace sdfkit::eval {

struct Workspace::Impl {
  std::vector<float> pointsF, valuesF;
  std::vector<double> pointsD, valuesD;
  std::vector<Dual> pointsG, valuesG;
  std::vector<int32_t> materials;
  std::vector<double> blend;  // 5 channels (r, g, b, metallic, roughness) per value register
  template <typename T> std::vector<T>& points();
  template <typename T> std::vector<T>& values();
};
template <> std::vector<float>& Workspace::Impl::points<float>() { return pointsF; }
template <> std::vector<double>& Workspace::Impl::points<double>() { return pointsD; }
template <> std::vector<float>& Workspace::Impl::values<float>() { return valuesF; }
template <> std::vector<double>& Workspace::Impl::values<double>() { return valuesD; }
template <> std::vector<Dual>& Workspace::Impl::points<Dual>() { return pointsG; }
template <> std::vector<Dual>& Workspace::Impl::values<Dual>() { return valuesG; }

Workspace::Workspace(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Workspace::~Workspace() = default;
Workspace::Workspace(Workspace&&) noexcept = default;
Workspace& Workspace::operator=(Workspace&&) noexcept = default;

Workspace Program::workspace() const { return Workspace(std::make_unique<Workspace::Impl>()); }

uint64_t Program::evaluationCount() const { return counter_ ? counter_->total() : 0; }
void Program::resetEvaluationCount() const {
  if (counter_) counter_->reset();
}

namespace {

constexpr size_t B = Program::kBatch;
using std::abs;
using std::acos;
using std::atan2;
using std::cos;
using std::exp2;
using std::floor;
using std::log;
using std::log2;
using std::pow;
using std::round;
using std::sin;
using std::sqrt;

#define PT_IN \
  const T* __restrict x = PIX(in.a); const T* __restrict y = PIY(in.a); const T* __restrict z = PIZ(in.a)
#define PT_OUT T* __restrict ox = PX(in.dst); T* __restrict oy = PY(in.dst); T* __restrict oz = PZ(in.dst)

// Always inlined into its callers, so that each instruction-set variant below (runGeneric,
// runAvx2) holds its own copy of every kernel, compiled for that instruction set.
template <typename T, bool WithMaterial, bool WithBlend = false>
[[gnu::always_inline]] inline void run(const Program& prog, const T* xIn, const T* yIn, const T* zIn, size_t n, T* out, Workspace::Impl& ws,
         int32_t* matOut, MaterialSample* blendOut = nullptr) {
  static_assert(!WithBlend || WithMaterial, "blending needs material ids");
  const int np = prog.pointRegisters(), nv = prog.valueRegisters();
  auto& P = ws.points<T>();
  auto& V = ws.values<T>();
  if (P.size() < size_t(np) * 3 * B) P.resize(size_t(np) * 3 * B);
  if (V.size() < size_t(nv) * B) V.resize(size_t(nv) * B);
  if (WithMaterial && ws.materials.size() < size_t(nv) * B) ws.materials.resize(size_t(nv) * B);
  // Point registers written by point ops (always >= 1: a point op writes preg + 1)...
  auto PX = [&](int r) { return P.data() + size_t(r) * 3 * B; };
  auto PY = [&](int r) { return P.data() + size_t(r) * 3 * B + B; };
  auto PZ = [&](int r) { return P.data() + size_t(r) * 3 * B + 2 * B; };
  // ... and read: register 0 is the caller's input arrays themselves (no copy into the workspace).
  auto PIX = [&](int r) -> const T* { return r == 0 ? xIn : PX(r); };
  auto PIY = [&](int r) -> const T* { return r == 0 ? yIn : PY(r); };
  auto PIZ = [&](int r) -> const T* { return r == 0 ? zIn : PZ(r); };
  auto VAL = [&](int r) { return V.data() + size_t(r) * B; };
  auto MAT = [&](int r) { return ws.materials.data() + size_t(r) * B; };
  if (WithBlend && ws.blend.size() < size_t(nv) * B * 5) ws.blend.resize(size_t(nv) * B * 5);
  auto BL = [&](int r, size_t i) { return ws.blend.data() + (size_t(r) * B + i) * 5; };
  const std::vector<Material>& mats = prog.materials();
  const double* params = prog.params().data();

  for (const Instr& in : prog.code()) {
    const double* pr = params + in.param;
    switch (in.op) {
      case Op::Sphere: {
        const T* __restrict x = PIX(in.a); const T* __restrict y = PIY(in.a); const T* __restrict z = PIZ(in.a);
        T* __restrict d = VAL(in.dst);
        const T r = T(pr[0]);
        for (size_t i = 0; i < n; ++i) d[i] = sqrt(x[i] * x[i] + y[i] * y[i] + z[i] * z[i]) - r;
        break;
      }
      case Op::Box:
      case Op::RoundBox: {
        const T* __restrict x = PIX(in.a); const T* __restrict y = PIY(in.a); const T* __restrict z = PIZ(in.a);
        T* __restrict d = VAL(in.dst);
        const T rr = in.op == Op::RoundBox ? T(pr[3]) : T(0);
        const T bx = T(pr[0]) - rr, by = T(pr[1]) - rr, bz = T(pr[2]) - rr;
        for (size_t i = 0; i < n; ++i) {
          T qx = abs(x[i]) - bx, qy = abs(y[i]) - by, qz = abs(z[i]) - bz;
          T mx = std::max(qx, T(0)), my = std::max(qy, T(0)), mz = std::max(qz, T(0));
          d[i] = sqrt(mx * mx + my * my + mz * mz) + std::min(std::max(qx, std::max(qy, qz)), T(0)) - rr;
        }
        break;
      }
      case Op::Torus: {
        const T* __restrict x = PIX(in.a); const T* __restrict y = PIY(in.a); const T* __restrict z = PIZ(in.a);
        T* __restrict d = VAL(in.dst);
        const T R = T(pr[0]), r = T(pr[1]);
        for (size_t i = 0; i < n; ++i) {
          T qx = sqrt(x[i] * x[i] + z[i] * z[i]) - R;
          d[i] = sqrt(qx * qx + y[i] * y[i]) - r;
        }
        break;
      }
      case Op::Capsule: {
        const T* __restrict x = PIX(in.a); const T* __restrict y = PIY(in.a); const T* __restrict z = PIZ(in.a);
        T* __restrict d = VAL(in.dst);
        const T ax = T(pr[0]), ay = T(pr[1]), az = T(pr[2]);
        const T bax = T(pr[3] - pr[0]), bay = T(pr[4] - pr[1]), baz = T(pr[5] - pr[2]);
        const double len2 = (pr[3] - pr[0]) * (pr[3] - pr[0]) + (pr[4] - pr[1]) * (pr[4] - pr[1]) +
                            (pr[5] - pr[2]) * (pr[5] - pr[2]);
        const T inv = len2 > 0 ? T(1.0 / len2) : T(0);
        const T r = T(pr[6]);
        for (size_t i = 0; i < n; ++i) {
          T pax = x[i] - ax, pay = y[i] - ay, paz = z[i] - az;
          T h = std::min(std::max((pax * bax + pay * bay + paz * baz) * inv, T(0)), T(1));
          T ex = pax - bax * h, ey = pay - bay * h, ez = paz - baz * h;
          d[i] = sqrt(ex * ex + ey * ey + ez * ez) - r;
        }
        break;
      }
      case Op::Cylinder: {
        const T* __restrict x = PIX(in.a); const T* __restrict y = PIY(in.a); const T* __restrict z = PIZ(in.a);
        T* __restrict d = VAL(in.dst);
        const T r = T(pr[0]), h = T(pr[1]);
        for (size_t i = 0; i < n; ++i) {
          T dx = sqrt(x[i] * x[i] + z[i] * z[i]) - r, dy = abs(y[i]) - h;
          T mx = std::max(dx, T(0)), my = std::max(dy, T(0));
          d[i] = std::min(std::max(dx, dy), T(0)) + sqrt(mx * mx + my * my);
        }
        break;
      }
      case Op::Plane: {
        const T* __restrict x = PIX(in.a); const T* __restrict y = PIY(in.a); const T* __restrict z = PIZ(in.a);
        T* __restrict d = VAL(in.dst);
        const T nx = T(pr[0]), ny = T(pr[1]), nz = T(pr[2]), o = T(pr[3]);
        for (size_t i = 0; i < n; ++i) d[i] = x[i] * nx + y[i] * ny + z[i] * nz + o;
        break;
      }
      case Op::Gyroid:
      case Op::SchwarzP: {
        const T* __restrict x = PIX(in.a); const T* __restrict y = PIY(in.a); const T* __restrict z = PIZ(in.a);
        T* __restrict d = VAL(in.dst);
        const T k = T(pr[0]), inv = T(pr[1]), th = T(pr[2]);
        if (in.op == Op::Gyroid) {
          for (size_t i = 0; i < n; ++i) {
            T sx = sin(k * x[i]), cx = cos(k * x[i]), sy = sin(k * y[i]), cy = cos(k * y[i]);
            T sz = sin(k * z[i]), cz = cos(k * z[i]);
            d[i] = abs(sx * cy + sy * cz + sz * cx) * inv - th;
          }
        } else {
          for (size_t i = 0; i < n; ++i)
            d[i] = abs(cos(k * x[i]) + cos(k * y[i]) + cos(k * z[i])) * inv - th;
        }
        break;
      }
      case Op::BoxFrame: {
        PT_IN; T* __restrict d = VAL(in.dst);
        const T bx = T(pr[0]), by = T(pr[1]), bz = T(pr[2]), e = T(pr[3]), zero(0);
        auto part = [&](T a, T b2, T c) {
          T ma = std::max(a, zero), mb = std::max(b2, zero), mc = std::max(c, zero);
          return sqrt(ma * ma + mb * mb + mc * mc) + std::min(std::max(a, std::max(b2, c)), zero);
        };
        for (size_t i = 0; i < n; ++i) {
          T px = abs(x[i]) - bx, py = abs(y[i]) - by, pz = abs(z[i]) - bz;
          T qx = abs(px + e) - e, qy = abs(py + e) - e, qz = abs(pz + e) - e;
          d[i] = std::min(std::min(part(px, qy, qz), part(qx, py, qz)), part(qx, qy, pz));
        }
        break;
      }
      case Op::CappedTorus: {
        PT_IN; T* __restrict d = VAL(in.dst);
        const T scx = T(pr[0]), scy = T(pr[1]), ra = T(pr[2]), rb = T(pr[3]);
        for (size_t i = 0; i < n; ++i) {
          T px = abs(x[i]), py = y[i], pz = z[i];
          T k = (scy * px > scx * py) ? px * scx + py * scy : sqrt(px * px + py * py);
          T q = px * px + py * py + pz * pz + ra * ra - T(2) * ra * k;
          d[i] = sqrt(std::max(q, T(0))) - rb;
        }
        break;
      }
      case Op::Link: {
        PT_IN; T* __restrict d = VAL(in.dst);
        const T le = T(pr[0]), r1 = T(pr[1]), r2 = T(pr[2]);
        for (size_t i = 0; i < n; ++i) {
          T qy = std::max(abs(y[i]) - le, T(0));
          T a = sqrt(x[i] * x[i] + qy * qy) - r1;
          d[i] = sqrt(a * a + z[i] * z[i]) - r2;
        }
        break;
      }
      case Op::InfiniteCylinder: {
        PT_IN; T* __restrict d = VAL(in.dst);
        const T r = T(pr[0]);
        for (size_t i = 0; i < n; ++i) d[i] = sqrt(x[i] * x[i] + z[i] * z[i]) - r;
        break;
      }
      case Op::RoundedCylinder: {
        PT_IN; T* __restrict d = VAL(in.dst);
        const T r = T(pr[0]), rb = T(pr[1]), h = T(pr[2]);
        for (size_t i = 0; i < n; ++i) {
          T dx = sqrt(x[i] * x[i] + z[i] * z[i]) - r + rb, dy = abs(y[i]) - h + rb;
          T mx = std::max(dx, T(0)), my = std::max(dy, T(0));
          d[i] = std::min(std::max(dx, dy), T(0)) + sqrt(mx * mx + my * my) - rb;
        }
        break;
      }
      case Op::Cone: {
        PT_IN; T* __restrict d = VAL(in.dst);
        const T h = T(pr[0]), r1 = T(pr[1]), r2 = T(pr[2]);
        const T k2x = r2 - r1, k2y = T(2) * h, invk2 = T(1.0 / ((pr[2] - pr[1]) * (pr[2] - pr[1]) + 4 * pr[0] * pr[0]));
        for (size_t i = 0; i < n; ++i) {
          T qx = sqrt(x[i] * x[i] + z[i] * z[i]), qy = y[i];
          T cax = qx - std::min(qx, qy < T(0) ? r1 : r2), cay = abs(qy) - h;
          T t = std::min(std::max(((r2 - qx) * k2x + (h - qy) * k2y) * invk2, T(0)), T(1));
          T cbx = qx - r2 + k2x * t, cby = qy - h + k2y * t;
          T s = (cbx < T(0) && cay < T(0)) ? T(-1) : T(1);
          d[i] = s * sqrt(std::min(cax * cax + cay * cay, cbx * cbx + cby * cby));
        }
        break;
      }
      case Op::RoundCone: {
        PT_IN; T* __restrict d = VAL(in.dst);
        const T r1 = T(pr[0]), r2 = T(pr[1]), h = T(pr[2]), bb = T(pr[3]), aa = T(pr[4]);
        for (size_t i = 0; i < n; ++i) {
          T qx = sqrt(x[i] * x[i] + z[i] * z[i]), qy = y[i];
          T k = -qx * bb + qy * aa;
          if (k < T(0)) d[i] = sqrt(qx * qx + qy * qy) - r1;
          else if (k > aa * h) d[i] = sqrt(qx * qx + (qy - h) * (qy - h)) - r2;
          else d[i] = qx * aa + qy * bb - r1;
        }
        break;
      }
      case Op::HexPrism: {
        PT_IN; T* __restrict d = VAL(in.dst);
        const T kx = T(-0.8660254037844386), ky = T(0.5), kz = T(0.5773502691896258), hx = T(pr[0]), hy = T(pr[1]);
        for (size_t i = 0; i < n; ++i) {
          T px = abs(x[i]), py = abs(y[i]), pz = abs(z[i]);
          T m = T(2) * std::min(kx * px + ky * py, T(0));
          px = px - m * kx;
          py = py - m * ky;
          T cx = std::min(std::max(px, -kz * hx), kz * hx);
          T ex = px - cx, ey = py - hx;
          T sg = ey > T(0) ? T(1) : ey < T(0) ? T(-1) : T(0);
          T dx = sqrt(ex * ex + ey * ey) * sg, dy = pz - hy;
          T mx = std::max(dx, T(0)), my = std::max(dy, T(0));
          d[i] = std::min(std::max(dx, dy), T(0)) + sqrt(mx * mx + my * my);
        }
        break;
      }
      case Op::TriPrism: {
        PT_IN; T* __restrict d = VAL(in.dst);
        const T hx = T(pr[0]), hy = T(pr[1]);
        for (size_t i = 0; i < n; ++i)
          d[i] = std::max(abs(z[i]) - hy, std::max(abs(x[i]) * T(0.8660254037844386) + y[i] * T(0.5), -y[i]) - hx * T(0.5));
        break;
      }
      case Op::Pyramid: {
        PT_IN; T* __restrict d = VAL(in.dst);
        const T h = T(pr[0]), m2 = T(pr[0] * pr[0] + 0.25);
        for (size_t i = 0; i < n; ++i) {
          T px = abs(x[i]), pz = abs(z[i]), py = y[i];
          if (pz > px) std::swap(px, pz);
          px = px - T(0.5);
          pz = pz - T(0.5);
          T qx = pz, qy = h * py - T(0.5) * px, qz = h * px + T(0.5) * py;
          T s = std::max(-qx, T(0));
          T t = std::min(std::max((qy - T(0.5) * pz) / (m2 + T(0.25)), T(0)), T(1));
          T a = m2 * (qx + s) * (qx + s) + qy * qy;
          T b2 = m2 * (qx + T(0.5) * t) * (qx + T(0.5) * t) + (qy - m2 * t) * (qy - m2 * t);
          T d2 = std::min(qy, -qx * m2 - qy * T(0.5)) > T(0) ? T(0) : std::min(a, b2);
          T mz = std::max(qz, -py);
          T sg = mz > T(0) ? T(1) : mz < T(0) ? T(-1) : T(0);
          T f = sqrt((d2 + qz * qz) / m2) * sg;
          // IQ's interior value measures the slanted faces only: the base (y = 0) bounds it too
          d[i] = f > T(0) ? f : std::max(f, -py);
        }
        break;
      }
      case Op::Octahedron: {
        PT_IN; T* __restrict d = VAL(in.dst);
        const T s = T(pr[0]);
        for (size_t i = 0; i < n; ++i) {
          T px = abs(x[i]), py = abs(y[i]), pz = abs(z[i]);
          T m = px + py + pz - s;
          T qx, qy, qz;
          if (T(3) * px < m) { qx = px; qy = py; qz = pz; }
          else if (T(3) * py < m) { qx = py; qy = pz; qz = px; }
          else if (T(3) * pz < m) { qx = pz; qy = px; qz = py; }
          else { d[i] = m * T(0.5773502691896258); continue; }
          T k = std::min(std::max(T(0.5) * (qz - qy + s), T(0)), s);
          T ey = qy - s + k, ez = qz - k;
          d[i] = sqrt(qx * qx + ey * ey + ez * ez);
        }
        break;
      }
      case Op::Rhombus: {
        PT_IN; T* __restrict d = VAL(in.dst);
        const T la = T(pr[0]), lb = T(pr[1]), h = T(pr[2]), ra = T(pr[3]), inv = T(1.0 / (pr[0] * pr[0] + pr[1] * pr[1]));
        for (size_t i = 0; i < n; ++i) {
          T px = abs(x[i]), py = abs(y[i]), pz = abs(z[i]);
          T f = std::min(std::max((la * (la - T(2) * px) - lb * (lb - T(2) * pz)) * inv, T(-1)), T(1));
          T ex = px - T(0.5) * la * (T(1) - f), ez = pz - T(0.5) * lb * (T(1) + f);
          T sv = px * lb + pz * la - la * lb;
          T sg = sv > T(0) ? T(1) : sv < T(0) ? T(-1) : T(0);
          T qx = sqrt(ex * ex + ez * ez) * sg - ra, qy = py - h;
          T mx = std::max(qx, T(0)), my = std::max(qy, T(0));
          d[i] = std::min(std::max(qx, qy), T(0)) + sqrt(mx * mx + my * my);
        }
        break;
      }
      case Op::Ellipsoid: {
        PT_IN; T* __restrict d = VAL(in.dst);
        const T ix = T(1 / pr[0]), iy = T(1 / pr[1]), iz = T(1 / pr[2]), rmin = T(pr[3]);
        for (size_t i = 0; i < n; ++i) {
          // (|p / r| - 1) min(r): the notes' non-uniform scale correction applied to the unit sphere.
          // IQ's k0 (k0 - 1) / k1 is closer to the distance but overshoots (slope 1.7 measured).
          T ax = x[i] * ix, ay = y[i] * iy, az = z[i] * iz;
          d[i] = (sqrt(ax * ax + ay * ay + az * az) - T(1)) * rmin;
        }
        break;
      }
      case Op::Mandelbulb: {
        PT_IN; T* __restrict d = VAL(in.dst);
        const double power = pr[0];
        const int iters = int(pr[1]);
        // bailout nudged up so that points projected onto the |p| = 2 sphere (below) iterate
        // consistently instead of sitting on the escape test's razor edge
        const T bail = T(pr[2] * (1 + 1e-9)), tiny = T(1e-20);
        for (size_t i = 0; i < n; ++i) {
          // The set lies in the ball |p| <= 2. Beyond it, estimate at the projection p' onto the
          // ball (non-expansive, so DE(p') <= dist(p', set) <= dist(p, set)) and take the max with
          // |p| - 2: the bare estimator grows like r log r far away and would overshoot.
          T r0 = sqrt(x[i] * x[i] + y[i] * y[i] + z[i] * z[i]);
          T cx = x[i], cy = y[i], cz = z[i];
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
          d[i] = std::max(std::max(T(0.25) * log(rs) * rs / dr, T(-1e-4)), r0 - T(2));
        }
        break;
      }
      case Op::Menger: {
        PT_IN; T* __restrict d = VAL(in.dst);
        const int iters = int(pr[0]);
        const T hs = T(pr[1]), inv = T(1.0 / pr[1]);
        for (size_t i = 0; i < n; ++i) {
          T p[3] = {x[i] * inv, y[i] * inv, z[i] * inv};
          T qx = abs(p[0]) - T(1), qy = abs(p[1]) - T(1), qz = abs(p[2]) - T(1);
          T mx = std::max(qx, T(0)), my = std::max(qy, T(0)), mz = std::max(qz, T(0));
          T dist = sqrt(mx * mx + my * my + mz * mz) + std::min(std::max(qx, std::max(qy, qz)), T(0));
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
          d[i] = dist * hs;
        }
        break;
      }
      case Op::Circle: {
        PT_IN; T* __restrict d = VAL(in.dst);
        (void)z;
        const T r = T(pr[0]);
        for (size_t i = 0; i < n; ++i) d[i] = sqrt(x[i] * x[i] + y[i] * y[i]) - r;
        break;
      }
      case Op::Rect: {
        PT_IN; T* __restrict d = VAL(in.dst);
        (void)z;
        const T bx = T(pr[0]), by = T(pr[1]);
        for (size_t i = 0; i < n; ++i) {
          T qx = abs(x[i]) - bx, qy = abs(y[i]) - by;
          T mx = std::max(qx, T(0)), my = std::max(qy, T(0));
          d[i] = sqrt(mx * mx + my * my) + std::min(std::max(qx, qy), T(0));
        }
        break;
      }
      case Op::Polygon: {
        PT_IN; T* __restrict d = VAL(in.dst);
        (void)z;
        const int nv = int(pr[0]);
        const double* v = pr + 1;
        for (size_t i = 0; i < n; ++i) {
          T px = x[i], py = y[i];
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
          d[i] = inside ? -sqrt(dd) : sqrt(dd);
        }
        break;
      }
      case Op::Translate: {
        const T* __restrict x = PIX(in.a); const T* __restrict y = PIY(in.a); const T* __restrict z = PIZ(in.a);
        T* __restrict ox = PX(in.dst); T* __restrict oy = PY(in.dst); T* __restrict oz = PZ(in.dst);
        const T tx = T(pr[9]), ty = T(pr[10]), tz = T(pr[11]);
        for (size_t i = 0; i < n; ++i) {
          ox[i] = x[i] + tx;
          oy[i] = y[i] + ty;
          oz[i] = z[i] + tz;
        }
        break;
      }
      case Op::Affine: {
        const T* __restrict x = PIX(in.a); const T* __restrict y = PIY(in.a); const T* __restrict z = PIZ(in.a);
        T* __restrict ox = PX(in.dst); T* __restrict oy = PY(in.dst); T* __restrict oz = PZ(in.dst);
        const T m00 = T(pr[0]), m01 = T(pr[1]), m02 = T(pr[2]), m10 = T(pr[3]), m11 = T(pr[4]), m12 = T(pr[5]),
                m20 = T(pr[6]), m21 = T(pr[7]), m22 = T(pr[8]), tx = T(pr[9]), ty = T(pr[10]), tz = T(pr[11]);
        for (size_t i = 0; i < n; ++i) {
          T a = x[i], b = y[i], c = z[i];
          ox[i] = m00 * a + m01 * b + m02 * c + tx;
          oy[i] = m10 * a + m11 * b + m12 * c + ty;
          oz[i] = m20 * a + m21 * b + m22 * c + tz;
        }
        break;
      }
      case Op::Mirror: {
        const unsigned mask = static_cast<unsigned>(pr[0]);
        const T* src[3] = {PIX(in.a), PIY(in.a), PIZ(in.a)};
        T* dst[3] = {PX(in.dst), PY(in.dst), PZ(in.dst)};
        for (int axis = 0; axis < 3; ++axis) {
          const T* __restrict s = src[axis];
          T* __restrict o = dst[axis];
          if (mask & (1u << axis)) {
            for (size_t i = 0; i < n; ++i) o[i] = abs(s[i]);
          } else {
            std::memcpy(o, s, n * sizeof(T));
          }
        }
        break;
      }
      case Op::RepeatCell: {
        // params: spacing (3), limit (3, < 0 = none), neighbour bits, mirrored
        PT_IN; PT_OUT;
        const T* src[3] = {x, y, z};
        T* dst[3] = {ox, oy, oz};
        const unsigned nb = unsigned(pr[6]);
        const bool mirrored = pr[7] != 0;
        for (int axis = 0; axis < 3; ++axis) {
          const double sp = pr[axis], lim = pr[3 + axis];
          const T* __restrict s = src[axis];
          T* __restrict o = dst[axis];
          const T tsp = T(sp), isp = T(1.0 / sp);
          const bool shift = (nb >> axis) & 1u;
          for (size_t i = 0; i < n; ++i) {
            double u = val(s[i]) / sp;
            double c = std::round(u);
            if (shift) c += (u - c >= 0) ? 1.0 : -1.0;
            if (lim >= 0) c = std::min(std::max(c, -lim), lim);
            T q = s[i] - tsp * T(c);
            if (mirrored && std::fmod(std::abs(c), 2.0) == 1.0) q = -q;
            o[i] = q;
          }
          (void)isp;
        }
        break;
      }
      case Op::PolarFold: {
        PT_IN; PT_OUT;
        const double sector = pr[0];
        for (size_t i = 0; i < n; ++i) {
          T r = sqrt(x[i] * x[i] + z[i] * z[i]);
          T a = atan2(z[i], x[i]);
          a = abs(a - T(sector * std::round(val(a) / sector)));
          ox[i] = r * cos(a);
          oy[i] = y[i];
          oz[i] = r * sin(a);
        }
        break;
      }
      case Op::Elongate: {
        PT_IN; PT_OUT;
        const T hx = T(pr[0]), hy = T(pr[1]), hz = T(pr[2]);
        for (size_t i = 0; i < n; ++i) {
          ox[i] = x[i] - std::min(std::max(x[i], -hx), hx);
          oy[i] = y[i] - std::min(std::max(y[i], -hy), hy);
          oz[i] = z[i] - std::min(std::max(z[i], -hz), hz);
        }
        break;
      }
      case Op::Twist:
      case Op::Bend: {
        // Twist: rotate (x, z) by -k y; bend: rotate (x, y) by -k x (IQ opTwist, opCheapBend). The
        // point is first clamped radially to the cylinder of radius R holding the child, which bounds
        // the map's Jacobian (ClampCylinder restores the outside).
        PT_IN; PT_OUT;
        const T k = T(pr[0]), R = T(pr[1]);
        const bool twist = in.op == Op::Twist;
        for (size_t i = 0; i < n; ++i) {
          T u = x[i], v = twist ? z[i] : y[i], w = twist ? y[i] : z[i];
          T r = sqrt(u * u + v * v);
          if (r > R) {
            T f = R / r;
            u = u * f;
            v = v * f;
          }
          T ang = k * (twist ? w : u);
          T c = cos(ang), sn = sin(ang);
          T ru = c * u + sn * v, rv = -sn * u + c * v;
          if (twist) { ox[i] = ru; oy[i] = w; oz[i] = rv; }
          else { ox[i] = ru; oy[i] = rv; oz[i] = w; }
        }
        break;
      }
      case Op::Revolve: {
        PT_IN; PT_OUT;
        const T o = T(pr[0]);
        for (size_t i = 0; i < n; ++i) {
          ox[i] = sqrt(x[i] * x[i] + z[i] * z[i]) - o;
          oy[i] = y[i];
          oz[i] = T(0);
        }
        break;
      }
      case Op::Warp: {
        PT_IN; PT_OUT;
        const T A = T(pr[0]), w = T(pr[1]);
        const int oct = int(pr[2]), seed = int(pr[5]);
        for (size_t i = 0; i < n; ++i) {
          T sx = x[i] * w, sy = y[i] * w, sz = z[i] * w;
          ox[i] = x[i] + A * noise::fbm(sx, sy, sz, oct, pr[3], pr[4], seed);
          oy[i] = y[i] + A * noise::fbm(sx, sy, sz, oct, pr[3], pr[4], seed + 101);
          oz[i] = z[i] + A * noise::fbm(sx, sy, sz, oct, pr[3], pr[4], seed + 202);
        }
        break;
      }
      case Op::Scale: {
        T* __restrict d = VAL(in.dst);
        const T s = T(pr[0]);
        for (size_t i = 0; i < n; ++i) d[i] *= s;
        break;
      }
      case Op::Offset: {
        T* __restrict d = VAL(in.dst);
        const T r = T(pr[0]);
        for (size_t i = 0; i < n; ++i) d[i] -= r;
        break;
      }
      case Op::Onion: {
        T* __restrict d = VAL(in.dst);
        const T t = T(pr[0]);
        for (size_t i = 0; i < n; ++i) d[i] = abs(d[i]) - t;
        break;
      }
      case Op::Extrude: {
        const T* __restrict z = PIZ(in.a);
        T* __restrict d = VAL(in.dst);
        const T h = T(pr[0]);
        for (size_t i = 0; i < n; ++i) {
          T wx = d[i], wy = abs(z[i]) - h;
          T mx = std::max(wx, T(0)), my = std::max(wy, T(0));
          d[i] = std::min(std::max(wx, wy), T(0)) + sqrt(mx * mx + my * my);
        }
        break;
      }
      case Op::DisplaceSine: {
        PT_IN;
        T* __restrict d = VAL(in.dst);
        const T A = T(pr[0]), w = T(pr[1]);
        for (size_t i = 0; i < n; ++i) d[i] += A * sin(w * x[i]) * sin(w * y[i]) * sin(w * z[i]);
        break;
      }
      case Op::DisplaceNoise: {
        PT_IN;
        T* __restrict d = VAL(in.dst);
        const T A = T(pr[0]), w = T(pr[1]);
        const int oct = int(pr[2]), seed = int(pr[5]);
        for (size_t i = 0; i < n; ++i) d[i] += A * noise::fbm(x[i] * w, y[i] * w, z[i] * w, oct, pr[3], pr[4], seed);
        break;
      }
      case Op::ClampCylinder: {
        PT_IN;
        T* __restrict d = VAL(in.dst);
        const T R = T(pr[0]);
        const bool aroundY = pr[1] == 1.0;  // else around z
        for (size_t i = 0; i < n; ++i) {
          T v = aroundY ? z[i] : y[i];
          d[i] = std::max(d[i], sqrt(x[i] * x[i] + v * v) - R);
        }
        break;
      }
      case Op::BoxFloor: {
        PT_IN;
        T* __restrict d = VAL(in.dst);
        const T cx = T(pr[0]), cy = T(pr[1]), cz = T(pr[2]), bx = T(pr[3]), by = T(pr[4]), bz = T(pr[5]);
        for (size_t i = 0; i < n; ++i) {
          T qx = abs(x[i] - cx) - bx, qy = abs(y[i] - cy) - by, qz = abs(z[i] - cz) - bz;
          T mx = std::max(qx, T(0)), my = std::max(qy, T(0)), mz = std::max(qz, T(0));
          T bd = sqrt(mx * mx + my * my + mz * mz) + std::min(std::max(qx, std::max(qy, qz)), T(0));
          d[i] = std::max(d[i], bd);
        }
        break;
      }
      case Op::ClampAbove: {
        T* __restrict d = VAL(in.dst);
        const T c = T(pr[0]);
        for (size_t i = 0; i < n; ++i) d[i] = std::min(d[i], c);
        break;
      }
      // Binary ops: dst is a (in place) as compiled, so a and d are not __restrict (they would
      // promise distinct arrays); GCC's runtime overlap check accepts d == a and takes the vector
      // loop. b never overlaps d (pruned programs forward b with Min(dst, b, b), dst != b).
      case Op::Min:
      case Op::Max:
      case Op::Subtract:
      case Op::Xor: {
        T* a = VAL(in.a);
        const T* __restrict b = VAL(in.b);
        T* d = VAL(in.dst);
        if (WithMaterial) {
          int32_t* ma = MAT(in.a);
          const int32_t* mb = MAT(in.b);
          for (size_t i = 0; i < n; ++i) {
            bool takeB = in.op == Op::Min ? b[i] < a[i]
                       : in.op == Op::Max ? b[i] > a[i]
                       : in.op == Op::Xor ? abs(b[i]) < abs(a[i])
                                          : (-b[i] > a[i] && mb[i] != 0);
            // Written to dst: pruned programs use Min(dst, b, b) to forward b into dst.
            MAT(in.dst)[i] = takeB ? mb[i] : ma[i];
            if (WithBlend && takeB) std::memcpy(BL(in.dst, i), BL(in.b, i), 5 * sizeof(double));
            else if (WithBlend && in.dst != in.a) std::memcpy(BL(in.dst, i), BL(in.a, i), 5 * sizeof(double));
          }
        }
        if (in.op == Op::Min) for (size_t i = 0; i < n; ++i) d[i] = std::min(a[i], b[i]);
        else if (in.op == Op::Max) for (size_t i = 0; i < n; ++i) d[i] = std::max(a[i], b[i]);
        else if (in.op == Op::Xor) for (size_t i = 0; i < n; ++i) d[i] = std::max(std::min(a[i], b[i]), -std::max(a[i], b[i]));
        else for (size_t i = 0; i < n; ++i) d[i] = std::max(a[i], -b[i]);
        break;
      }
      case Op::ChamferMin:
      case Op::ChamferMax:
      case Op::ChamferSubtract: {
        // hg_sdf fOpUnionChamfer: min(min(a, b), (a + b - r) sqrt(1/2)); intersection = -union(-a, -b);
        // difference = intersection(a, -b). Materials as min / max / difference.
        T* a = VAL(in.a);
        const T* __restrict b = VAL(in.b);
        T* d = VAL(in.dst);
        const T r = T(pr[0]), h = T(std::sqrt(0.5));
        const T sg = in.op == Op::ChamferMin ? T(1) : T(-1);
        const T sb = in.op == Op::ChamferSubtract ? T(-1) : T(1);
        int32_t* ma = WithMaterial ? MAT(in.a) : nullptr;
        const int32_t* mb = WithMaterial ? MAT(in.b) : nullptr;
        for (size_t i = 0; i < n; ++i) {
          T av = sg * a[i], bv = sg * sb * b[i];
          if (WithMaterial) {
            bool takeB = bv < av && !(in.op == Op::ChamferSubtract && mb[i] == 0);
            ma[i] = takeB ? mb[i] : ma[i];
            if (WithBlend && takeB) std::memcpy(BL(in.a, i), BL(in.b, i), 5 * sizeof(double));
          }
          d[i] = sg * std::min(std::min(av, bv), (av + bv - r) * h);
        }
        break;
      }
      case Op::SmoothMin:
      case Op::SmoothMax:
      case Op::SmoothSubtract:
      case Op::ExpMin:
      case Op::ExpMax:
      case Op::ExpSubtract: {
        // polynomial: smin(a, b) = mix(b, a, h) - k h (1 - h), h = clamp(0.5 + 0.5 (b - a) / k, 0, 1);
        // exponential: smin(a, b) = -k log2(2^(-a/k) + 2^(-b/k)), h = 2^(-a/k) / (2^(-a/k) + 2^(-b/k)).
        // smax(a, b) = -smin(-a, -b); smooth difference = smax(a, -b).
        T* a = VAL(in.a);
        const T* __restrict b = VAL(in.b);
        T* d = VAL(in.dst);
        const bool expo = in.op == Op::ExpMin || in.op == Op::ExpMax || in.op == Op::ExpSubtract;
        const T k = T(pr[0]), invk = T(1.0 / pr[0]);
        const T sg = (in.op == Op::SmoothMin || in.op == Op::ExpMin) ? T(1) : T(-1);  // sign applied to both operands
        const T sb = (in.op == Op::SmoothSubtract || in.op == Op::ExpSubtract) ? T(-1) : T(1);  // extra sign of b
        const bool subtract = sb < T(0);
        int32_t* ma = WithMaterial ? MAT(in.a) : nullptr;
        const int32_t* mb = WithMaterial ? MAT(in.b) : nullptr;
        // One loop per blend kind (GCC does not unswitch the expo test out of the loop, and the
        // exp2/log2 calls of the exponential blend keep it scalar): the polynomial one vectorises.
        auto blend = [&](auto expoKind) __attribute__((always_inline)) {
          constexpr bool kExpo = decltype(expoKind)::value;
          for (size_t i = 0; i < n; ++i) {
            T av = sg * a[i], bv = sg * sb * b[i];
            T h, r;
            if constexpr (kExpo) {
              T m = std::min(av, bv);
              T ea = exp2(-(av - m) * invk), eb = exp2(-(bv - m) * invk);
              h = ea / (ea + eb);
              r = m - k * log2(ea + eb);
            } else {
              h = std::min(std::max(T(0.5) + T(0.5) * (bv - av) * invk, T(0)), T(1));
              r = bv + (av - bv) * h - k * h * (T(1) - h);
            }
            if (WithMaterial) {
              bool keepA = subtract && mb[i] == 0;
              bool takeB = h < T(0.5) && !keepA;
              ma[i] = takeB ? mb[i] : ma[i];
              if (WithBlend && !keepA) {  // mix(b, a, h), as for the distance
                double* ba = BL(in.a, i);
                const double* bb = BL(in.b, i);
                for (int c = 0; c < 5; ++c) ba[c] = bb[c] + (ba[c] - bb[c]) * val(h);
              }
            }
            d[i] = sg * r;
          }
        };
        if (expo) blend(std::true_type{});
        else blend(std::false_type{});
        break;
      }
    }
    if (WithMaterial && isPrimitiveOp(in.op)) {
      int32_t* m = MAT(in.dst);
      for (size_t i = 0; i < n; ++i) m[i] = in.material;
      if (WithBlend) {
        const Material& mt = mats[size_t(in.material) < mats.size() ? size_t(in.material) : 0];
        const double ch[5] = {mt.baseColor.x, mt.baseColor.y, mt.baseColor.z, mt.metallic, mt.roughness};
        for (size_t i = 0; i < n; ++i) std::memcpy(BL(in.dst, i), ch, sizeof ch);
      }
    }
  }
  std::memcpy(out, VAL(0), n * sizeof(T));
  if (WithMaterial && matOut) std::memcpy(matOut, MAT(0), n * sizeof(int32_t));
  if (WithBlend) {
    for (size_t i = 0; i < n; ++i) {
      const double* b = BL(0, i);
      blendOut[i].baseColor = Vec3(b[0], b[1], b[2]);
      blendOut[i].metallic = b[3];
      blendOut[i].roughness = b[4];
      blendOut[i].dominant = MAT(0)[i];
    }
  }
}

// Instruction-set variants of the float and double kernels. The AVX2 one runs 8 floats (4
// doubles) per vector instead of 4 (2) and must compute bitwise what the generic one computes
// (the project's determinism rule: same input, same output bytes on every machine):
//  - target("avx2") does not enable FMA, and program.cpp is compiled with -ffp-contract=off, so
//    no multiply-add is ever fused, in either variant;
//  - only IEEE operations that round exactly (add, mul, div, sqrt, min/max, compare, convert,
//    floor/round) are vectorised; no -ffast-math, so no reassociation, no rcp/rsqrt estimates;
//    libm calls (sin, cos, exp2, ...) are the same functions in both variants.
// tests/eval/determinism_test.cpp and the catalogue test compare the variants bitwise.
template <typename T, bool WithMaterial>
void runGeneric(const Program& prog, const T* x, const T* y, const T* z, size_t n, T* out, Workspace::Impl& ws,
                int32_t* matOut) {
  run<T, WithMaterial>(prog, x, y, z, n, out, ws, matOut);
}

template <typename T, bool WithMaterial>
__attribute__((target("avx2"))) void runAvx2(const Program& prog, const T* x, const T* y, const T* z, size_t n,
                                             T* out, Workspace::Impl& ws, int32_t* matOut) {
  run<T, WithMaterial>(prog, x, y, z, n, out, ws, matOut);
}

bool cpuHasAvx2() {
  static const bool has = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") != 0;
  }();
  return has;
}

std::atomic<KernelIsa> gRequestedIsa{KernelIsa::Auto};

bool useAvx2() {
  KernelIsa isa = gRequestedIsa.load(std::memory_order_relaxed);
  return isa == KernelIsa::Avx2 || (isa == KernelIsa::Auto && cpuHasAvx2());
}

template <typename T>
void evalChunks(const Program& prog, const T* x, const T* y, const T* z, size_t n, T* d, Workspace& ws,
                int32_t* material) {
  const bool avx2 = useAvx2();
  for (size_t off = 0; off < n; off += B) {
    size_t m = std::min(B, n - off);
    if (material) {
      if (avx2) runAvx2<T, true>(prog, x + off, y + off, z + off, m, d + off, ws.impl(), material + off);
      else runGeneric<T, true>(prog, x + off, y + off, z + off, m, d + off, ws.impl(), material + off);
    } else {
      if (avx2) runAvx2<T, false>(prog, x + off, y + off, z + off, m, d + off, ws.impl(), nullptr);
      else runGeneric<T, false>(prog, x + off, y + off, z + off, m, d + off, ws.impl(), nullptr);
    }
  }
}

}  // namespace

bool setKernelIsa(KernelIsa isa) {
  if (isa == KernelIsa::Avx2 && !cpuHasAvx2()) return false;
  gRequestedIsa.store(isa, std::memory_order_relaxed);
  return true;
}

KernelIsa kernelIsa() { return useAvx2() ? KernelIsa::Avx2 : KernelIsa::Generic; }

void Program::eval(const float* x, const float* y, const float* z, size_t n, float* d, Workspace& ws,
                   int32_t* material) const {
  evalChunks(*this, x, y, z, n, d, ws, material);
  counter_->add(n);
}

void Program::eval(const double* x, const double* y, const double* z, size_t n, double* d, Workspace& ws,
                   int32_t* material) const {
  evalChunks(*this, x, y, z, n, d, ws, material);
  counter_->add(n);
}

void Program::evalMaterials(const double* x, const double* y, const double* z, size_t n, double* d,
                            MaterialSample* out, Workspace& ws) const {
  for (size_t off = 0; off < n; off += B) {
    size_t m = std::min(B, n - off);
    run<double, true, true>(*this, x + off, y + off, z + off, m, d + off, ws.impl(), nullptr, out + off);
  }
  counter_->add(n);
}

MaterialSample Program::materialSample(const Vec3& p) const {
  Workspace ws = workspace();
  double d = 0;
  MaterialSample s;
  evalMaterials(&p.x, &p.y, &p.z, 1, &d, &s, ws);
  return s;
}

double Program::distance(const Vec3& p) const {
  Workspace ws = workspace();
  double d = 0;
  eval(&p.x, &p.y, &p.z, 1, &d, ws);
  return d;
}

int Program::material(const Vec3& p) const {
  Workspace ws = workspace();
  double d = 0;
  int32_t m = 0;
  eval(&p.x, &p.y, &p.z, 1, &d, ws, &m);
  return m;
}

Vec3 Program::gradient(const Vec3& p, double h) const {
  Workspace ws = workspace();
  Vec3 g;
  gradients(&p, 1, &g, ws, h);
  return g;
}

void Program::gradients(const Vec3* pts, size_t n, Vec3* out, Workspace& ws, double step) const {
  constexpr size_t kPts = B / 6;
  double xs[B], ys[B], zs[B], ds[B], hs[kPts];
  for (size_t off = 0; off < n; off += kPts) {
    size_t m = std::min(kPts, n - off);
    for (size_t i = 0; i < m; ++i) {
      const Vec3& p = pts[off + i];
      hs[i] = step > 0 ? step : 1e-6 * std::max(1.0, std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)}));
      for (int a = 0; a < 3; ++a)
        for (int s = 0; s < 2; ++s) {
          Vec3 q = p;
          q[a] += s ? -hs[i] : hs[i];
          size_t j = i * 6 + size_t(a) * 2 + size_t(s);
          xs[j] = q.x; ys[j] = q.y; zs[j] = q.z;
        }
    }
    eval(xs, ys, zs, m * 6, ds, ws);
    for (size_t i = 0; i < m; ++i) {
      const double* d = ds + i * 6;
      out[off + i] = Vec3(d[0] - d[1], d[2] - d[3], d[4] - d[5]) / (2 * hs[i]);
    }
  }
}

void Program::analyticGradients(const Vec3* pts, size_t n, double* dist, Vec3* out, Workspace& ws,
                                int32_t* material) const {
  Dual xs[B], ys[B], zs[B], ds[B];
  for (size_t off = 0; off < n; off += B) {
    size_t m = std::min(B, n - off);
    for (size_t i = 0; i < m; ++i) {
      const Vec3& p = pts[off + i];
      xs[i] = Dual(p.x, 1, 0, 0);
      ys[i] = Dual(p.y, 0, 1, 0);
      zs[i] = Dual(p.z, 0, 0, 1);
    }
    const bool avx2 = useAvx2();
    if (material) {
      if (avx2) runAvx2<Dual, true>(*this, xs, ys, zs, m, ds, ws.impl(), material + off);
      else runGeneric<Dual, true>(*this, xs, ys, zs, m, ds, ws.impl(), material + off);
    } else {
      if (avx2) runAvx2<Dual, false>(*this, xs, ys, zs, m, ds, ws.impl(), nullptr);
      else runGeneric<Dual, false>(*this, xs, ys, zs, m, ds, ws.impl(), nullptr);
    }
    for (size_t i = 0; i < m; ++i) {
      if (dist) dist[off + i] = ds[i].v;
      out[off + i] = Vec3(ds[i].gx, ds[i].gy, ds[i].gz);
    }
  }
  counter_->add(n);
}

Vec3 Program::analyticGradient(const Vec3& p) const {
  Workspace ws = workspace();
  Vec3 g;
  analyticGradients(&p, 1, nullptr, &g, ws);
  return g;
}

}  // namespace sdfkit::eval
