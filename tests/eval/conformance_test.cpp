// Conformance: every node type of the catalogue (tests/eval/catalogue.h) through every evaluator.
// The evaluators are generated from one formula per op (lib/eval/formulas.h); this suite checks
// that each generated evaluator agrees with the others:
//  - the catalogue names every node type (sdf::allTypeNames) and its programs hold every Op;
//  - batch kernels: the generic and AVX2 variants give bitwise the same float and double values,
//    materials, and Dual values and gradients (analytic gradients run on both variants too);
//  - pointwise: Program::distance equals the batch double value bitwise, and for a lone primitive
//    the pointwise formula (primitiveAt, used by LocalBounds) equals the batch value bitwise in
//    float, double and Dual;
//  - analytic gradients match central differences away from kinks, on both variants;
//  - LocalBounds over random boxes and segments contains every sampled value, and no sampled
//    pair changes faster than the returned Lipschitz bound (for a node the walker does not know,
//    LocalBounds returns the global bound: the containment is skipped, the slopes are checked);
//  - pruneForBox gives bitwise the same values and materials inside random boxes (skipped for a
//    node the walker does not know: pruneForBox returns its program unchanged);
//  - pruneForBox drops a distant sphere united with the node in boxes near the node's surface,
//    with the same values in the box.
// Seeded RNGs throughout: a failure reproduces.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <regex>
#include <set>

#include "catalogue.h"
#include "eval/dual.h"
#include "eval/formulas.h"
#include "eval/interval.h"
#include "eval/program.h"
#include "eval/prune.h"
#include "sdf/scene.h"

using namespace sdfkit;
using sdfkit::test::catalogue;
using sdfkit::test::Entry;

namespace {

/// Node type names written in a JSON snippet (independent of the scene model's representation).
std::set<std::string> typeNamesIn(const std::string& json) {
  std::set<std::string> names;
  static const std::regex re(R"re("type"\s*:\s*"([a-z0-9_]+)")re");
  for (auto it = std::sregex_iterator(json.begin(), json.end(), re); it != std::sregex_iterator(); ++it)
    names.insert((*it)[1].str());
  return names;
}

eval::Program compileEntry(const Entry& e) { return eval::compile(sdfkit::test::parseEntry(e.json, e.name)); }

struct Samples {
  std::vector<Vec3> p;
  std::vector<float> xf, yf, zf;
  std::vector<double> xd, yd, zd;
  void add(const Vec3& q) {
    p.push_back(q);
    xd.push_back(q.x); yd.push_back(q.y); zd.push_back(q.z);
    xf.push_back(float(q.x)); yf.push_back(float(q.y)); zf.push_back(float(q.z));
  }
  size_t size() const { return p.size(); }
};

/// Random points in [-extent, extent]^3, with the origin, the axes and points far away mixed in
/// (ties, zeros, the far field). More than one batch, so the chunking is exercised.
Samples samplePoints(double extent, size_t n, unsigned seed, bool special = true) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-extent, extent);
  Samples s;
  for (size_t i = 0; i < n; ++i) {
    Vec3 q(u(rng), u(rng), u(rng));
    if (!special) {
      s.add(q);
      continue;
    }
    if (i % 16 == 0) q = Vec3(0.0);
    if (i % 16 == 1) q.y = q.z = 0.0;
    if (i % 16 == 2) q.x = 0.0;
    if (i % 16 == 3) q *= 25.0;
    s.add(q);
  }
  return s;
}

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool sameBits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }
/// Equal to within `ulps` units in the last place of the larger (NaN equals NaN).
bool closeValue(double a, double b, double ulps) {
  if (std::isnan(a) || std::isnan(b)) return std::isnan(a) && std::isnan(b);
  return std::abs(a - b) <= ulps * std::numeric_limits<double>::epsilon() * std::max({std::abs(a), std::abs(b), 1e-300});
}

/// Every value the batch evaluators give at a set of points on the current kernel variant.
struct BatchResult {
  std::vector<float> f;
  std::vector<double> d, dm, gd;
  std::vector<int32_t> m;
  std::vector<Vec3> g;
};

