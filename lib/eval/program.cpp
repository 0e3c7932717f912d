// Batch evaluation kernels, generated from the op formulas of eval/formulas.h: each instruction
// is one loop over the batch with restrict-qualified arrays so that GCC vectorises it; the
// switch over opcodes (visitOp) runs once per instruction per batch, not per point.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>

#include "eval/counter.h"
#include "eval/dual.h"
#include "eval/formulas.h"
#include "eval/program.h"

namespace sdfkit::eval {

struct Workspace::Impl {
  std::vector<float> pointsF, valuesF;
  std::vector<double> pointsD, valuesD;
  std::vector<Dual> pointsG, valuesG;
  std::vector<int32_t> materials;
  std::vector<double> custom;  // custom functions' double points and values (Kernel::custom)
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

/// The batch evaluator of one program run: the register file of a batch and, per op kind, the
/// loop that applies an op's formula (eval/formulas.h) to every point of the batch. Visited by
/// visitOp() once per instruction; the switch over opcodes runs once per instruction per batch,
/// not per point, and each loop is a tight loop over restrict-qualified arrays that GCC
/// vectorises. Every member is always inlined into run(), so each instruction-set variant below
/// (runGeneric, runAvx2) holds its own copy of every kernel, compiled for that instruction set.
template <typename T, bool WithMaterial, bool WithBlend, bool Wide = false>
struct Kernel {
  T* P;                 // point registers >= 1: x, y, z arrays of B each
  T* V;                 // value registers: B each
  int32_t* M;           // material ids per value register (WithMaterial)
  double* BLD;          // 5 blend channels (r, g, b, metallic, roughness) per point per value register
  const T *xIn, *yIn, *zIn;  // point register 0: the caller's arrays themselves (no copy)
  size_t n;
  const std::vector<Material>* mats;
  const Instr* in = nullptr;
  const double* pr = nullptr;  // the instruction's parameters
  const std::vector<std::shared_ptr<const sdf::CustomFunction>>* customs = nullptr;
  std::vector<double>* scratch = nullptr;  // Kernel::custom's buffers
  size_t stride = B;  // points per register: B, or (Wide) the batch of a program with custom functions

  [[gnu::always_inline]] size_t S() const {
    if constexpr (Wide) return stride;
    else return B;
  }
  [[gnu::always_inline]] T* PX(int r) const { return P + size_t(r) * 3 * S(); }
  [[gnu::always_inline]] T* PY(int r) const { return P + size_t(r) * 3 * S() + S(); }
  [[gnu::always_inline]] T* PZ(int r) const { return P + size_t(r) * 3 * S() + 2 * S(); }
  [[gnu::always_inline]] const T* PIX(int r) const { return r == 0 ? xIn : PX(r); }
  [[gnu::always_inline]] const T* PIY(int r) const { return r == 0 ? yIn : PY(r); }
  [[gnu::always_inline]] const T* PIZ(int r) const { return r == 0 ? zIn : PZ(r); }
  [[gnu::always_inline]] T* VAL(int r) const { return V + size_t(r) * S(); }
  [[gnu::always_inline]] int32_t* MAT(int r) const { return M + size_t(r) * S(); }
  [[gnu::always_inline]] double* BL(int r, size_t i) const { return BLD + (size_t(r) * S() + i) * 5; }

  /// value[dst] = F(point[a]); the primitive's material tags value[dst].
  template <template <typename> class F> [[gnu::always_inline]] void primitive() {
    const T* __restrict x = PIX(in->a); const T* __restrict y = PIY(in->a); const T* __restrict z = PIZ(in->a);
    T* __restrict d = VAL(in->dst);
    const size_t m = n;
    if constexpr (std::is_same_v<F<T>, formula::Custom<T>>) {
      custom(x, y, z, d);
    } else {
      const F<T> f(pr);
      for (size_t i = 0; i < m; ++i) d[i] = f(x[i], y[i], z[i]);
    }
    if (!WithMaterial) return;
    int32_t* mt = MAT(in->dst);
    for (size_t i = 0; i < m; ++i) mt[i] = in->material;
    if (!WithBlend) return;
    const std::vector<Material>& ms = *mats;
    const Material& mtl = ms[size_t(in->material) < ms.size() ? size_t(in->material) : 0];
    const double ch[5] = {mtl.baseColor.x, mtl.baseColor.y, mtl.baseColor.z, mtl.metallic, mtl.roughness};
    for (size_t i = 0; i < m; ++i) std::memcpy(BL(in->dst, i), ch, sizeof ch);
  }

