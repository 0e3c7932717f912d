// Fields, seeded sampling, statistics and the comparisons. No CGAL here: mesh distances
// and topology live in mesh_distance.cpp and topology.cpp.
#include "validate/validate.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "core/error.h"
#include "core/process.h"
#include "validate/parallel.h"

namespace sdfkit::validate {

namespace {

/// Uniform double in [0, 1) from the top 53 bits: the same sequence on every platform
/// (std::uniform_real_distribution is implementation-defined).
struct Rng {
  std::mt19937_64 engine;
  explicit Rng(uint64_t seed) : engine(seed) {}
  double uniform() { return double(engine() >> 11) * 0x1.0p-53; }
};

/// Seeds of the independent streams drawn from one user seed.
uint64_t streamSeed(uint64_t seed, uint64_t stream) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double diagonal(const Aabb& b) { return b.empty() ? 0.0 : glm::length(b.size()); }

double boxDistance(const Vec3& p, const Aabb& b) {
  Vec3 q = glm::abs(p - b.center()) - 0.5 * b.size();
  Vec3 m = glm::max(q, Vec3(0.0));
  return glm::length(m) + std::min(std::max(q.x, std::max(q.y, q.z)), 0.0);
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Statistics

DistanceStats summarize(std::vector<double> values, const std::vector<Vec3>* pointsWS) {
  DistanceStats s;
  s.samples = values.size();
  if (values.empty()) return s;
  double sum = 0.0, sum2 = 0.0;
  size_t argmax = 0;
  for (size_t i = 0; i < values.size(); ++i) {
    sum += values[i];
    sum2 += values[i] * values[i];
    if (values[i] > values[argmax]) argmax = i;
  }
  const double n = double(values.size());
  s.max = values[argmax];
  s.mean = sum / n;
  s.rms = std::sqrt(sum2 / n);
  if (pointsWS && pointsWS->size() == values.size()) s.maxAtWS = (*pointsWS)[argmax];
  std::sort(values.begin(), values.end());
  auto rank = [&](double pct) {
    size_t k = size_t(std::ceil(pct / 100.0 * n));
    return values[std::min(values.size(), std::max<size_t>(k, 1)) - 1];
  };
  s.p50 = rank(50);
  s.p95 = rank(95);
  s.p99 = rank(99);
  return s;
}

DistanceStats inVoxels(const DistanceStats& st, double voxelSize) {
  DistanceStats v = st;
  v.max /= voxelSize;
  v.mean /= voxelSize;
  v.rms /= voxelSize;
  v.p50 /= voxelSize;
  v.p95 /= voxelSize;
  v.p99 /= voxelSize;
  return v;
}

// ---------------------------------------------------------------------------------------
// Fields

Field Field::fromProgram(const eval::Program& program, std::optional<Aabb> clipBoundsWS) {
  Field f;
  f.kind_ = Kind::Program;
  f.program_ = &program;
  if (clipBoundsWS && !clipBoundsWS->empty() && clipBoundsWS->finite()) f.clip_ = clipBoundsWS;
  return f;
}

Field Field::fromLevelSet(const grid::LevelSet& levelSet) {
  Field f;
  f.kind_ = Kind::LevelSet;
  f.levelSet_ = &levelSet;
  return f;
}

void Field::values(const Vec3* p, size_t n, double* out) const {
  if (kind_ == Kind::LevelSet) {
    levelSet_->sampleWS(p, n, out);
    return;
  }
  eval::Workspace ws = program_->workspace();
  constexpr size_t kChunk = 1024;
  double x[kChunk], y[kChunk], z[kChunk];
  for (size_t at = 0; at < n; at += kChunk) {
    const size_t m = std::min(kChunk, n - at);
    for (size_t i = 0; i < m; ++i) {
      x[i] = p[at + i].x;
      y[i] = p[at + i].y;
      z[i] = p[at + i].z;
    }
    program_->eval(x, y, z, m, out + at, ws);
    if (clip_)
      for (size_t i = 0; i < m; ++i) out[at + i] = std::max(out[at + i], boxDistance(p[at + i], *clip_));
  }
}

double Field::value(const Vec3& p) const {
  double v = 0.0;
  values(&p, 1, &v);
  return v;
}

namespace {
double gradientStep(const Field& f) {
  if (f.voxelSize()) return 0.1 * *f.voxelSize();
  Aabb b = f.surfaceBoundsWS();
  double d = b.finite() ? diagonal(b) : 1.0;
  return 1e-6 * std::max(d, 1e-3);
}
/// Central-difference gradients at n points, batched through Field::values.
void gradients(const Field& f, const Vec3* p, size_t n, Vec3* out) {
  const double h = gradientStep(f);
  std::vector<Vec3> q(n * 6);
  for (size_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) {
      Vec3 e(0.0);
      e[a] = h;
      q[i * 6 + size_t(a) * 2] = p[i] + e;
      q[i * 6 + size_t(a) * 2 + 1] = p[i] - e;
    }
  std::vector<double> v(n * 6);
  f.values(q.data(), q.size(), v.data());
  for (size_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) out[i][a] = (v[i * 6 + size_t(a) * 2] - v[i * 6 + size_t(a) * 2 + 1]) / (2.0 * h);
}
}  // namespace

Vec3 Field::gradient(const Vec3& p) const {
  Vec3 g;
  gradients(*this, &p, 1, &g);
  return g;
}

Aabb Field::surfaceBoundsWS() const {
  if (kind_ == Kind::LevelSet) return levelSet_->activeBoundsWS().expanded(levelSet_->voxelSize());
  Aabb b = program_->bounds();
  if (clip_) b = b.finite() ? Aabb::intersect(b, *clip_) : *clip_;
  return b;
}

std::optional<double> Field::voxelSize() const {
  if (kind_ == Kind::LevelSet) return levelSet_->voxelSize();
  return std::nullopt;
}

std::optional<double> Field::saturation() const {
  if (kind_ == Kind::LevelSet) return levelSet_->background();
  return std::nullopt;
}

bool Field::exactDistance() const { return kind_ == Kind::Program && program_->exact() && !clip_; }

// ---------------------------------------------------------------------------------------
// Sampling

std::vector<Vec3> sampleMeshSurface(const mesh::Mesh& m, size_t n, uint64_t seed) {
  const size_t nt = m.triangleCount();
  std::vector<double> cumulative(nt);
  double total = 0.0;
  for (size_t t = 0; t < nt; ++t) {
    Vec3 a(m.positions[m.indices[t * 3]]), b(m.positions[m.indices[t * 3 + 1]]), c(m.positions[m.indices[t * 3 + 2]]);
    total += 0.5 * glm::length(glm::cross(b - a, c - a));
    cumulative[t] = total;
  }
  std::vector<Vec3> out;
  if (!(total > 0.0)) return out;
  out.reserve(n);
  Rng rng(streamSeed(seed, 0));
  for (size_t i = 0; i < n; ++i) {
    double u = rng.uniform() * total, r1 = rng.uniform(), r2 = rng.uniform();
    size_t t = size_t(std::upper_bound(cumulative.begin(), cumulative.end(), u) - cumulative.begin());
    t = std::min(t, nt - 1);
    while (t > 0 && cumulative[t] == cumulative[t - 1]) --t;  // never pick a zero-area triangle
    Vec3 a(m.positions[m.indices[t * 3]]), b(m.positions[m.indices[t * 3 + 1]]), c(m.positions[m.indices[t * 3 + 2]]);
    double s = std::sqrt(r1);
    out.push_back((1.0 - s) * a + s * (1.0 - r2) * b + s * r2 * c);
  }
  return out;
}

ImplicitSamples sampleImplicit(const Field& field, const ImplicitSampleOptions& o) {
  if (!(o.bandWS > 0.0)) throw Error(ErrorKind::InvalidInput, "the band half width must be positive");
  if (!o.boxWS.finite() || o.boxWS.empty())
    throw Error(ErrorKind::InvalidInput, "the sampling box of an implicit surface must be finite");
  ImplicitSamples out;
  Rng rng(streamSeed(o.seed, 1));
  const size_t limit = std::max<size_t>(o.samples, 1) * std::max<size_t>(o.maxCandidatesPerSample, 1);
  constexpr size_t kChunk = size_t(1) << 16;
  std::vector<Vec3> cand;
  std::vector<double> val;
  const Vec3 lo = o.boxWS.min, size = o.boxWS.size();
  while (out.bandPointsWS.size() < o.samples && out.candidates < limit) {
    const size_t m = std::min(kChunk, limit - out.candidates);
    cand.resize(m);
    val.resize(m);
    for (size_t i = 0; i < m; ++i) {
      double x = rng.uniform(), y = rng.uniform(), z = rng.uniform();
      cand[i] = lo + Vec3(x, y, z) * size;
    }
    out.candidates += m;
    parallelBlocks(m, 1024, [&](size_t b, size_t e) { field.values(cand.data() + b, e - b, val.data() + b); });
    for (size_t i = 0; i < m && out.bandPointsWS.size() < o.samples; ++i)
      if (std::abs(val[i]) < o.bandWS) {
        out.bandPointsWS.push_back(cand[i]);
        out.bandValues.push_back(val[i]);
      }
  }
  // Newton projection onto {f = 0}, in parallel blocks (each point's path depends only on it).
  const size_t n = out.bandPointsWS.size();
  const double tol = o.surfaceToleranceWS > 0 ? o.surfaceToleranceWS : 1e-7 * diagonal(o.boxWS);
  std::vector<Vec3> proj(out.bandPointsWS);
  std::vector<uint8_t> ok(n, 0);
  parallelBlocks(n, 256, [&](size_t b, size_t e) {
    const size_t m = e - b;
    std::vector<double> f(m);
    std::vector<Vec3> g(m);
    std::vector<uint8_t> done(m, 0);
    Vec3* p = proj.data() + b;
    for (int step = 0; step <= o.newtonSteps; ++step) {
      field.values(p, m, f.data());
      for (size_t i = 0; i < m; ++i)
        if (!done[i] && std::abs(f[i]) < tol) {
          done[i] = 1;
          ok[b + i] = 1;
        }
      if (step == o.newtonSteps) break;
      gradients(field, p, m, g.data());
      for (size_t i = 0; i < m; ++i) {
        if (done[i]) continue;
        double g2 = glm::dot(g[i], g[i]);
        if (!(g2 > 1e-12)) {
          done[i] = 1;  // flat field (e.g. a level set's clamped background): give up
          continue;
        }
        Vec3 delta = f[i] / g2 * g[i];
        double len = glm::length(delta), cap = 2.0 * o.bandWS;
        if (len > cap) delta *= cap / len;
        p[i] -= delta;
      }
    }
  });
  // Keep only points where f changes sign across the surface: {f = 0} also holds sheets
  // that bound nothing, e.g. where two solids of a union touch face to face (f <= 0 on
  // both sides). Probe at +-eps along the gradient, eps well above the tolerance.
  const double eps = 100.0 * tol;
  parallelBlocks(n, 256, [&](size_t b, size_t e) {
    const size_t m = e - b;
    std::vector<Vec3> g(m), probe(2 * m);
    std::vector<double> f(2 * m);
    gradients(field, proj.data() + b, m, g.data());
    for (size_t i = 0; i < m; ++i) {
      double len = glm::length(g[i]);
      Vec3 dir = len > 0 ? g[i] / len : Vec3(0.0);
      probe[2 * i] = proj[b + i] + eps * dir;
      probe[2 * i + 1] = proj[b + i] - eps * dir;
    }
    field.values(probe.data(), probe.size(), f.data());
    for (size_t i = 0; i < m; ++i)
      if (ok[b + i] && !(f[2 * i] > 0.0 && f[2 * i + 1] < 0.0)) ok[b + i] = 2;
  });
  for (size_t i = 0; i < n; ++i) {
    if (ok[i] == 1) out.surfacePointsWS.push_back(proj[i]);
    else if (ok[i] == 2) out.noSignChange++;
    else out.notConverged++;
  }
  return out;
}

// ---------------------------------------------------------------------------------------
// Comparisons

namespace {

double defaultBand(const std::optional<double>& voxel, const Aabb& box) {
  if (voxel) return 3.0 * *voxel;
  return 0.01 * diagonal(box);
}

/// Band usable for a field: a level set's values are clamped near the edge of its band.
double clampBand(const Field& f, double band) {
  if (f.kind() == Field::Kind::LevelSet) {
    double h = *f.voxelSize(), bg = *f.saturation();
    return std::min(band, std::max(0.5 * h, bg - 1.5 * h));
  }
  return band;
}

/// Box in which to draw candidates for the field's band: its surface bounds (or the fallback
/// when those are infinite), grown by the band.
Aabb bandBox(const Field& f, const Aabb& fallback, double band) {
  Aabb b = f.surfaceBoundsWS();
  if (!b.finite() || b.empty()) b = fallback;
  return b.expanded(band);
}

std::vector<double> absFieldValues(const Field& f, const std::vector<Vec3>& pts, size_t* saturated) {
  std::vector<double> v(pts.size());
  parallelBlocks(pts.size(), 1024, [&](size_t b, size_t e) { f.values(pts.data() + b, e - b, v.data() + b); });
  size_t sat = 0;
  const std::optional<double> s = f.saturation();
  for (double& x : v) {
    x = std::abs(x);
    if (s && x >= *s * (1.0 - 1e-6)) ++sat;
  }
  *saturated = sat;
  return v;
}

BandStats bandStats(const std::vector<double>& f, const std::vector<double>& other, double band, double hausdorff,
                    const std::vector<Vec3>& points) {
  BandStats s;
  s.bandWS = band;
  s.farThreshold = hausdorff;
  std::vector<double> diff(f.size());
  double sum = 0.0;
  for (size_t i = 0; i < f.size(); ++i) {
    double d = f[i] - other[i];
    sum += d;
    diff[i] = std::abs(d);
    if ((f[i] < 0 && other[i] > 0) || (f[i] > 0 && other[i] < 0)) {
      s.signMismatches++;
      if (std::abs(f[i]) > hausdorff && std::abs(other[i]) > hausdorff) s.signMismatchesFar++;
    }
  }
  s.meanDifference = f.empty() ? 0.0 : sum / double(f.size());
  s.absDifference = summarize(std::move(diff), &points);
  return s;
}

void requireTriangles(const mesh::Mesh& m) {
  if (m.triangleCount() == 0) throw Error(ErrorKind::InvalidInput, "the mesh has no triangles to measure");
}

/// A comparison without samples on one side would report 0 and pass any gate: refuse it.
void requireSurfaceSamples(const ImplicitSamples& s) {
  if (s.surfacePointsWS.empty())
    throw Error(ErrorKind::InvalidInput,
                "found no point of the implicit surface (" + std::to_string(s.candidates) +
                    " candidates drawn, " + std::to_string(s.bandPointsWS.size()) +
                    " in the band): the surface is empty inside its bounds, or the band is too thin");
}
void requireMeshSamples(const std::vector<Vec3>& p) {
  if (p.empty()) throw Error(ErrorKind::InvalidInput, "the mesh has zero area: no point to sample on it");
}

}  // namespace

Comparison compare(const Field& a, const mesh::Mesh& b, const CompareOptions& o) {
  Stopwatch clock;
  requireTriangles(b);
  Comparison c;
  c.kind = Comparison::Kind::FieldVsMesh;
  c.voxelSize = o.voxelSize ? o.voxelSize : a.voxelSize();
  const Aabb meshBox = mesh::boundsOf(b);
  const Aabb fallback = meshBox.expanded(0.05 * diagonal(meshBox));
  Aabb surfaceBox = a.surfaceBoundsWS();
  if (surfaceBox.empty())
    throw Error(ErrorKind::InvalidInput, "the implicit surface is empty inside its bounds: nothing to measure");
  if (!surfaceBox.finite()) surfaceBox = fallback;
  double band = o.bandWS ? *o.bandWS : defaultBand(c.voxelSize, surfaceBox);
  band = clampBand(a, band);

  MeshDistance md(b);
  ImplicitSampleOptions so;
  so.samples = o.samples;
  so.seed = o.seed;
  so.bandWS = band;
  so.boxWS = bandBox(a, fallback, band);
  ImplicitSamples is = sampleImplicit(a, so);
  requireSurfaceSamples(is);
  c.surfaceCandidates = is.candidates;
  c.notConverged = is.notConverged;
  c.noSignChange = is.noSignChange;

  std::vector<double> d(is.surfacePointsWS.size());
  md.distances(is.surfacePointsWS.data(), d.size(), d.data());
  c.aToB = summarize(std::move(d), &is.surfacePointsWS);

  std::vector<Vec3> onMesh = sampleMeshSurface(b, o.samples, o.seed);
  requireMeshSamples(onMesh);
  size_t saturated = 0;
  std::vector<double> f = absFieldValues(a, onMesh, &saturated);
  c.bToA = summarize(std::move(f), &onMesh);
  c.bToA.saturated = saturated;

  c.hausdorffWS = std::max(c.aToB.max, c.bToA.max);
  c.hausdorffMethod = "sampled";
  if (md.canSign()) {
    std::vector<double> s(is.bandPointsWS.size());
    md.signedDistances(is.bandPointsWS.data(), s.size(), s.data());
    c.band = bandStats(is.bandValues, s, band, c.hausdorffWS, is.bandPointsWS);
  } else {
    c.bandUnavailable = "the mesh is not closed, so its signed distance is undefined";
  }
  c.seconds = clock.seconds();
  return c;
}

Comparison compare(const mesh::Mesh& a, const Field& b, const CompareOptions& o) {
  Comparison c = compare(b, a, o);
  std::swap(c.aToB, c.bToA);
  c.kind = Comparison::Kind::MeshVsField;
  return c;
}

Comparison compare(const mesh::Mesh& a, const mesh::Mesh& b, const CompareOptions& o) {
  Stopwatch clock;
  requireTriangles(a);
  requireTriangles(b);
  Comparison c;
  c.kind = Comparison::Kind::MeshVsMesh;
  c.voxelSize = o.voxelSize;
  {
    MeshDistance mb(b);
    std::vector<Vec3> pa = sampleMeshSurface(a, o.samples, o.seed);
    requireMeshSamples(pa);
    std::vector<double> d(pa.size());
    mb.distances(pa.data(), d.size(), d.data());
    c.aToB = summarize(std::move(d), &pa);
  }
  {
    MeshDistance ma(a);
    std::vector<Vec3> pb = sampleMeshSurface(b, o.samples, streamSeed(o.seed, 7));
    requireMeshSamples(pb);
    std::vector<double> d(pb.size());
    ma.distances(pb.data(), d.size(), d.data());
    c.bToA = summarize(std::move(d), &pb);
  }
  double diag = std::max(diagonal(mesh::boundsOf(a)), diagonal(mesh::boundsOf(b)));
  double bound = o.hausdorffRelativeErrorBound * diag;
  if (c.voxelSize) bound = std::min(bound, 0.01 * *c.voxelSize);
  c.hausdorffWS = boundedErrorHausdorff(a, b, bound);
  c.hausdorffMethod = "cgal_bounded_error";
  c.hausdorffErrorBoundWS = bound;
  c.bandUnavailable = "not measured between two meshes";
  c.seconds = clock.seconds();
  return c;
}

Comparison compare(const Field& a, const Field& b, const CompareOptions& o) {
  Stopwatch clock;
  Comparison c;
  c.kind = Comparison::Kind::FieldVsField;
  c.voxelSize = o.voxelSize ? o.voxelSize : (a.voxelSize() ? a.voxelSize() : b.voxelSize());
  Aabb ba = a.surfaceBoundsWS(), bb = b.surfaceBoundsWS();
  if (ba.empty() || bb.empty())
    throw Error(ErrorKind::InvalidInput, std::string("the implicit surface of ") + (ba.empty() ? "A" : "B") +
                                             " is empty inside its bounds: nothing to measure");
  if (!ba.finite() && bb.finite()) ba = bb;
  if (!bb.finite() && ba.finite()) bb = ba;
  if (!ba.finite())
    throw Error(ErrorKind::InvalidInput, "both surfaces are unbounded: add \"bounds\" to a scene");
  double band = o.bandWS ? *o.bandWS : defaultBand(c.voxelSize, ba);
  band = clampBand(b, clampBand(a, band));

  ImplicitSampleOptions so;
  so.samples = o.samples;
  so.seed = o.seed;
  so.bandWS = band;
  so.boxWS = ba.expanded(band);
  ImplicitSamples sa = sampleImplicit(a, so);
  so.boxWS = bb.expanded(band);
  so.seed = streamSeed(o.seed, 7);
  ImplicitSamples sb = sampleImplicit(b, so);
  requireSurfaceSamples(sa);
  requireSurfaceSamples(sb);
  c.surfaceCandidates = sa.candidates + sb.candidates;
  c.notConverged = sa.notConverged + sb.notConverged;
  c.noSignChange = sa.noSignChange + sb.noSignChange;

  size_t sat = 0;
  c.aToB = summarize(absFieldValues(b, sa.surfacePointsWS, &sat), &sa.surfacePointsWS);
  c.aToB.saturated = sat;
  c.bToA = summarize(absFieldValues(a, sb.surfacePointsWS, &sat), &sb.surfacePointsWS);
  c.bToA.saturated = sat;
  c.hausdorffWS = std::max(c.aToB.max, c.bToA.max);
  c.hausdorffMethod = "sampled";

  std::vector<double> fb(sa.bandPointsWS.size());
  parallelBlocks(fb.size(), 1024, [&](size_t s, size_t e) { b.values(sa.bandPointsWS.data() + s, e - s, fb.data() + s); });
  c.band = bandStats(sa.bandValues, fb, band, c.hausdorffWS, sa.bandPointsWS);
  c.seconds = clock.seconds();
  return c;
}

}  // namespace sdfkit::validate