BatchResult evalAll(const eval::Program& p, const Samples& s) {
  const size_t n = s.size();
  BatchResult r;
  r.f.resize(n); r.d.resize(n); r.dm.resize(n); r.gd.resize(n); r.m.resize(n); r.g.resize(n);
  auto ws = p.workspace();
  p.eval(s.xf.data(), s.yf.data(), s.zf.data(), n, r.f.data(), ws);
  p.eval(s.xd.data(), s.yd.data(), s.zd.data(), n, r.d.data(), ws);
  p.eval(s.xd.data(), s.yd.data(), s.zd.data(), n, r.dm.data(), ws, r.m.data());
  p.analyticGradients(s.p.data(), n, r.gd.data(), r.g.data(), ws);
  return r;
}

class Conformance : public ::testing::TestWithParam<Entry> {
 protected:
  void TearDown() override { eval::setKernelIsa(eval::KernelIsa::Auto); }
};

TEST(ConformanceCoverage, CatalogueCoversEveryNodeTypeAndEveryOp) {
  std::set<std::string> seen;
  std::set<int> ops;
  for (const Entry& e : catalogue()) {
    for (const std::string& t : typeNamesIn(e.json)) seen.insert(t);
    const eval::Program p = compileEntry(e);
    for (const eval::Instr& in : p.code()) ops.insert(int(in.op));
  }
  int count = 0;
  const char* const* names = sdf::allTypeNames(&count);
  ASSERT_GT(count, 40);
  for (int i = 0; i < count; ++i) {
    // mesh and grid nodes read files (through the pipeline's resolver): tests/fields covers them
    if (std::string(names[i]) == "mesh" || std::string(names[i]) == "grid") continue;
    EXPECT_TRUE(seen.count(names[i])) << "node type \"" << names[i] << "\" has no row in tests/eval/catalogue.h";
  }
  for (int op = 0; op <= int(eval::Op::ChamferSubtract); ++op)
    EXPECT_TRUE(ops.count(op)) << "Op " << op << " is in no compiled catalogue program";
}

TEST_P(Conformance, KernelVariantsAreBitwiseIdentical) {
  const Entry& e = GetParam();
  if (!eval::setKernelIsa(eval::KernelIsa::Avx2)) GTEST_SKIP() << "no AVX2 on this CPU";
  const eval::Program p = compileEntry(e);
  const Samples s = samplePoints(e.extent, 700, 101);
  ASSERT_TRUE(eval::setKernelIsa(eval::KernelIsa::Generic));
  const BatchResult g = evalAll(p, s);
  ASSERT_TRUE(eval::setKernelIsa(eval::KernelIsa::Avx2));
  const BatchResult a = evalAll(p, s);
  int bad = 0;
  for (size_t i = 0; i < s.size() && bad < 5; ++i) {
    const bool same = sameBits(g.f[i], a.f[i]) && sameBits(g.d[i], a.d[i]) && sameBits(g.dm[i], a.dm[i]) &&
                      g.m[i] == a.m[i] && sameBits(g.gd[i], a.gd[i]) && sameBits(g.g[i].x, a.g[i].x) &&
                      sameBits(g.g[i].y, a.g[i].y) && sameBits(g.g[i].z, a.g[i].z);
    if (!same) {
      ++bad;
      ADD_FAILURE() << e.name << ": generic and AVX2 differ at " << s.p[i].x << "," << s.p[i].y << "," << s.p[i].z
                    << " (float " << g.f[i] << " / " << a.f[i] << ", double " << g.d[i] << " / " << a.d[i]
                    << ", dual " << g.gd[i] << " / " << a.gd[i] << ")";
    }
  }
  // the Dual value is the double value up to rounding: the same formulas, but Dual's division
  // multiplies by the reciprocal (eval/dual.h), which may differ in the last bits, and those
  // differences can grow through iterated formulas (the fractals)
  const double ulps = e.exteriorOnly ? 1e6 : 64;
  for (size_t i = 0; i < s.size(); ++i)
    EXPECT_TRUE(closeValue(g.gd[i], g.d[i], ulps)) << e.name << " at point " << i << ": " << g.gd[i] << " vs " << g.d[i];
  // the material path computes the same distances
  for (size_t i = 0; i < s.size(); ++i) EXPECT_TRUE(sameBits(g.dm[i], g.d[i])) << e.name << " at point " << i;
}