  /// A custom function over the whole batch, in double precision. Dual: the value at the point
  /// and the gradient by central differences (relative step 1e-6, as Program::gradients), chained
  /// through the point's Jacobian.
  [[gnu::noinline]] void custom(const T* x, const T* y, const T* z, T* d) const {
    const sdf::CustomFunction& fn = *(*customs)[size_t(pr[0])];
    std::vector<double>& buf = *scratch;
    if constexpr (std::is_same_v<T, double>) {
      fn.evaluate(x, y, z, n, d);
    } else if constexpr (std::is_same_v<T, float>) {
      buf.resize(4 * n);
      double *bx = buf.data(), *by = bx + n, *bz = by + n, *bd = bz + n;
      for (size_t i = 0; i < n; ++i) bx[i] = x[i], by[i] = y[i], bz[i] = z[i];
      fn.evaluate(bx, by, bz, n, bd);
      for (size_t i = 0; i < n; ++i) d[i] = float(bd[i]);
    } else {
      // The function's own gradients when it has them (a mesh node's), chained the same way.
      buf.resize(7 * n);
      {
        double *bx = buf.data(), *by = bx + n, *bz = by + n, *bd = bz + n, *gx = bd + n, *gy = gx + n, *gz = gy + n;
        for (size_t i = 0; i < n; ++i) bx[i] = x[i].v, by[i] = y[i].v, bz[i] = z[i].v;
        if (fn.evaluateGradients(bx, by, bz, n, bd, gx, gy, gz)) {
          for (size_t i = 0; i < n; ++i) {
            const double fx = gx[i], fy = gy[i], fz = gz[i];
            d[i] = Dual(bd[i], fx * x[i].gx + fy * y[i].gx + fz * z[i].gx, fx * x[i].gy + fy * y[i].gy + fz * z[i].gy,
                        fx * x[i].gz + fy * y[i].gz + fz * z[i].gz);
          }
          return;
        }
      }
      const size_t k = 7 * n;
      buf.resize(5 * k);
      double *bx = buf.data(), *by = bx + k, *bz = by + k, *bd = bz + k, *hs = bd + k;
      for (size_t i = 0; i < n; ++i) {
        const double px = x[i].v, py = y[i].v, pz = z[i].v;
        const double h = 1e-6 * std::max(1.0, std::max({std::abs(px), std::abs(py), std::abs(pz)}));
        hs[i] = h;
        for (size_t j = 0; j < 7; ++j) {
          const size_t at = i * 7 + j;
          bx[at] = px + (j == 1 ? h : j == 2 ? -h : 0.0);
          by[at] = py + (j == 3 ? h : j == 4 ? -h : 0.0);
          bz[at] = pz + (j == 5 ? h : j == 6 ? -h : 0.0);
        }
      }
      for (size_t off = 0; off < k; off += Program::kWideBatch)  // at most kWideBatch points per call
        fn.evaluate(bx + off, by + off, bz + off, std::min(Program::kWideBatch, k - off), bd + off);
      for (size_t i = 0; i < n; ++i) {
        const double* v = bd + i * 7;
        const double inv = 1.0 / (2.0 * hs[i]);
        const double fx = (v[1] - v[2]) * inv, fy = (v[3] - v[4]) * inv, fz = (v[5] - v[6]) * inv;
        d[i] = Dual(v[0], fx * x[i].gx + fy * y[i].gx + fz * z[i].gx, fx * x[i].gy + fy * y[i].gy + fz * z[i].gy,
                    fx * x[i].gz + fy * y[i].gz + fz * z[i].gz);
      }
    }
  }

