// Batch evaluation kernels. Each instruction is one loop over the batch with
// restrict-qualified arrays so that GCC vectorises it; the switch over opcodes runs once
// per instruction per batch, not per point.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>

#include "eval/counter.h"
#include "eval/program.h"

namespace sdfkit::eval {

struct Workspace::Impl {
  std::vector<float> pointsF, valuesF;
  std::vector<double> pointsD, valuesD;
  std::vector<int32_t> materials;
  std::vector<double> blend;  // 5 channels (r, g, b, metallic, roughness) per value register
  template <typename T> std::vector<T>& points();
  template <typename T> std::vector<T>& values();
};
template <> std::vector<float>& Workspace::Impl::points<float>() { return pointsF; }
template <> std::vector<double>& Workspace::Impl::points<double>() { return pointsD; }
template <> std::vector<float>& Workspace::Impl::values<float>() { return valuesF; }
template <> std::vector<double>& Workspace::Impl::values<double>() { return valuesD; }

Workspace::Workspace(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Workspace::~Workspace() = default;
Workspace::Workspace(Workspace&&) noexcept = default;
Workspace& Workspace::operator=(Workspace&&) noexcept = default;

Workspace Program::workspace() const { return Workspace(std::make_unique<Workspace::Impl>()); }

uint64_t Program::evaluationCount() const { return counter_ ? counter_->evaluations.load() : 0; }
void Program::resetEvaluationCount() const {
  if (counter_) counter_->evaluations = 0;
}

namespace {

constexpr size_t B = Program::kBatch;

template <typename T, bool WithMaterial, bool WithBlend = false>
void run(const Program& prog, const T* xIn, const T* yIn, const T* zIn, size_t n, T* out, Workspace::Impl& ws,
         int32_t* matOut, MaterialSample* blendOut = nullptr) {
  static_assert(!WithBlend || WithMaterial, "blending needs material ids");
  const int np = prog.pointRegisters(), nv = prog.valueRegisters();
  auto& P = ws.points<T>();
  auto& V = ws.values<T>();
  if (P.size() < size_t(np) * 3 * B) P.resize(size_t(np) * 3 * B);
  if (V.size() < size_t(nv) * B) V.resize(size_t(nv) * B);
  if (WithMaterial && ws.materials.size() < size_t(nv) * B) ws.materials.resize(size_t(nv) * B);
  auto PX = [&](int r) { return P.data() + size_t(r) * 3 * B; };
  auto PY = [&](int r) { return P.data() + size_t(r) * 3 * B + B; };
  auto PZ = [&](int r) { return P.data() + size_t(r) * 3 * B + 2 * B; };
  auto VAL = [&](int r) { return V.data() + size_t(r) * B; };
  auto MAT = [&](int r) { return ws.materials.data() + size_t(r) * B; };
  if (WithBlend && ws.blend.size() < size_t(nv) * B * 5) ws.blend.resize(size_t(nv) * B * 5);
  auto BL = [&](int r, size_t i) { return ws.blend.data() + (size_t(r) * B + i) * 5; };
  const std::vector<Material>& mats = prog.materials();
  const double* params = prog.params().data();

  std::memcpy(PX(0), xIn, n * sizeof(T));
  std::memcpy(PY(0), yIn, n * sizeof(T));
  std::memcpy(PZ(0), zIn, n * sizeof(T));

  for (const Instr& in : prog.code()) {
    const double* pr = params + in.param;
    switch (in.op) {
      case Op::Sphere: {
        const T* __restrict x = PX(in.a); const T* __restrict y = PY(in.a); const T* __restrict z = PZ(in.a);
        T* __restrict d = VAL(in.dst);
        const T r = T(pr[0]);
        for (size_t i = 0; i < n; ++i) d[i] = std::sqrt(x[i] * x[i] + y[i] * y[i] + z[i] * z[i]) - r;
        break;
      }
      case Op::Box:
      case Op::RoundBox: {
        const T* __restrict x = PX(in.a); const T* __restrict y = PY(in.a); const T* __restrict z = PZ(in.a);
        T* __restrict d = VAL(in.dst);
        const T rr = in.op == Op::RoundBox ? T(pr[3]) : T(0);
        const T bx = T(pr[0]) - rr, by = T(pr[1]) - rr, bz = T(pr[2]) - rr;
        for (size_t i = 0; i < n; ++i) {
          T qx = std::abs(x[i]) - bx, qy = std::abs(y[i]) - by, qz = std::abs(z[i]) - bz;
          T mx = std::max(qx, T(0)), my = std::max(qy, T(0)), mz = std::max(qz, T(0));
          d[i] = std::sqrt(mx * mx + my * my + mz * mz) + std::min(std::max(qx, std::max(qy, qz)), T(0)) - rr;
        }
        break;
      }
      case Op::Torus: {
        const T* __restrict x = PX(in.a); const T* __restrict y = PY(in.a); const T* __restrict z = PZ(in.a);
        T* __restrict d = VAL(in.dst);
        const T R = T(pr[0]), r = T(pr[1]);
        for (size_t i = 0; i < n; ++i) {
          T qx = std::sqrt(x[i] * x[i] + z[i] * z[i]) - R;
          d[i] = std::sqrt(qx * qx + y[i] * y[i]) - r;
        }
        break;
      }
      case Op::Capsule: {
        const T* __restrict x = PX(in.a); const T* __restrict y = PY(in.a); const T* __restrict z = PZ(in.a);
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
          d[i] = std::sqrt(ex * ex + ey * ey + ez * ez) - r;
        }
        break;
      }
      case Op::Cylinder: {
        const T* __restrict x = PX(in.a); const T* __restrict y = PY(in.a); const T* __restrict z = PZ(in.a);
        T* __restrict d = VAL(in.dst);
        const T r = T(pr[0]), h = T(pr[1]);
        for (size_t i = 0; i < n; ++i) {
          T dx = std::sqrt(x[i] * x[i] + z[i] * z[i]) - r, dy = std::abs(y[i]) - h;
          T mx = std::max(dx, T(0)), my = std::max(dy, T(0));
          d[i] = std::min(std::max(dx, dy), T(0)) + std::sqrt(mx * mx + my * my);
        }
        break;
      }
      case Op::Plane: {
        const T* __restrict x = PX(in.a); const T* __restrict y = PY(in.a); const T* __restrict z = PZ(in.a);
        T* __restrict d = VAL(in.dst);
        const T nx = T(pr[0]), ny = T(pr[1]), nz = T(pr[2]), o = T(pr[3]);
        for (size_t i = 0; i < n; ++i) d[i] = x[i] * nx + y[i] * ny + z[i] * nz + o;
        break;
      }
      case Op::Gyroid:
      case Op::SchwarzP: {
        const T* __restrict x = PX(in.a); const T* __restrict y = PY(in.a); const T* __restrict z = PZ(in.a);
        T* __restrict d = VAL(in.dst);
        const T k = T(pr[0]), inv = T(pr[1]), th = T(pr[2]);
        if (in.op == Op::Gyroid) {
          for (size_t i = 0; i < n; ++i) {
            T sx = std::sin(k * x[i]), cx = std::cos(k * x[i]), sy = std::sin(k * y[i]), cy = std::cos(k * y[i]);
            T sz = std::sin(k * z[i]), cz = std::cos(k * z[i]);
            d[i] = std::abs(sx * cy + sy * cz + sz * cx) * inv - th;
          }
        } else {
          for (size_t i = 0; i < n; ++i)
            d[i] = std::abs(std::cos(k * x[i]) + std::cos(k * y[i]) + std::cos(k * z[i])) * inv - th;
        }
        break;
      }
      case Op::Affine: {
        const T* __restrict x = PX(in.a); const T* __restrict y = PY(in.a); const T* __restrict z = PZ(in.a);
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
        const T* src[3] = {PX(in.a), PY(in.a), PZ(in.a)};
        T* dst[3] = {PX(in.dst), PY(in.dst), PZ(in.dst)};
        for (int axis = 0; axis < 3; ++axis) {
          const T* __restrict s = src[axis];
          T* __restrict o = dst[axis];
          if (mask & (1u << axis)) {
            for (size_t i = 0; i < n; ++i) o[i] = std::abs(s[i]);
          } else {
            std::memcpy(o, s, n * sizeof(T));
          }
        }
        break;
      }
      case Op::Scale: {
        T* __restrict d = VAL(in.dst);
        const T s = T(pr[0]);
        for (size_t i = 0; i < n; ++i) d[i] *= s;
        break;
      }
      case Op::Min:
      case Op::Max:
      case Op::Subtract: {
        T* __restrict a = VAL(in.a);
        const T* __restrict b = VAL(in.b);
        T* __restrict d = VAL(in.dst);
        if (WithMaterial) {
          int32_t* ma = MAT(in.a);
          const int32_t* mb = MAT(in.b);
          for (size_t i = 0; i < n; ++i) {
            bool takeB = in.op == Op::Min ? b[i] < a[i]
                       : in.op == Op::Max ? b[i] > a[i]
                                          : (-b[i] > a[i] && mb[i] != 0);
            // Written to dst: pruned programs use Min(dst, b, b) to forward b into dst.
            MAT(in.dst)[i] = takeB ? mb[i] : ma[i];
            if (WithBlend && takeB) std::memcpy(BL(in.dst, i), BL(in.b, i), 5 * sizeof(double));
            else if (WithBlend && in.dst != in.a) std::memcpy(BL(in.dst, i), BL(in.a, i), 5 * sizeof(double));
          }
        }
        if (in.op == Op::Min) for (size_t i = 0; i < n; ++i) d[i] = std::min(a[i], b[i]);
        else if (in.op == Op::Max) for (size_t i = 0; i < n; ++i) d[i] = std::max(a[i], b[i]);
        else for (size_t i = 0; i < n; ++i) d[i] = std::max(a[i], -b[i]);
        break;
      }
      case Op::SmoothMin:
      case Op::SmoothMax:
      case Op::SmoothSubtract: {
        // smin(a, b) = mix(b, a, h) - k h (1 - h), h = clamp(0.5 + 0.5 (b - a) / k, 0, 1);
        // smax(a, b) = -smin(-a, -b); smooth difference = smax(a, -b).
        T* __restrict a = VAL(in.a);
        const T* __restrict b = VAL(in.b);
        T* __restrict d = VAL(in.dst);
        const T k = T(pr[0]), invk = T(1.0 / pr[0]);
        const T sg = in.op == Op::SmoothMin ? T(1) : T(-1);        // sign applied to both operands
        const T sb = in.op == Op::SmoothSubtract ? T(-1) : T(1);   // extra sign of b
        int32_t* ma = WithMaterial ? MAT(in.a) : nullptr;
        const int32_t* mb = WithMaterial ? MAT(in.b) : nullptr;
        for (size_t i = 0; i < n; ++i) {
          T av = sg * a[i], bv = sg * sb * b[i];
          T h = std::min(std::max(T(0.5) + T(0.5) * (bv - av) * invk, T(0)), T(1));
          T r = bv + (av - bv) * h - k * h * (T(1) - h);
          if (WithMaterial) {
            bool keepA = in.op == Op::SmoothSubtract && mb[i] == 0;
            bool takeB = h < T(0.5) && !keepA;
            ma[i] = takeB ? mb[i] : ma[i];
            if (WithBlend && !keepA) {  // mix(b, a, h), as for the distance
              double* ba = BL(in.a, i);
              const double* bb = BL(in.b, i);
              for (int c = 0; c < 5; ++c) ba[c] = bb[c] + (ba[c] - bb[c]) * double(h);
            }
          }
          d[i] = sg * r;
        }
        break;
      }
    }
    if (WithMaterial && static_cast<int>(in.op) <= static_cast<int>(Op::SchwarzP)) {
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

template <typename T>
void evalChunks(const Program& prog, const T* x, const T* y, const T* z, size_t n, T* d, Workspace& ws,
                int32_t* material) {
  for (size_t off = 0; off < n; off += B) {
    size_t m = std::min(B, n - off);
    if (material) run<T, true>(prog, x + off, y + off, z + off, m, d + off, ws.impl(), material + off);
    else run<T, false>(prog, x + off, y + off, z + off, m, d + off, ws.impl(), nullptr);
  }
}

}  // namespace

void Program::eval(const float* x, const float* y, const float* z, size_t n, float* d, Workspace& ws,
                   int32_t* material) const {
  evalChunks(*this, x, y, z, n, d, ws, material);
  counter_->evaluations.fetch_add(n, std::memory_order_relaxed);
}

void Program::eval(const double* x, const double* y, const double* z, size_t n, double* d, Workspace& ws,
                   int32_t* material) const {
  evalChunks(*this, x, y, z, n, d, ws, material);
  counter_->evaluations.fetch_add(n, std::memory_order_relaxed);
}

void Program::evalMaterials(const double* x, const double* y, const double* z, size_t n, double* d,
                            MaterialSample* out, Workspace& ws) const {
  for (size_t off = 0; off < n; off += B) {
    size_t m = std::min(B, n - off);
    run<double, true, true>(*this, x + off, y + off, z + off, m, d + off, ws.impl(), nullptr, out + off);
  }
  counter_->evaluations.fetch_add(n, std::memory_order_relaxed);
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
  gradients(&p, 1, &g, ws);
  if (h > 0) {  // explicit step requested: recompute with that step
    double xs[6], ys[6], zs[6], ds[6];
    for (int a = 0; a < 3; ++a)
      for (int s = 0; s < 2; ++s) {
        Vec3 q = p;
        q[a] += s ? -h : h;
        xs[a * 2 + s] = q.x; ys[a * 2 + s] = q.y; zs[a * 2 + s] = q.z;
      }
    eval(xs, ys, zs, 6, ds, ws);
    g = Vec3(ds[0] - ds[1], ds[2] - ds[3], ds[4] - ds[5]) / (2 * h);
  }
  return g;
}

void Program::gradients(const Vec3* pts, size_t n, Vec3* out, Workspace& ws) const {
  constexpr size_t kPts = B / 6;
  double xs[B], ys[B], zs[B], ds[B];
  for (size_t off = 0; off < n; off += kPts) {
    size_t m = std::min(kPts, n - off);
    for (size_t i = 0; i < m; ++i) {
      const Vec3& p = pts[off + i];
      double h = 1e-6 * std::max(1.0, std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)}));
      for (int a = 0; a < 3; ++a)
        for (int s = 0; s < 2; ++s) {
          Vec3 q = p;
          q[a] += s ? -h : h;
          size_t j = i * 6 + size_t(a) * 2 + size_t(s);
          xs[j] = q.x; ys[j] = q.y; zs[j] = q.z;
        }
    }
    eval(xs, ys, zs, m * 6, ds, ws);
    for (size_t i = 0; i < m; ++i) {
      const Vec3& p = pts[off + i];
      double h = 1e-6 * std::max(1.0, std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)}));
      const double* d = ds + i * 6;
      out[off + i] = Vec3(d[0] - d[1], d[2] - d[3], d[4] - d[5]) / (2 * h);
    }
  }
}

}  // namespace sdfkit::eval
