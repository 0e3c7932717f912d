// Sphere, enhanced and segment tracing of SDF programs. One state machine per ray
// (Marcher) is shared by the single-ray functions and the tile tracer, which marches all
// rays of a tile together and evaluates the points of the live rays in one batch.
#include <algorithm>
#include <cmath>
#include <memory>
#include <unordered_map>

#include "core/error.h"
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

/// One ray's march. point() is where the next evaluation goes; advance(f) consumes it.
struct Marcher {
  TracerKind kind = TracerKind::Sphere;
  const MarchOptions* mo = nullptr;
  double L = 1.0, invL = 1.0, footprint = 0.0;
  Vec3 o{0.0}, d{0.0};
  double t = 0.0, tEnd = 0.0;
  bool clipped = false;  // tMin > 0: the march starts on the bounds
  int steps = 0;
  bool done = false, hit = false, atEntry = false;
  // enhanced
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
          break;
        }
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
      default:  // sphere
        if (r < thr) {
          hit = done = true;
          return;
        }
        t += r;
        break;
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

/// Forward-mode derivative of the flat program at one point: value and world gradient.
/// Returns false when the program holds an op it does not know.
class GradientWalker {
 public:
  explicit GradientWalker(const eval::Program& prog) : prog_(prog) {
    P_.resize(size_t(prog.pointRegisters()));
    J_.resize(size_t(prog.pointRegisters()));
    V_.resize(size_t(prog.valueRegisters()));
    G_.resize(size_t(prog.valueRegisters()));
  }

  bool gradient(const Vec3& pw, Vec3* gOut) {
    const double* params = prog_.params().data();
    P_[0] = pw;
    J_[0] = Mat3(1.0);
    for (const Instr& in : prog_.code()) {
      const double* pr = params + in.param;
      switch (in.op) {
        case Op::Sphere: case Op::Box: case Op::RoundBox: case Op::Torus: case Op::Capsule:
        case Op::Cylinder: case Op::Plane: {
          Vec3 gl;
          V_[in.dst] = primitive(in.op, pr, P_[in.a], &gl);
          G_[in.dst] = glm::transpose(J_[in.a]) * gl;  // chain rule: grad_world = J^T grad_local
          break;
        }
        case Op::Affine:
        case Op::Translate: {
          Mat3 M(pr[0], pr[3], pr[6], pr[1], pr[4], pr[7], pr[2], pr[5], pr[8]);  // from row-major
          P_[in.dst] = M * P_[in.a] + Vec3(pr[9], pr[10], pr[11]);
          J_[in.dst] = M * J_[in.a];
          break;
        }
        case Op::Mirror: {
          unsigned mask = static_cast<unsigned>(pr[0]);
          Vec3 p = P_[in.a];
          Mat3 J = J_[in.a];
          for (int a = 0; a < 3; ++a)
            if ((mask & (1u << a)) && p[a] < 0) {
              p[a] = -p[a];
              for (int c = 0; c < 3; ++c) J[c][a] = -J[c][a];  // negate row a
            }
          P_[in.dst] = p;
          J_[in.dst] = J;
          break;
        }
        case Op::Scale:
          V_[in.dst] *= pr[0];
          G_[in.dst] *= pr[0];
          break;
        case Op::Min:
        case Op::Max:
        case Op::Subtract: {
          double a = V_[in.a], b = V_[in.b];
          Vec3 ga = G_[in.a], gb = G_[in.b];
          if (in.op == Op::Subtract) {
            b = -b;
            gb = -gb;
          }
          bool takeB = in.op == Op::Min ? b < a : b > a;
          V_[in.dst] = takeB ? b : a;
          G_[in.dst] = takeB ? gb : ga;
          break;
        }
        case Op::SmoothMin:
        case Op::SmoothMax:
        case Op::SmoothSubtract: {
          const double k = pr[0];
          const double sg = in.op == Op::SmoothMin ? 1.0 : -1.0;
          const double sb = in.op == Op::SmoothSubtract ? -1.0 : 1.0;
          double av = sg * V_[in.a], bv = sg * sb * V_[in.b];
          double h = std::clamp(0.5 + 0.5 * (bv - av) / k, 0.0, 1.0);
          double r = bv + (av - bv) * h - k * h * (1.0 - h);
          // d smin / da = h, d smin / db = 1 - h; the signs cancel for the value's gradient.
          Vec3 g = h * G_[in.a] + (1.0 - h) * sb * G_[in.b];
          V_[in.dst] = sg * r;
          G_[in.dst] = g;
          break;
        }
        default:
          return false;
      }
    }
    *gOut = G_[0];
    return true;
  }

