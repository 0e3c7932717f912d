// Determinism of the batch kernels: the same point must give the same bytes whichever code path
// evaluates it. A batch runs the vectorised loop body for most points and the scalar remainder
// loop for the rest; one point at a time runs only the scalar code. Any difference between the two
// (fused multiply-add in one and not the other, approximate reciprocals, reassociation) shows up
// here as a bitwise mismatch.
#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "eval/program.h"
#include "sdf/scene.h"
#include "test_util.h"

using namespace sdfkit;

namespace {

struct Points {
  std::vector<float> xf, yf, zf;
  std::vector<double> xd, yd, zd;
  std::vector<Vec3> p;
};

/// n points in the scene's bounds grown by 20% on every side (where the surface and its
/// neighbourhood are: every branch of the min / max and clamp selects gets taken).
Points scenePoints(const eval::Program& prog, const sdf::Scene& sc, size_t n, unsigned seed) {
  Aabb b = sc.bounds ? *sc.bounds : prog.bounds();
  if (!b.finite()) b = {Vec3(-3.0), Vec3(3.0)};
  std::mt19937 rng(seed);
  Points pts;
  for (size_t i = 0; i < n; ++i) {
    Vec3 q;
    for (int a = 0; a < 3; ++a) {
      double e = 0.2 * (b.max[a] - b.min[a]);
      q[a] = std::uniform_real_distribution<double>(b.min[a] - e, b.max[a] + e)(rng);
    }
    pts.p.push_back(q);
    pts.xd.push_back(q.x); pts.yd.push_back(q.y); pts.zd.push_back(q.z);
    pts.xf.push_back(float(q.x)); pts.yf.push_back(float(q.y)); pts.zf.push_back(float(q.z));
  }
  return pts;
}

/// Restores the automatic kernel choice when a test leaves.
struct KernelIsaGuard {
  ~KernelIsaGuard() { eval::setKernelIsa(eval::KernelIsa::Auto); }
};

template <typename T>
size_t countBitwiseDifferences(const std::vector<T>& a, const std::vector<T>& b) {
  size_t bad = 0;
  for (size_t i = 0; i < a.size(); ++i) bad += std::memcmp(&a[i], &b[i], sizeof(T)) != 0;
  return bad;
}

}  // namespace

// Batched (vector loops) against one point per call (scalar loops), float and double, distances
// and material ids, on every example scene. Batches of 1000 points also start at an odd offset,
// so that the vector loops see misaligned arrays and different remainders. Run for each kernel
// variant this CPU can execute.
TEST(Determinism, BatchedEvaluationIsBitwiseThePointwiseOne) {
  KernelIsaGuard guard;
  for (eval::KernelIsa isa : {eval::KernelIsa::Generic, eval::KernelIsa::Avx2}) {
  if (!eval::setKernelIsa(isa)) continue;
  SCOPED_TRACE(isa == eval::KernelIsa::Avx2 ? "AVX2 kernels" : "generic kernels");
  for (const std::string& name : test::catalogueScenes()) {
    sdf::Scene sc = sdf::loadSceneFile(test::scenePath(name));
    eval::Program prog = eval::compile(sc);
    const size_t n = 1000;
    Points pts = scenePoints(prog, sc, n, 17);
    auto ws = prog.workspace();

    std::vector<float> df(n), df1(n), dfOff(n);
    std::vector<double> dd(n), dd1(n);
    std::vector<int32_t> mf(n), mf1(n), md(n), md1(n);
    prog.eval(pts.xf.data(), pts.yf.data(), pts.zf.data(), n, df.data(), ws, mf.data());
    prog.eval(pts.xd.data(), pts.yd.data(), pts.zd.data(), n, dd.data(), ws, md.data());
    dfOff[0] = df[0];
    prog.eval(pts.xf.data() + 1, pts.yf.data() + 1, pts.zf.data() + 1, n - 1, dfOff.data() + 1, ws);
    for (size_t i = 0; i < n; ++i) {
      prog.eval(&pts.xf[i], &pts.yf[i], &pts.zf[i], 1, &df1[i], ws, &mf1[i]);
      prog.eval(&pts.xd[i], &pts.yd[i], &pts.zd[i], 1, &dd1[i], ws, &md1[i]);
    }
    EXPECT_EQ(countBitwiseDifferences(df, df1), 0u) << name << ": float batch vs pointwise";
    EXPECT_EQ(countBitwiseDifferences(dfOff, df1), 0u) << name << ": float batch at an odd offset vs pointwise";
    EXPECT_EQ(countBitwiseDifferences(dd, dd1), 0u) << name << ": double batch vs pointwise";
    EXPECT_EQ(countBitwiseDifferences(mf, mf1), 0u) << name << ": float material ids";
    EXPECT_EQ(countBitwiseDifferences(md, md1), 0u) << name << ": double material ids";
    // Without material tracking the distance kernels are the other instantiation.
    std::vector<float> dfNoMat(n);
    prog.eval(pts.xf.data(), pts.yf.data(), pts.zf.data(), n, dfNoMat.data(), ws);
    EXPECT_EQ(countBitwiseDifferences(dfNoMat, df1), 0u) << name << ": float without materials";
  }
  }
}