TEST_P(Conformance, PointwiseEqualsBatch) {
  const Entry& e = GetParam();
  const eval::Program p = compileEntry(e);
  const Samples s = samplePoints(e.extent, 400, 202);
  const BatchResult b = evalAll(p, s);
  for (size_t i = 0; i < s.size(); ++i)
    ASSERT_TRUE(sameBits(p.distance(s.p[i]), b.d[i])) << e.name << " at point " << i;
  // A lone primitive at the origin: the pointwise formula of LocalBounds is the batch kernel.
  // (Custom functions have no pointwise formula: the kernels call them per batch.)
  if (p.code().size() != 1 || !eval::isPrimitiveOp(p.code()[0].op) || p.code()[0].op == eval::Op::Custom) return;
  const eval::Instr& in = p.code()[0];
  const double* pr = p.params().data() + in.param;
  for (size_t i = 0; i < s.size(); ++i) {
    const Vec3& q = s.p[i];
    ASSERT_TRUE(sameBits(eval::primitiveAt<double>(in.op, pr, q.x, q.y, q.z), b.d[i])) << e.name << " at point " << i;
    ASSERT_TRUE(sameBits(eval::primitiveAt<float>(in.op, pr, s.xf[i], s.yf[i], s.zf[i]), b.f[i])) << e.name << " at point " << i;
    eval::Dual g = eval::primitiveAt<eval::Dual>(in.op, pr, eval::Dual(q.x, 1, 0, 0), eval::Dual(q.y, 0, 1, 0),
                                                 eval::Dual(q.z, 0, 0, 1));
    ASSERT_TRUE(sameBits(g.v, b.gd[i]) && sameBits(g.gx, b.g[i].x) && sameBits(g.gy, b.g[i].y) && sameBits(g.gz, b.g[i].z))
        << e.name << " at point " << i;
  }
}

TEST_P(Conformance, AnalyticGradientsMatchCentralDifferencesOnBothVariants) {
  const Entry& e = GetParam();
  const eval::Program p = compileEntry(e);
  // random points only: on the symmetry planes of a node (x = 0, ...) both difference stencils
  // average the two sides of a kink and agree, where the analytic gradient takes one branch
  const Samples s = samplePoints(e.extent, 500, 303, false);
  const eval::KernelIsa isas[2] = {eval::KernelIsa::Generic, eval::KernelIsa::Avx2};
  for (eval::KernelIsa isa : isas) {
    if (!eval::setKernelIsa(isa)) continue;
    auto ws = p.workspace();
    const size_t n = s.size();
    std::vector<Vec3> ga(n), g1(n), g2(n);
    p.analyticGradients(s.p.data(), n, nullptr, ga.data(), ws);
    p.gradients(s.p.data(), n, g1.data(), ws, 1e-6);
    p.gradients(s.p.data(), n, g2.data(), ws, 2e-6);
    size_t compared = 0;
    for (size_t i = 0; i < n; ++i) {
      ASSERT_TRUE(std::isfinite(ga[i].x) && std::isfinite(ga[i].y) && std::isfinite(ga[i].z)) << e.name;
      const double scale = std::max(1.0, glm::length(g1[i]));
      if (glm::length(g1[i] - g2[i]) > 1e-5 * scale) continue;  // a kink within the stencil
      ++compared;
      EXPECT_LE(glm::length(ga[i] - g1[i]), e.gradTol * scale)
          << e.name << " (isa " << int(isa) << ") at " << s.p[i].x << "," << s.p[i].y << "," << s.p[i].z;
    }
    EXPECT_GE(double(compared), 0.5 * e.minCompared * double(n)) << e.name << ": too few points away from kinks";
  }
}

/// The nodes whose programs the local-bounds walker knows completely (the others get the global
/// bound): the containment checks below are real bounds for these.
bool boundsExpectedComplete(const std::string& name) {
  static const std::set<std::string> names{"sphere", "box", "round_box", "torus", "capsule", "cylinder", "plane",
                                           "union", "intersection", "difference", "smooth_union",
                                           "smooth_intersection", "smooth_difference", "translate", "rotate_axis",
                                           "rotate_euler", "rotate_quaternion", "scale_uniform", "scale_nonuniform",
                                           "mirror"};
  return names.count(name) > 0;
}

/// A random box around the catalogue's region, with sizes spanning three orders of magnitude.
Aabb randomBox(std::mt19937& rng, double extent) {
  std::uniform_real_distribution<double> u(-extent, extent), lg(-3.0, 0.0);
  Vec3 c(u(rng), u(rng), u(rng)), h;
  for (int a = 0; a < 3; ++a) h[a] = extent * std::pow(10.0, lg(rng));
  return {c - h, c + h};
}