  /// point[dst] = F(point[a]).
  template <template <typename> class F> [[gnu::always_inline]] void pointOp() {
    const T* __restrict x = PIX(in->a); const T* __restrict y = PIY(in->a); const T* __restrict z = PIZ(in->a);
    T* __restrict ox = PX(in->dst); T* __restrict oy = PY(in->dst); T* __restrict oz = PZ(in->dst);
    const F<T> f(pr);
    const size_t m = n;
    // For speed only (same bytes): GCC spills the affine formula object's twelve members in the
    // AVX2 clone; the matrix in local constants stays in registers. Not a pattern to copy for
    // other formulas without a measurement (docs/benchmarks.md, the library refactor).
    if constexpr (std::is_same_v<F<T>, formula::Affine<T>>) {
      const T m00 = f.m00, m01 = f.m01, m02 = f.m02, m10 = f.m10, m11 = f.m11, m12 = f.m12, m20 = f.m20, m21 = f.m21,
              m22 = f.m22, tx = f.tx, ty = f.ty, tz = f.tz;
      for (size_t i = 0; i < m; ++i) {
        const formula::Point<T> q =
            formula::Affine<T>::apply(x[i], y[i], z[i], m00, m01, m02, m10, m11, m12, m20, m21, m22, tx, ty, tz);
        ox[i] = q.x;
        oy[i] = q.y;
        oz[i] = q.z;
      }
      return;
    }
    for (size_t i = 0; i < m; ++i) {
      const formula::Point<T> q = f(x[i], y[i], z[i]);
      ox[i] = q.x;
      oy[i] = q.y;
      oz[i] = q.z;
    }
  }

  /// point[dst].axis = F.axis(axis)(point[a].axis), one loop per axis (copies for identity axes).
  template <template <typename> class F> [[gnu::always_inline]] void axisOp() {
    const F<T> f(pr);
    const T* src[3] = {PIX(in->a), PIY(in->a), PIZ(in->a)};
    T* dst[3] = {PX(in->dst), PY(in->dst), PZ(in->dst)};
    const size_t m = n;
    for (int axis = 0; axis < 3; ++axis) {
      const T* __restrict s = src[axis];
      T* __restrict o = dst[axis];
      const auto g = f.axis(axis);
      if (g.identity) {
        std::memcpy(o, s, m * sizeof(T));
      } else {
        for (size_t i = 0; i < m; ++i) o[i] = g(s[i]);
      }
    }
  }

  /// value[dst] = F(value[dst]).
  template <template <typename> class F> [[gnu::always_inline]] void valueOp() {
    T* __restrict d = VAL(in->dst);
    const F<T> f(pr);
    const size_t m = n;
    for (size_t i = 0; i < m; ++i) d[i] = f(d[i]);
  }

  /// value[dst] = F(value[dst], point[a]).
  template <template <typename> class F> [[gnu::always_inline]] void valuePointOp() {
    const T* __restrict x = PIX(in->a); const T* __restrict y = PIY(in->a); const T* __restrict z = PIZ(in->a);
    T* __restrict d = VAL(in->dst);
    const F<T> f(pr);
    const size_t m = n;
    for (size_t i = 0; i < m; ++i) d[i] = f(d[i], x[i], y[i], z[i]);
  }

  // Binary ops: dst is a (in place) as compiled, so a and d are not __restrict (they would
  // promise distinct arrays); GCC's runtime overlap check accepts d == a and takes the vector
  // loop. b never overlaps d (pruned programs forward b with Min(dst, b, b), dst != b).

  /// min / max / difference / xor: value[dst] = F(value[a], value[b]); the material of the
  /// operand that F selects.
  template <template <typename> class F> [[gnu::always_inline]] void select() {
    using Fm = F<T>;
    T* a = VAL(in->a);
    const T* __restrict b = VAL(in->b);
    T* d = VAL(in->dst);
    const Fm f(pr);
    const size_t m = n;
    if (WithMaterial) {
      int32_t* ma = MAT(in->a);
      const int32_t* mb = MAT(in->b);
      int32_t* md = MAT(in->dst);  // written to dst: pruned programs use Min(dst, b, b) to forward b
      for (size_t i = 0; i < m; ++i) {
        bool takeB = Fm::takeB(a[i], b[i]) && (!Fm::kSubtract || mb[i] != 0);
        md[i] = takeB ? mb[i] : ma[i];
        if (WithBlend && takeB) std::memcpy(BL(in->dst, i), BL(in->b, i), 5 * sizeof(double));
        else if (WithBlend && in->dst != in->a) std::memcpy(BL(in->dst, i), BL(in->a, i), 5 * sizeof(double));
      }
    }
    for (size_t i = 0; i < m; ++i) d[i] = f(a[i], b[i]);
  }