 private:
  static double primitive(Op op, const double* pr, const Vec3& p, Vec3* g) {
    auto safeNorm = [](const Vec3& v) {
      double l = glm::length(v);
      return l > 0 ? v / l : Vec3(0.0);
    };
    switch (op) {
      case Op::Sphere:
        *g = safeNorm(p);
        return glm::length(p) - pr[0];
      case Op::Box:
      case Op::RoundBox: {
        double rr = op == Op::RoundBox ? pr[3] : 0.0;
        Vec3 q = glm::abs(p) - (Vec3(pr[0], pr[1], pr[2]) - Vec3(rr));
        Vec3 s(p.x < 0 ? -1.0 : 1.0, p.y < 0 ? -1.0 : 1.0, p.z < 0 ? -1.0 : 1.0);
        double mq = std::max(q.x, std::max(q.y, q.z));
        if (mq > 0) {
          Vec3 m = glm::max(q, Vec3(0.0));
          *g = s * safeNorm(m);
        } else {
          int axis = q.x >= q.y && q.x >= q.z ? 0 : (q.y >= q.z ? 1 : 2);
          *g = Vec3(0.0);
          (*g)[axis] = s[axis];
        }
        return glm::length(glm::max(q, Vec3(0.0))) + std::min(mq, 0.0) - rr;
      }
      case Op::Torus: {
        double lxz = std::sqrt(p.x * p.x + p.z * p.z);
        double qx = lxz - pr[0];
        double l = std::sqrt(qx * qx + p.y * p.y);
        Vec3 radial = lxz > 0 ? Vec3(p.x / lxz, 0.0, p.z / lxz) : Vec3(1.0, 0.0, 0.0);
        *g = l > 0 ? (qx / l) * radial + Vec3(0.0, p.y / l, 0.0) : Vec3(0.0);
        return l - pr[1];
      }
      case Op::Capsule: {
        Vec3 a(pr[0], pr[1], pr[2]), ba = Vec3(pr[3], pr[4], pr[5]) - a, pa = p - a;
        double l2 = glm::dot(ba, ba);
        double h = l2 > 0 ? std::clamp(glm::dot(pa, ba) / l2, 0.0, 1.0) : 0.0;
        Vec3 e = pa - ba * h;
        *g = safeNorm(e);
        return glm::length(e) - pr[6];
      }
      case Op::Cylinder: {
        double lxz = std::sqrt(p.x * p.x + p.z * p.z);
        Vec3 radial = lxz > 0 ? Vec3(p.x / lxz, 0.0, p.z / lxz) : Vec3(1.0, 0.0, 0.0);
        Vec3 axial(0.0, p.y < 0 ? -1.0 : 1.0, 0.0);
        double dx = lxz - pr[0], dy = std::abs(p.y) - pr[1];
        double mx = std::max(dx, 0.0), my = std::max(dy, 0.0), l = std::sqrt(mx * mx + my * my);
        if (std::max(dx, dy) > 0) *g = l > 0 ? (mx / l) * radial + (my / l) * axial : radial;
        else *g = dx > dy ? radial : axial;
        return std::min(std::max(dx, dy), 0.0) + l;
      }
      case Op::Plane:
        *g = Vec3(pr[0], pr[1], pr[2]);
        return glm::dot(p, *g) + pr[3];
      default:
        *g = Vec3(0.0);
        return 0.0;
    }
  }

  const eval::Program& prog_;
  std::vector<Vec3> P_;
  std::vector<Mat3> J_;
  std::vector<double> V_;
  std::vector<Vec3> G_;
};

Vec3 tetrahedralNormal(const eval::Program& program, const Vec3& p, double h, eval::Workspace& ws) {
  static const Vec3 k[4] = {Vec3(1, -1, -1), Vec3(-1, -1, 1), Vec3(-1, 1, -1), Vec3(1, 1, 1)};
  double xs[4], ys[4], zs[4], ds[4];
  for (int i = 0; i < 4; ++i) {
    Vec3 q = p + h * k[i];
    xs[i] = q.x; ys[i] = q.y; zs[i] = q.z;
  }
  program.eval(xs, ys, zs, 4, ds, ws);
  Vec3 n = k[0] * ds[0] + k[1] * ds[1] + k[2] * ds[2] + k[3] * ds[3];
  double l = glm::length(n);
  return l > 0 ? n / l : Vec3(0.0, 1.0, 0.0);
}