TEST_P(Conformance, LocalBoundsContainSampledValues) {
  const Entry& e = GetParam();
  const eval::Program p = compileEntry(e);
  eval::LocalBounds lb(p);
  EXPECT_EQ(lb.complete(), boundsExpectedComplete(e.name)) << e.name;
  // Without local bounds every query gives [-inf, inf] and the global Lipschitz bound: containing
  // the samples proves nothing, the slopes still test the global bound.
  const bool local = lb.complete();
  std::mt19937 rng(404);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  auto ws = p.workspace();
  int bad = 0;
  // The walker's end and corner values are exact at the points it computes (a + len v, corners
  // of transformed boxes), which differ from the sampled points in the last bits: allow that.
  auto check = [&](const eval::LocalBound& b, double f, double what) {
    if (!local) return;
    const double slack = 1e-12 * std::max(1.0, std::abs(f));
    if (!(f >= b.lo - slack && f <= b.hi + slack) && ++bad <= 5)
      ADD_FAILURE() << e.name << ": value " << f << " outside [" << b.lo << ", " << b.hi << "] (" << what << ")";
  };
  for (int trial = 0; trial < 60; ++trial) {
    // boxes: corners, centre and random points inside; pairs for the Lipschitz bound
    const Aabb box = randomBox(rng, e.extent);
    const eval::LocalBound bb = lb.box(box);
    std::vector<Vec3> q;
    for (int c = 0; c < 8; ++c)
      q.push_back(Vec3((c & 1) ? box.max.x : box.min.x, (c & 2) ? box.max.y : box.min.y, (c & 4) ? box.max.z : box.min.z));
    q.push_back(box.center());
    for (int i = 0; i < 40; ++i) q.push_back(box.min + Vec3(u01(rng), u01(rng), u01(rng)) * box.size());
    std::vector<double> f(q.size());
    for (size_t i = 0; i < q.size(); ++i) f[i] = p.distance(q[i]), check(bb, f[i], trial);
    for (size_t i = 0; i + 1 < q.size(); ++i) {
      const double dist = glm::length(q[i] - q[i + 1]);
      if (dist > 0 && std::abs(f[i] - f[i + 1]) > bb.lipschitz * dist * (1 + 1e-9) + 1e-12 && ++bad <= 5)
        ADD_FAILURE() << e.name << ": slope " << std::abs(f[i] - f[i + 1]) / dist << " above the box bound " << bb.lipschitz;
    }
    // segments: ends and points along them; the bound is on |df/dt| along the unit direction
    const Vec3 a = box.min + Vec3(u01(rng), u01(rng), u01(rng)) * box.size();
    const Vec3 b = box.min + Vec3(u01(rng), u01(rng), u01(rng)) * box.size();
    const eval::LocalBound sb = lb.segment(a, b);
    const double len = glm::length(b - a);
    double prevT = 0, prevF = p.distance(a);
    check(sb, prevF, trial);
    for (int i = 1; i <= 32; ++i) {
      const double t = len * i / 32.0;
      const double ft = p.distance(len > 0 ? a + (b - a) * (t / len) : a);
      check(sb, ft, trial);
      if (std::abs(ft - prevF) > sb.lipschitz * (t - prevT) * (1 + 1e-9) + 1e-12 && ++bad <= 5)
        ADD_FAILURE() << e.name << ": slope along the segment " << std::abs(ft - prevF) / (t - prevT)
                      << " above its bound " << sb.lipschitz;
      prevT = t, prevF = ft;
    }
  }
  EXPECT_EQ(bad, 0);
  if (!local)
    GTEST_SKIP() << e.name << ": containment not checked (no local bounds: LocalBounds gives the global bound "
                 << "[-inf, inf]); the sampled slopes were checked against the global Lipschitz bound";
}

/// Whether the program holds a polynomial smooth blend: pruning one is exact up to rounding only
/// (see PruneForBoxKeepsValuesInTheBox).
bool holdsSmoothBlend(const eval::Program& p) {
  for (const eval::Instr& in : p.code())
    if (in.op == eval::Op::SmoothMin || in.op == eval::Op::SmoothMax || in.op == eval::Op::SmoothSubtract) return true;
  return false;
}