  /// Chamfer blends: materials as min / max / difference of the operands the union sees.
  template <template <typename> class F> [[gnu::always_inline]] void chamfer() {
    using Fm = F<T>;
    T* a = VAL(in->a);
    const T* __restrict b = VAL(in->b);
    T* d = VAL(in->dst);
    const Fm f(pr);
    int32_t* ma = WithMaterial ? MAT(in->a) : nullptr;
    const int32_t* mb = WithMaterial ? MAT(in->b) : nullptr;
    const size_t m = n;
    for (size_t i = 0; i < m; ++i) {
      const auto [av, bv] = f.operands(a[i], b[i]);
      if (WithMaterial) {
        bool takeB = bv < av && !(Fm::kSubtract && mb[i] == 0);
        ma[i] = takeB ? mb[i] : ma[i];
        if (WithBlend && takeB) std::memcpy(BL(in->a, i), BL(in->b, i), 5 * sizeof(double));
      }
      d[i] = f(av, bv);
    }
  }

  /// Smooth and exponential blends: materials switch at h = 1/2 and their parameters blend
  /// with the distance's weight h (mix(b, a, h)). The polynomial loop vectorises; the exp2 /
  /// log2 calls of the exponential one keep it scalar.
  template <template <typename> class F> [[gnu::always_inline]] void blend() {
    using Fm = F<T>;
    T* a = VAL(in->a);
    const T* __restrict b = VAL(in->b);
    T* d = VAL(in->dst);
    const Fm f(pr);
    int32_t* ma = WithMaterial ? MAT(in->a) : nullptr;
    const int32_t* mb = WithMaterial ? MAT(in->b) : nullptr;
    const size_t m = n;
    for (size_t i = 0; i < m; ++i) {
      const formula::Blended<T> r = f(a[i], b[i]);
      if (WithMaterial) {
        bool keepA = Fm::kSubtract && mb[i] == 0;
        bool takeB = r.h < T(0.5) && !keepA;
        ma[i] = takeB ? mb[i] : ma[i];
        if (WithBlend && !keepA) {
          double* ba = BL(in->a, i);
          const double* bb = BL(in->b, i);
          for (int c = 0; c < 5; ++c) ba[c] = bb[c] + (ba[c] - bb[c]) * val(r.h);
        }
      }
      d[i] = r.value;
    }
  }
};

/// Runs the program over one batch of n <= B points (Wide: of any n, registers of n points each;
/// for programs with custom functions, which are called once per batch).
template <typename T, bool WithMaterial, bool WithBlend = false, bool Wide = false>
[[gnu::always_inline]] inline void run(const Program& prog, const T* xIn, const T* yIn, const T* zIn, size_t n, T* out,
                                       Workspace::Impl& ws, int32_t* matOut, MaterialSample* blendOut = nullptr) {
  static_assert(!WithBlend || WithMaterial, "blending needs material ids");
  const int np = prog.pointRegisters(), nv = prog.valueRegisters();
  const size_t stride = Wide ? n : B;
  auto& P = ws.points<T>();
  auto& V = ws.values<T>();
  if (P.size() < size_t(np) * 3 * stride) P.resize(size_t(np) * 3 * stride);
  if (V.size() < size_t(nv) * stride) V.resize(size_t(nv) * stride);
  if (WithMaterial && ws.materials.size() < size_t(nv) * stride) ws.materials.resize(size_t(nv) * stride);
  if (WithBlend && ws.blend.size() < size_t(nv) * stride * 5) ws.blend.resize(size_t(nv) * stride * 5);
  Kernel<T, WithMaterial, WithBlend, Wide> k{P.data(), V.data(), ws.materials.data(), ws.blend.data(), xIn, yIn, zIn, n,
                                             &prog.materials()};
  k.customs = &prog.customFunctions();
  k.scratch = &ws.custom;
  k.stride = stride;
  const double* params = prog.params().data();
  for (const Instr& in : prog.code()) {
    k.in = &in;
    k.pr = params + in.param;
    visitOp(in.op, k);
  }
  std::memcpy(out, k.VAL(0), n * sizeof(T));
  if (WithMaterial && matOut) std::memcpy(matOut, k.MAT(0), n * sizeof(int32_t));
  if (WithBlend) {
    for (size_t i = 0; i < n; ++i) {
      const double* b = k.BL(0, i);
      blendOut[i].baseColor = Vec3(b[0], b[1], b[2]);
      blendOut[i].metallic = b[3];
      blendOut[i].roughness = b[4];
      blendOut[i].dominant = k.MAT(0)[i];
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

/// Programs with custom functions: generic kernels over wide batches (the functions' cost is per
/// call; the results are bitwise those of the batches of B).
template <typename T, bool WithMaterial, bool WithBlend = false>
[[gnu::noinline]] void runWide(const Program& prog, const T* x, const T* y, const T* z, size_t n, T* out,
                               Workspace::Impl& ws, int32_t* matOut, MaterialSample* blendOut = nullptr) {
  run<T, WithMaterial, WithBlend, true>(prog, x, y, z, n, out, ws, matOut, blendOut);
}

template <typename T>
void evalChunks(const Program& prog, const T* x, const T* y, const T* z, size_t n, T* d, Workspace& ws,
                int32_t* material) {
  if (prog.hasCustom()) {
    for (size_t off = 0; off < n; off += Program::kWideBatch) {
      size_t m = std::min(Program::kWideBatch, n - off);
      if (material) runWide<T, true>(prog, x + off, y + off, z + off, m, d + off, ws.impl(), material + off);
      else runWide<T, false>(prog, x + off, y + off, z + off, m, d + off, ws.impl(), nullptr);
    }
    return;
  }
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
  const size_t chunk = hasCustom() ? kWideBatch : B;
  for (size_t off = 0; off < n; off += chunk) {
    size_t m = std::min(chunk, n - off);
    if (hasCustom()) runWide<double, true, true>(*this, x + off, y + off, z + off, m, d + off, ws.impl(), nullptr, out + off);
    else run<double, true, true>(*this, x + off, y + off, z + off, m, d + off, ws.impl(), nullptr, out + off);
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
  // Programs with custom functions: 6 points per gradient in one call for the whole chunk.
  const size_t kPts = hasCustom() ? kWideBatch / 6 : B / 6;
  double xsB[B], ysB[B], zsB[B], dsB[B], hsB[B / 6];
  double *xs = xsB, *ys = ysB, *zs = zsB, *ds = dsB, *hs = hsB;
  std::vector<double> wide;
  if (hasCustom()) {
    wide.resize(size_t(6 * 4 + 1) * kPts);
    xs = wide.data(), ys = xs + 6 * kPts, zs = ys + 6 * kPts, ds = zs + 6 * kPts, hs = ds + 6 * kPts;
  }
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
  Dual xsB[B], ysB[B], zsB[B], dsB[B];
  Dual *xs = xsB, *ys = ysB, *zs = zsB, *ds = dsB;
  const size_t chunk = hasCustom() ? std::min(n, kWideBatch) : B;
  std::vector<Dual> wide;
  if (hasCustom()) {
    wide.resize(4 * chunk);
    xs = wide.data(), ys = xs + chunk, zs = ys + chunk, ds = zs + chunk;
  }
  for (size_t off = 0; off < n; off += chunk) {
    size_t m = std::min(chunk, n - off);
    for (size_t i = 0; i < m; ++i) {
      const Vec3& p = pts[off + i];
      xs[i] = Dual(p.x, 1, 0, 0);
      ys[i] = Dual(p.y, 0, 1, 0);
      zs[i] = Dual(p.z, 0, 0, 1);
    }
    const bool avx2 = useAvx2();
    if (hasCustom()) {
      if (material) runWide<Dual, true>(*this, xs, ys, zs, m, ds, ws.impl(), material + off);
      else runWide<Dual, false>(*this, xs, ys, zs, m, ds, ws.impl(), nullptr);
    } else if (material) {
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