// The AVX2 kernels against the generic (SSE2) ones, bitwise: float and double, with and without
// material ids, 4000 points per example scene (whole batches, so mostly the 8- and 4-wide loop
// bodies). Fails if the variants round differently anywhere (an FMA in one of them, a different
// sqrt or division, a vectorised libm call).
TEST(Determinism, Avx2KernelsAreBitwiseTheGenericOnes) {
  KernelIsaGuard guard;
  if (!eval::setKernelIsa(eval::KernelIsa::Avx2)) GTEST_SKIP() << "no AVX2 on this CPU";
  for (const std::string& name : test::catalogueScenes()) {
    sdf::Scene sc = sdf::loadSceneFile(test::scenePath(name));
    eval::Program prog = eval::compile(sc);
    const size_t n = 4000;
    Points pts = scenePoints(prog, sc, n, 23);
    auto ws = prog.workspace();
    struct Out {
      std::vector<float> f, fm;
      std::vector<double> d, dm;
      std::vector<int32_t> mf, md;
    } out[2];
    const eval::KernelIsa isas[2] = {eval::KernelIsa::Generic, eval::KernelIsa::Avx2};
    for (int v = 0; v < 2; ++v) {
      ASSERT_TRUE(eval::setKernelIsa(isas[v]));
      ASSERT_EQ(eval::kernelIsa(), isas[v]);
      Out& o = out[v];
      o.f.resize(n); o.fm.resize(n); o.d.resize(n); o.dm.resize(n); o.mf.resize(n); o.md.resize(n);
      prog.eval(pts.xf.data(), pts.yf.data(), pts.zf.data(), n, o.f.data(), ws);
      prog.eval(pts.xf.data(), pts.yf.data(), pts.zf.data(), n, o.fm.data(), ws, o.mf.data());
      prog.eval(pts.xd.data(), pts.yd.data(), pts.zd.data(), n, o.d.data(), ws);
      prog.eval(pts.xd.data(), pts.yd.data(), pts.zd.data(), n, o.dm.data(), ws, o.md.data());
    }
    EXPECT_EQ(countBitwiseDifferences(out[0].f, out[1].f), 0u) << name << ": float distances";
    EXPECT_EQ(countBitwiseDifferences(out[0].fm, out[1].fm), 0u) << name << ": float distances (material path)";
    EXPECT_EQ(countBitwiseDifferences(out[0].d, out[1].d), 0u) << name << ": double distances";
    EXPECT_EQ(countBitwiseDifferences(out[0].dm, out[1].dm), 0u) << name << ": double distances (material path)";
    EXPECT_EQ(countBitwiseDifferences(out[0].mf, out[1].mf), 0u) << name << ": float material ids";
    EXPECT_EQ(countBitwiseDifferences(out[0].md, out[1].md), 0u) << name << ": double material ids";
  }
}