TEST_P(Conformance, PruneForBoxKeepsValuesInTheBox) {
  const Entry& e = GetParam();
  const eval::Program p = compileEntry(e);
  {
    eval::LocalBounds lb(p);
    if (!lb.complete()) {
      eval::PruneStats stats;
      eval::pruneForBox(p, lb, Aabb{Vec3(-0.1), Vec3(0.1)}, &stats);
      EXPECT_EQ(stats.instructionsAfter, stats.instructionsBefore) << e.name;
      GTEST_SKIP() << e.name << ": no local bounds, so pruneForBox returns the program unchanged (checked); "
                   << "nothing to compare";
    }
  }
  std::mt19937 rng(505);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  auto ws = p.workspace();
  size_t removed = 0;
  // Min / max / difference prune exactly. A polynomial smooth blend whose operands are k apart is
  // replaced by its winner, which the formula gives only up to rounding where the winner is a
  // (h = 1: b + (a - b) h rounds, relative to the operands' magnitudes, here below 16). Known;
  // making it exact would change output bytes.
  const bool smoothBlend = holdsSmoothBlend(p);
  for (int trial = 0; trial < 40; ++trial) {
    const Aabb box = randomBox(rng, e.extent);
    eval::LocalBounds lb(p);
    eval::PruneStats stats;
    const eval::Program q = eval::pruneForBox(p, lb, box, &stats);
    removed += stats.instructionsBefore - stats.instructionsAfter;
    auto wq = q.workspace();
    Samples s;
    for (int i = 0; i < 300; ++i) s.add(box.min + Vec3(u01(rng), u01(rng), u01(rng)) * box.size());
    const size_t n = s.size();
    std::vector<double> d0(n), d1(n);
    std::vector<float> f0(n), f1(n);
    std::vector<int32_t> m0(n), m1(n);
    p.eval(s.xd.data(), s.yd.data(), s.zd.data(), n, d0.data(), ws, m0.data());
    q.eval(s.xd.data(), s.yd.data(), s.zd.data(), n, d1.data(), wq, m1.data());
    p.eval(s.xf.data(), s.yf.data(), s.zf.data(), n, f0.data(), ws);
    q.eval(s.xf.data(), s.yf.data(), s.zf.data(), n, f1.data(), wq);
    for (size_t i = 0; i < n; ++i) {
      if (smoothBlend) {  // see above: a dropped smooth blend is its winner up to rounding
        ASSERT_LE(std::abs(d0[i] - d1[i]), 16 * std::numeric_limits<double>::epsilon() * std::max(1.0, std::abs(d0[i])))
            << e.name << ": pruned double value " << d1[i] << " instead of "
                                                 << d0[i] << " in box " << trial;
        ASSERT_LE(std::abs(f0[i] - f1[i]), 16 * std::numeric_limits<float>::epsilon() * std::max(1.0f, std::abs(f0[i])))
            << e.name << ": pruned float value " << f1[i] << " instead of "
                                                       << f0[i] << " in box " << trial;
        ASSERT_EQ(m0[i], m1[i]) << e.name << ": pruned material differs in box " << trial;
        continue;
      }
      ASSERT_TRUE(sameBits(d0[i], d1[i])) << e.name << ": pruned double value " << d1[i] << " instead of " << d0[i]
                                           << " in box " << trial << " at " << s.p[i].x << "," << s.p[i].y << ","
                                           << s.p[i].z << " (" << stats.instructionsBefore << " -> "
                                           << stats.instructionsAfter << " instructions)";
      ASSERT_TRUE(sameBits(f0[i], f1[i])) << e.name << ": pruned float value differs in box " << trial;
      ASSERT_EQ(m0[i], m1[i]) << e.name << ": pruned material differs in box " << trial;
    }
  }
  if (boundsExpectedComplete(e.name) && p.code().size() > 3) {
    EXPECT_GT(removed, 0u) << e.name << ": nothing was pruned";
  }
}

/// The node's surface between an inside and an outside point (bisection on the program).
Vec3 surfacePoint(const eval::Program& p, Vec3 in, Vec3 out) {
  for (int i = 0; i < 60; ++i) {
    const Vec3 m = 0.5 * (in + out);
    (p.distance(m) < 0 ? in : out) = m;
  }
  return 0.5 * (in + out);
}

