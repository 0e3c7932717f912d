// Sphere, enhanced and segment tracing of SDF programs. One state machine per ray
// (Marcher) is shared by the single-ray functions and the tile tracer, which marches all
// rays of a tile together and evaluates the points of the live rays in one batch.
#include <algorithm>
#include <cmath>
#include <memory>

#include "core/error.h"
#include "eval/formulas.h"
#include "eval/prune.h"
#include "render/detail.h"
#include "render/tracer.h"

namespace sdfkit::render {

using eval::Instr;
using eval::Op;

const char* tracerName(TracerKind kind) {
  switch (kind) {
    case TracerKind::Sphere: return "sphere";
    case TracerKind::Enhanced: return "enhanced";
    case TracerKind::Segment: return "segment";
    case TracerKind::Vdb: return "vdb";
  }
  return "?";
}

TracerKind parseTracer(const std::string& name) {
  static const char* const names[] = {"sphere", "enhanced", "segment", "vdb"};
  for (int i = 0; i < 4; ++i)
    if (name == names[i]) return static_cast<TracerKind>(i);
  std::string msg = "unknown tracer '" + name + "'; expected one of sphere, enhanced, segment, vdb";
  std::string near = nearestName(name, names, 4);
  if (!near.empty()) msg += " (did you mean '" + near + "'?)";
  throwOptionError("tracer", msg);
}

bool usesCones(TracerKind kind, const MarchOptions& options) {
  if (kind == TracerKind::Vdb) return false;
  return options.cones.value_or(kind == TracerKind::Enhanced);
}

bool clipRay(Ray& ray, const Aabb& box) {
  if (box.empty()) return false;
  double t0 = ray.tMin, t1 = ray.tMax;
  for (int a = 0; a < 3; ++a) {
    double o = ray.origin[a], d = ray.direction[a];
    if (d == 0.0) {
      if (o < box.min[a] || o > box.max[a]) return false;
      continue;
    }
    double inv = 1.0 / d;
    double ta = (box.min[a] - o) * inv, tb = (box.max[a] - o) * inv;
    if (ta > tb) std::swap(ta, tb);
    if (std::isfinite(ta) || ta > t0) t0 = std::max(t0, ta);
    if (std::isfinite(tb) || tb < t1) t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  ray.tMin = t0;
  ray.tMax = t1;
  return true;
}

namespace {

// Adaptive over-relaxation of the enhanced tracer (Balint and Valasek 2018): each ray's cap
// starts at MarchOptions::omega, moves a fraction kOmegaGrow of the way to kOmegaMax after every
// step whose unbounding spheres overlapped, and falls a fraction kOmegaShrink of the way back
// to 1 after a rollback.
constexpr double kOmegaMax = 1.95;
constexpr double kOmegaGrow = 0.5;
constexpr double kOmegaShrink = 0.5;

/// One ray's march. point() is where the next evaluation goes; advance(f) consumes it.
struct Marcher {
  TracerKind kind = TracerKind::Sphere;
  const MarchOptions* mo = nullptr;
  double L = 1.0, invL = 1.0, footprint = 0.0;
  Vec3 o{0.0}, d{0.0};
  double t = 0.0, tEnd = 0.0;
  bool clipped = false;  // the march starts on the bounds (at the clipped entry, tMin > 0)
  int steps = 0;
  bool done = false, hit = false, atEntry = false;
  // enhanced: omega is this ray's cap on the relaxation, grown after every step whose spheres
  // overlapped and shrunk after a rollback
  double omega = 1.0, prevT = 0.0, prevR = 0.0, stepLen = 0.0;
  bool fellBack = false;
  double failT = 0.0, failR = 0.0;
  // segment
  double seg = 0.0;

  void init(const Ray& r, TracerKind k, const MarchOptions& options, double lipschitz) {
    kind = k;
    mo = &options;
    L = lipschitz > 0 ? lipschitz : 1.0;
    invL = 1.0 / L;
    footprint = r.footprint;
    o = r.origin;
    d = r.direction;
    t = r.tMin;
    tEnd = r.tMax;
    clipped = r.tMin > 0;
    steps = 0;
    hit = atEntry = false;
    done = !(r.tMin <= r.tMax);
    omega = options.omega;
    prevT = t;
    prevR = stepLen = 0.0;
    fellBack = false;
    seg = tEnd - t;
  }
  Vec3 point() const { return o + t * d; }
  /// Over-relaxation factor for a distance falling with slope c (0 = grazing, 1 = head-on):
  /// the largest step that keeps consecutive spheres overlapping in front of a plane is
  /// 2 r / (1 + c); take 98% of it, capped by omega.
  double relaxation(double c) const { return std::clamp(0.98 * 2.0 / (1.0 + c), 1.0, omega); }
  double threshold() const { return std::max(mo->epsilon * footprint * t, mo->minEpsilon); }

  void advance(double f, eval::LocalBounds* bounds) {
    ++steps;
    const double r = f * invL, thr = threshold();
    if (steps == 1 && r < thr) {  // the clipped ray starts on or inside the surface
      hit = done = true;
      atEntry = clipped && r < 0;
      return;
    }
    switch (kind) {
      case TracerKind::Enhanced: {
        const double absR = std::abs(r);
        const bool fail = omega > 1.0 && absR + prevR < stepLen;
        if (fail) {  // the relaxed step left the previous unbounding sphere: fall back
          failT = t;
          failR = r;
          t = prevT + prevR;  // the plain sphere-tracing step from the previous point
          stepLen = prevR;
          fellBack = true;
          omega = 1.0 + kOmegaShrink * (omega - 1.0);
          break;
        }
        if (steps > 1 && !fellBack) omega += kOmegaGrow * (kOmegaMax - omega);  // the spheres overlapped
        if (absR < thr) {
          hit = done = true;
          return;
        }
        double w = 1.0;  // first step and fallback points: no slope estimate
        if (fellBack && failR > 0 && r > 0 && t + r >= failT - failR) {
          // The fallback point's sphere reaches the failed point's sphere: the gap between
          // them is free of surface, so continue from the failed point (already evaluated).
          double c = std::clamp((absR - failR) / std::max(1e-300, failT - t), 0.0, 1.0);
          w = relaxation(c);
          prevT = failT;
          prevR = failR;
          fellBack = false;
          stepLen = w * failR;
          t = failT + stepLen;
          break;
        }
        if (steps > 1 && !fellBack) w = relaxation(std::clamp((prevR - absR) / std::max(1e-300, t - prevT), 0.0, 1.0));
        fellBack = false;
        prevT = t;
        prevR = absR;
        stepLen = w * r;
        t += stepLen;
        break;
      }
      case TracerKind::Segment: {
        if (r < thr) {
          hit = done = true;
          return;
        }
        double s = std::min(seg, tEnd - t);
        if (!(s > 0)) s = r;
        double lam = bounds ? bounds->segment(point(), point() + s * d).lipschitz : L;
        lam = std::min(lam, L);
        double tau = lam > 0 ? std::min(s, f / lam) : s;
        tau = std::max(tau, r);  // f / L is always safe: never step less than sphere tracing
        t += tau;
        seg = mo->kappa * tau;
        break;
      }
      case TracerKind::Sphere:
      case TracerKind::Vdb:  // not marched here (renderProgram refuses it)
        if (r < thr) {
          hit = done = true;
          return;
        }
        t += r;
        break;
    }
    // A relaxed step past the end of the ray is only a miss when the last point's sphere reaches
    // the end; else the part between is unchecked: evaluate at the end (its sphere must overlap the
    // last one, or the step is rolled back as any other).
    if (kind == TracerKind::Enhanced && t > tEnd && prevT + prevR < tEnd) {
      t = tEnd;
      stepLen = tEnd - prevT;
    }
    if (t > tEnd || steps >= mo->maxSteps) done = true;
  }
};

RayHit traceOne(const eval::Program& program, const Ray& ray, TracerKind kind, const MarchOptions& options,
                eval::Workspace& ws, eval::LocalBounds* bounds) {
  Marcher m;
  m.init(ray, kind, options, program.lipschitz());
  while (!m.done) {
    Vec3 p = m.point();
    double f = 0;
    program.eval(&p.x, &p.y, &p.z, 1, &f, ws);
    m.advance(f, bounds);
  }
  return RayHit{m.hit, m.t, m.steps, m.atEntry};
}

/// Whether the renderer shades points evaluated by `program` with the program's analytic gradient
/// (Program::analyticGradients: forward-mode through the op formulas) or with tetrahedral
/// differences over the pixel footprint: analytic when every op's formula says so
/// (kAnalyticNormal in eval/formulas.h, which keeps the choice the reference images were rendered
/// with; changing it changes the rendered bytes).
bool analyticNormals(const eval::Program& program) {
  for (const Instr& in : program.code())
    if (!eval::analyticNormalOf(in.op)) return false;
  return true;
}

const Vec3 kTetrahedron[4] = {Vec3(1, -1, -1), Vec3(-1, -1, 1), Vec3(-1, 1, -1), Vec3(1, 1, 1)};

/// The normal from the values at the tetrahedral stencil p + h k[i].
Vec3 stencilNormal(const double* ds) {
  const Vec3* k = kTetrahedron;
  Vec3 n = k[0] * ds[0] + k[1] * ds[1] + k[2] * ds[2] + k[3] * ds[3];
  double l = glm::length(n);
  return l > 0 ? n / l : Vec3(0.0, 1.0, 0.0);
}

/// The unit normal from an analytic gradient, or false when it has no direction.
bool normalFromGradient(const Vec3& g, Vec3* n) {
  double l = glm::length(g);
  if (!(l > 1e-9 && std::isfinite(l))) return false;
  *n = g / l;
  return true;
}

/// Normals at n points all evaluated by `program` (analytic where analyticNormals(), else or
/// where the gradient vanishes tetrahedral differences with step h[i], all stencils in one
/// evaluation: one call of a custom function per batch). Counts the evaluations.
void normalsAt(const eval::Program& program, const Vec3* p, const double* h, size_t n, Vec3* out, eval::Workspace& ws,
               std::vector<Vec3>& gradients, uint64_t* evaluations) {
  const bool analytic = analyticNormals(program);
  if (analytic) {
    gradients.resize(n);
    program.analyticGradients(p, n, nullptr, gradients.data(), ws);
  }
  std::vector<uint32_t> stencil;
  for (size_t i = 0; i < n; ++i) {
    if (analytic && normalFromGradient(gradients[i], &out[i])) {
      *evaluations += 1;
      continue;
    }
    stencil.push_back(uint32_t(i));
  }
  if (stencil.empty()) return;
  const size_t m = stencil.size();
  std::vector<double> xs(4 * m), ys(4 * m), zs(4 * m), ds(4 * m);
  for (size_t j = 0; j < m; ++j)
    for (int k = 0; k < 4; ++k) {
      const Vec3 q = p[stencil[j]] + h[stencil[j]] * kTetrahedron[k];
      xs[4 * j + size_t(k)] = q.x, ys[4 * j + size_t(k)] = q.y, zs[4 * j + size_t(k)] = q.z;
    }
  program.eval(xs.data(), ys.data(), zs.data(), 4 * m, ds.data(), ws);
  for (size_t j = 0; j < m; ++j) out[stencil[j]] = stencilNormal(&ds[4 * j]);
  *evaluations += 4 * m;
}

/// Region pruning for rendering: the scene bounds are cut into up to 16^3 cells and the program
/// is pruned to each cell (eval::LeafPrograms: hierarchically, exact within the cell grown by an
/// eighth of a cell), so every evaluation runs only what can matter where its point is. Points
/// outside the cells use the whole program. Results are identical to the whole program's.
class RegionPrograms {
 public:
  static constexpr int kCells = 16;
  RegionPrograms(const eval::Program& program, const Aabb& bounds) : full_(program) {
    const Vec3 size = bounds.size();
    cell_ = std::max({size.x, size.y, size.z}) / kCells;
    for (int a = 0; a < 3; ++a) {
      o_[a] = int(std::floor(bounds.min[a] / cell_));
      n_[a] = std::max(1, int(std::ceil(bounds.max[a] / cell_)) - o_[a]);
    }
    std::vector<std::array<int, 3>> origins;
    for (int i = 0; i < n_[0]; ++i)
      for (int j = 0; j < n_[1]; ++j)
        for (int k = 0; k < n_[2]; ++k) origins.push_back({(o_[0] + i) * 8, (o_[1] + j) * 8, (o_[2] + k) * 8});
    programs_ = std::make_unique<eval::LeafPrograms>(program, origins, cell_ / 8.0, 1);
  }
  int cellOf(double x, double y, double z) const {
    const double q[3] = {x, y, z};
    int c[3];
    for (int a = 0; a < 3; ++a) {
      c[a] = int(std::floor(q[a] / cell_)) - o_[a];
      if (!(c[a] >= 0 && c[a] < n_[a])) return -1;
    }
    return (c[0] * n_[1] + c[1]) * n_[2] + c[2];
  }
  const eval::Program& forCell(int c) const { return c < 0 ? full_ : programs_->forLeaf(size_t(c)); }
  double meanInstructions() const { return programs_->meanInstructions(); }

 private:
  const eval::Program& full_;
  double cell_ = 1.0;
  int o_[3] = {0, 0, 0}, n_[3] = {1, 1, 1};
  std::unique_ptr<eval::LeafPrograms> programs_;
};

class SdfTileTracer : public detail::TileTracer {
 public:
  SdfTileTracer(const eval::Program& program, const RenderOptions& options, const RegionPrograms* regions = nullptr)
      : prog_(program), opt_(options), ws_(program.workspace()), regions_(regions) {
    if (options.tracer == TracerKind::Segment) bounds_ = std::make_unique<eval::LocalBounds>(program);
  }

  // The cone pre-pass (cones.cpp) moves each ray's start over what its cones certified clear.
  // Also records each ray's clipped entry, so that a ray whose start was moved (by the cones or
  // by temporal reuse) is never taken for one that starts inside the solid at the bounds.
  void prepass(std::vector<Ray>& rays, detail::Counters& c) override {
    entries_.resize(rays.size());
    for (size_t i = 0; i < rays.size(); ++i) entries_[i] = rays[i].tMin;
    if (!usesCones(opt_.tracer, opt_.march)) return;
    uint64_t evaluations = 0;
    detail::coneStarts(rays, opt_.march, invLipschitz(),
                       [&](const double* x, const double* y, const double* z, size_t m, double* d) { evalField(x, y, z, m, d); },
                       starts_, &evaluations);
    for (size_t i = 0; i < rays.size(); ++i) rays[i].tMin = starts_[i];
    c.traceEvaluations += evaluations;
    c.coneEvaluations += evaluations;
  }

  void trace(const std::vector<Ray>& rays, std::vector<detail::Primary>& out, detail::Counters& c) override {
    const size_t n = rays.size();
    marchers_.resize(n);
    for (size_t i = 0; i < n; ++i) {
      marchers_[i].init(rays[i], opt_.tracer, opt_.march, prog_.lipschitz());
      if (entries_.size() == n) marchers_[i].clipped = entries_[i] > 0 && rays[i].tMin == entries_[i];
    }
    active_.clear();
    for (size_t i = 0; i < n; ++i)
      if (!marchers_[i].done) active_.push_back(uint32_t(i));
    uint64_t q0 = bounds_ ? bounds_->queries() : 0;
    while (!active_.empty()) {
      const size_t m = active_.size();
      xs_.resize(m); ys_.resize(m); zs_.resize(m); ds_.resize(m);
      for (size_t j = 0; j < m; ++j) {
        Vec3 p = marchers_[active_[j]].point();
        xs_[j] = p.x; ys_[j] = p.y; zs_[j] = p.z;
      }
      evalField(xs_.data(), ys_.data(), zs_.data(), m, ds_.data());
      c.traceEvaluations += m;
      size_t keep = 0;
      for (size_t j = 0; j < m; ++j) {
        Marcher& mr = marchers_[active_[j]];
        mr.advance(ds_[j], bounds_.get());
        if (!mr.done) active_[keep++] = active_[j];
      }
      active_.resize(keep);
    }
    if (bounds_) c.lipschitzQueries += bounds_->queries() - q0;
    out.resize(n);
    for (size_t i = 0; i < n; ++i) {
      const Marcher& mr = marchers_[i];
      out[i] = detail::Primary{mr.hit, mr.t, mr.steps, mr.atEntry};
    }
  }

  void surface(const std::vector<Vec3>& points, const std::vector<Vec3>& dirs, const std::vector<detail::Primary>& hits,
               std::vector<detail::Surface>& out, detail::Counters& c) override {
    const size_t n = points.size();
    out.resize(n);
    xs_.resize(n); ys_.resize(n); zs_.resize(n); ds_.resize(n);
    mats_.resize(n);
    for (size_t i = 0; i < n; ++i) {
      xs_[i] = points[i].x; ys_[i] = points[i].y; zs_[i] = points[i].z;
    }
    uint64_t normalEvaluations = 0;
    byRegion(xs_.data(), ys_.data(), zs_.data(), n, [&](const eval::Program& p, const double* x, const double* y,
                                                        const double* z, size_t m, const uint32_t* idx) {
      rd_.resize(m), rm_.resize(m), rp_.resize(m), rh_.resize(m), rn_.resize(m);
      p.evalMaterials(x, y, z, m, rd_.data(), rm_.data(), ws_);
      for (size_t j = 0; j < m; ++j) {
        ds_[idx[j]] = rd_[j], mats_[idx[j]] = rm_[j];
        rp_[j] = points[idx[j]];
        rh_[j] = std::max(1e-6, 0.5 * hits[idx[j]].t * opt_.camera.footprint(opt_.height * opt_.samples));
      }
      normalsAt(p, rp_.data(), rh_.data(), m, rn_.data(), ws_, rg_, &normalEvaluations);
      for (size_t j = 0; j < m; ++j) out[idx[j]].normal = rn_[j];
    });
    c.shadingEvaluations += n + normalEvaluations;
    for (size_t i = 0; i < n; ++i) {
      out[i].baseColor = mats_[i].baseColor;
      out[i].metallic = mats_[i].metallic;
      out[i].roughness = mats_[i].roughness;
    }
  }

  void field(const double* x, const double* y, const double* z, size_t n, double* d) override { evalField(x, y, z, n, d); }
  double invLipschitz() const override { return 1.0 / (prog_.lipschitz() > 0 ? prog_.lipschitz() : 1.0); }

  // No point of [t0, t1] can be a hit: f / L stays at or above the hit threshold, which grows
  // with t, so the threshold at t1 bounds it on the whole segment.
  // The ball of radius lo / L about the point at t1 is empty too, so the march may start at its
  // far side (*advance).
  bool certifyClear(const Ray& r, double t0, double t1, detail::Counters& c, double* advance) override {
    *advance = 0.0;
    if (!cert_) cert_ = std::make_unique<eval::LocalBounds>(prog_);
    if (!cert_->complete()) return false;
    const double L = prog_.lipschitz() > 0 ? prog_.lipschitz() : 1.0;
    ++c.reuseQueries;
    const eval::LocalBound b = cert_->segment(r.origin + t0 * r.direction, r.origin + t1 * r.direction);
    if (!(b.lo > L * clearance(r, t1) * (1.0 + 1e-6))) return false;
    *advance = b.lo / L;
    return true;
  }
  double clearance(const Ray& r, double t) const override {
    return std::max(opt_.march.epsilon * r.footprint * t, opt_.march.minEpsilon);
  }

 private:
  // Calls f(program, x, y, z, m, idx) for the points of each region (idx: their positions in
  // the input), or once for all points without regions.
  template <typename F>
  void byRegion(const double* x, const double* y, const double* z, size_t n, F&& f) {
    if (!regions_) {
      ridx_.resize(n);
      for (size_t i = 0; i < n; ++i) ridx_[i] = uint32_t(i);
      f(prog_, x, y, z, n, ridx_.data());
      return;
    }
    rcell_.resize(n), ridx_.resize(n);
    for (size_t i = 0; i < n; ++i) rcell_[i] = regions_->cellOf(x[i], y[i], z[i]), ridx_[i] = uint32_t(i);
    std::stable_sort(ridx_.begin(), ridx_.end(), [&](uint32_t a, uint32_t b) { return rcell_[a] < rcell_[b]; });
    rx_.resize(n), ry_.resize(n), rz_.resize(n);
    for (size_t i = 0; i < n; ++i) rx_[i] = x[ridx_[i]], ry_[i] = y[ridx_[i]], rz_[i] = z[ridx_[i]];
    for (size_t s = 0; s < n;) {
      size_t e = s + 1;
      while (e < n && rcell_[ridx_[e]] == rcell_[ridx_[s]]) ++e;
      f(regions_->forCell(rcell_[ridx_[s]]), rx_.data() + s, ry_.data() + s, rz_.data() + s, e - s, ridx_.data() + s);
      s = e;
    }
  }
  void evalField(const double* x, const double* y, const double* z, size_t n, double* d) {
    if (!regions_) {
      prog_.eval(x, y, z, n, d, ws_);
      return;
    }
    byRegion(x, y, z, n, [&](const eval::Program& p, const double* px, const double* py, const double* pz, size_t m,
                             const uint32_t* idx) {
      rd_.resize(m);
      p.eval(px, py, pz, m, rd_.data(), ws_);
      for (size_t j = 0; j < m; ++j) d[idx[j]] = rd_[j];
    });
  }

  const eval::Program& prog_;
  const RenderOptions& opt_;
  eval::Workspace ws_;
  const RegionPrograms* regions_ = nullptr;
  std::vector<int> rcell_;
  std::vector<uint32_t> ridx_;
  std::vector<double> rx_, ry_, rz_, rd_, rh_;
  std::vector<Vec3> rp_, rn_, rg_;  // points, normals and gradients of one region
  std::vector<eval::MaterialSample> rm_;
  std::unique_ptr<eval::LocalBounds> bounds_;
  std::unique_ptr<eval::LocalBounds> cert_;  // temporal reuse certificates (own query count)
  std::vector<Marcher> marchers_;
  std::vector<double> starts_, entries_;  // cone starts; each ray's tMin before the pre-pass
  std::vector<uint32_t> active_;
  std::vector<double> xs_, ys_, zs_, ds_;
  std::vector<eval::MaterialSample> mats_;
};

}  // namespace

RayHit traceSphere(const eval::Program& program, const Ray& ray, const MarchOptions& options, eval::Workspace& ws) {
  return traceOne(program, ray, TracerKind::Sphere, options, ws, nullptr);
}
RayHit traceEnhanced(const eval::Program& program, const Ray& ray, const MarchOptions& options, eval::Workspace& ws) {
  return traceOne(program, ray, TracerKind::Enhanced, options, ws, nullptr);
}
RayHit traceSegment(const eval::Program& program, const Ray& ray, const MarchOptions& options, eval::Workspace& ws,
                    eval::LocalBounds& bounds) {
  return traceOne(program, ray, TracerKind::Segment, options, ws, &bounds);
}

Vec3 programNormal(const eval::Program& program, const Vec3& p, double h, eval::Workspace& ws) {
  Vec3 n;
  std::vector<Vec3> scratch;
  uint64_t evaluations = 0;
  normalsAt(program, &p, &h, 1, &n, ws, scratch, &evaluations);
  return n;
}

RenderResult renderProgram(const eval::Program& program, const SceneFrame& frame, const RenderOptions& options) {
  return renderProgram(program, frame, options, FrameReuse{});
}

RenderResult renderProgram(const eval::Program& program, const SceneFrame& frame, const RenderOptions& options,
                           const FrameReuse& reuse) {
  if (options.tracer == TracerKind::Vdb)
    throw Error(ErrorKind::InvalidInput, "renderProgram: the vdb tracer renders level sets (sample the scene first)");
  detail::DriverSetup setup;
  setup.clipBounds = frame.bounds;
  Aabb b = frame.bounds;
  if (!b.finite() || b.empty()) b = Aabb{Vec3(-1.0), Vec3(1.0)};
  setup.sceneBounds = b;
  setup.maxDistance = frame.maxDistance;
  setup.clipRays = true;
  setup.reuse = &reuse;
  // Region pruning for long programs (not for the segment tracer, whose local bounds walk the
  // whole program along each segment, nor for programs with custom functions: they have no local
  // bounds, and cells would split each batch into one call per cell).
  std::unique_ptr<RegionPrograms> regions;
  if (options.pruneRegions && program.code().size() > 24 && options.tracer != TracerKind::Segment && b.finite() &&
      !program.hasCustom())
    regions = std::make_unique<RegionPrograms>(program, b);
  const RegionPrograms* rp = regions.get();
  RenderResult result = detail::renderTiles(options, setup, [&] { return std::make_unique<SdfTileTracer>(program, options, rp); });
  if (rp) result.stats.regionInstructions = rp->meanInstructions();
  return result;
}

}  // namespace sdfkit::render