Vec3 normalAt(GradientWalker& walker, const eval::Program& program, const Vec3& p, double h, eval::Workspace& ws,
              bool* usedFiniteDifferences) {
  Vec3 g;
  if (walker.gradient(p, &g)) {
    double l = glm::length(g);
    if (l > 1e-9 && std::isfinite(l)) {
      *usedFiniteDifferences = false;
      return g / l;
    }
  }
  *usedFiniteDifferences = true;
  return tetrahedralNormal(program, p, h, ws);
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
      : prog_(program), opt_(options), ws_(program.workspace()), walker_(program), regions_(regions) {
    if (options.tracer == TracerKind::Segment) bounds_ = std::make_unique<eval::LocalBounds>(program);
  }

  void trace(const std::vector<Ray>& rays, std::vector<detail::Primary>& out, detail::Counters& c) override {
    const size_t n = rays.size();
    marchers_.resize(n);
    for (size_t i = 0; i < n; ++i) marchers_[i].init(rays[i], opt_.tracer, opt_.march, prog_.lipschitz());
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
    byRegion(xs_.data(), ys_.data(), zs_.data(), n, [&](const eval::Program& p, const double* x, const double* y,
                                                        const double* z, size_t m, const uint32_t* idx) {
      rd_.resize(m), rm_.resize(m);
      p.evalMaterials(x, y, z, m, rd_.data(), rm_.data(), ws_);
      for (size_t j = 0; j < m; ++j) ds_[idx[j]] = rd_[j], mats_[idx[j]] = rm_[j];
    });
    c.shadingEvaluations += n;
    for (size_t i = 0; i < n; ++i) {
      double step = std::max(1e-6, 0.5 * hits[i].t * opt_.camera.footprint(opt_.height * opt_.samples));
      bool fd = false;
      const int cell = regions_ ? regions_->cellOf(points[i].x, points[i].y, points[i].z) : -1;
      if (cell >= 0) {
        auto& w = walkers_[cell];
        if (!w) w = std::make_unique<GradientWalker>(regions_->forCell(cell));
        out[i].normal = normalAt(*w, regions_->forCell(cell), points[i], step, ws_, &fd);
      } else {
        out[i].normal = normalAt(walker_, prog_, points[i], step, ws_, &fd);
      }
      c.shadingEvaluations += fd ? 4 : 1;
      out[i].baseColor = mats_[i].baseColor;
      out[i].metallic = mats_[i].metallic;
      out[i].roughness = mats_[i].roughness;
    }
  }

  void field(const double* x, const double* y, const double* z, size_t n, double* d) override { evalField(x, y, z, n, d); }
  double invLipschitz() const override { return 1.0 / (prog_.lipschitz() > 0 ? prog_.lipschitz() : 1.0); }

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
  GradientWalker walker_;
  const RegionPrograms* regions_ = nullptr;
  std::unordered_map<int, std::unique_ptr<GradientWalker>> walkers_;
  std::vector<int> rcell_;
  std::vector<uint32_t> ridx_;
  std::vector<double> rx_, ry_, rz_, rd_;
  std::vector<eval::MaterialSample> rm_;
  std::unique_ptr<eval::LocalBounds> bounds_;
  std::vector<Marcher> marchers_;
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
  GradientWalker walker(program);
  bool fd = false;
  return normalAt(walker, program, p, h, ws, &fd);
}

RenderResult renderProgram(const eval::Program& program, const SceneFrame& frame, const RenderOptions& options) {
  if (options.tracer == TracerKind::Vdb)
    throw Error(ErrorKind::InvalidInput, "renderProgram: the vdb tracer renders level sets (sample the scene first)");
  detail::DriverSetup setup;
  setup.clipBounds = frame.bounds;
  Aabb b = frame.bounds;
  if (!b.finite() || b.empty()) b = Aabb{Vec3(-1.0), Vec3(1.0)};
  setup.sceneBounds = b;
  setup.maxDistance = frame.maxDistance;
  setup.clipRays = true;
  // Region pruning for long programs (not for the segment tracer, whose local bounds walk the
  // whole program along each segment).
  std::unique_ptr<RegionPrograms> regions;
  if (options.pruneRegions && program.code().size() > 24 && options.tracer != TracerKind::Segment && b.finite())
    regions = std::make_unique<RegionPrograms>(program, b);
  const RegionPrograms* rp = regions.get();
  RenderResult result = detail::renderTiles(options, setup, [&] { return std::make_unique<SdfTileTracer>(program, options, rp); });
  if (rp) result.stats.regionInstructions = rp->meanInstructions();
  return result;
}

}  // namespace sdfkit::render