// Pruning with real work for every row: the node united with a sphere 50 away. In boxes near the
// node's surface the sphere cannot win, so pruneForBox must drop it (and its translation), and the
// pruned program must give the values of the whole one in the box.
TEST_P(Conformance, PruneDropsADistantSphere) {
  const Entry& e = GetParam();
  const std::string far = R"({"type": "translate", "offset": [50, 0, 0], "child": {"type": "sphere", "radius": 1}})";
  const eval::Program node = compileEntry(e);
  const std::string united = R"({"type": "union", "children": [)" + e.json + ", " + far + "]}";
  const eval::Program p = eval::compile(sdfkit::test::parseEntry(united, std::string(e.name) + "+far"));
  const size_t farCode = eval::compile(sdf::parseScene(far, "far")).code().size();
  ASSERT_GE(p.code().size(), node.code().size() + farCode) << e.name;
  {
    eval::LocalBounds lb(p);
    if (!lb.complete()) {
      eval::PruneStats stats;
      eval::pruneForBox(p, lb, Aabb{Vec3(-0.1), Vec3(0.1)}, &stats);
      EXPECT_EQ(stats.instructionsAfter, stats.instructionsBefore) << e.name;
      GTEST_SKIP() << e.name << ": no local bounds (LocalBounds::complete() is false), so pruneForBox keeps the whole "
                   << "program (checked) and cannot drop the distant sphere";
    }
  }
  const bool smoothBlend = holdsSmoothBlend(p);
  std::mt19937 rng(606);
  std::uniform_real_distribution<double> u01(0.0, 1.0), lg(-3.0, -1.0);
  std::uniform_int_distribution<size_t> pickIn(0, e.inside.size() - 1), pickOut(0, e.outside.size() - 1);
  auto ws = p.workspace();
  for (int trial = 0; trial < 40; ++trial) {
    const Vec3 c = surfacePoint(node, e.inside[pickIn(rng)], e.outside[pickOut(rng)]);
    Vec3 h;
    for (int a = 0; a < 3; ++a) h[a] = e.extent * std::pow(10.0, lg(rng));
    const Vec3 shift = (Vec3(u01(rng), u01(rng), u01(rng)) - Vec3(0.5)) * h;  // the surface inside, off centre
    const Aabb box{c + shift - h, c + shift + h};
    eval::LocalBounds lb(p);
    eval::PruneStats stats;
    const eval::Program q = eval::pruneForBox(p, lb, box, &stats);
    ASSERT_LE(stats.instructionsAfter + farCode, stats.instructionsBefore)
        << e.name << ": the distant sphere was not dropped in box " << trial << " (" << stats.instructionsBefore
        << " -> " << stats.instructionsAfter << " instructions)";
    auto wq = q.workspace();
    Samples s;
    for (int i = 0; i < 200; ++i) s.add(box.min + Vec3(u01(rng), u01(rng), u01(rng)) * box.size());
    const size_t n = s.size();
    std::vector<double> d0(n), d1(n);
    std::vector<float> f0(n), f1(n);
    std::vector<int32_t> m0(n), m1(n);
    p.eval(s.xd.data(), s.yd.data(), s.zd.data(), n, d0.data(), ws, m0.data());
    q.eval(s.xd.data(), s.yd.data(), s.zd.data(), n, d1.data(), wq, m1.data());
    p.eval(s.xf.data(), s.yf.data(), s.zf.data(), n, f0.data(), ws);
    q.eval(s.xf.data(), s.yf.data(), s.zf.data(), n, f1.data(), wq);
    for (size_t i = 0; i < n; ++i) {
      if (smoothBlend) {  // a dropped smooth blend is its winner up to rounding (PruneForBoxKeepsValuesInTheBox)
        ASSERT_LE(std::abs(d0[i] - d1[i]), 16 * std::numeric_limits<double>::epsilon() * std::max(1.0, std::abs(d0[i])))
            << e.name << ": pruned double value " << d1[i] << " instead of " << d0[i] << " in box " << trial;
        ASSERT_LE(std::abs(f0[i] - f1[i]), 16 * std::numeric_limits<float>::epsilon() * std::max(1.0f, std::abs(f0[i])))
            << e.name << ": pruned float value " << f1[i] << " instead of " << f0[i] << " in box " << trial;
      } else {
        ASSERT_TRUE(sameBits(d0[i], d1[i])) << e.name << ": pruned double value " << d1[i] << " instead of " << d0[i]
                                             << " in box " << trial;
        ASSERT_TRUE(sameBits(f0[i], f1[i])) << e.name << ": pruned float value differs in box " << trial;
      }
      ASSERT_EQ(m0[i], m1[i]) << e.name << ": pruned material differs in box " << trial;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Nodes, Conformance, ::testing::ValuesIn(catalogue()),
                         [](const ::testing::TestParamInfo<Entry>& i) { return std::string(i.param.name); });

}  // namespace
