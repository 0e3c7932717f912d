// The tile driver and the shading model: Lambert + normalised Blinn-Phong with material
// colours, a sky reflection for metals, Quilez soft shadows, five-tap ambient occlusion, a
// sky gradient and an optional shadow-catching floor. Lighting is computed in linear RGB,
// tone-mapped (Narkowicz's ACES fit) and encoded as sRGB.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>

#include <algorithm>
#include <cmath>

#include "core/parallel.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/process.h"
#include "render/detail.h"

namespace sdfkit::render {

namespace {
constexpr double kPi = 3.14159265358979323846;
const Vec3 kZenith(0.23, 0.42, 0.78);
const Vec3 kHorizon(0.66, 0.74, 0.85);
const Vec3 kBelow(0.52, 0.55, 0.60);
const Vec3 kSun(1.0, 0.95, 0.88);
const double kSunIntensity = 1.5;
const double kExposure = 0.62;  // before the ACES curve (its usual 0.6 pre-scale)
const Vec3 kFloorAlbedo(0.50, 0.49, 0.47);

Vec3 mix(const Vec3& a, const Vec3& b, double t) { return a + (b - a) * t; }

Vec3 aces(const Vec3& x) {
  Vec3 r;
  for (int c = 0; c < 3; ++c) {
    double v = std::max(0.0, x[c]) * kExposure;
    r[c] = std::clamp((v * (2.51 * v + 0.03)) / (v * (2.43 * v + 0.59) + 0.14), 0.0, 1.0);
  }
  return r;
}

/// Hemispherical sky light reaching a surface of normal n (linear, before tone mapping).
Vec3 skyAmbient(const Vec3& n) {
  double up = 0.5 + 0.5 * n.y;
  return mix(Vec3(0.30, 0.28, 0.26), Vec3(0.42, 0.52, 0.70), up);
}
}  // namespace

Vec3 skyColor(const Vec3& dir) {
  double y = std::clamp(dir.y, -1.0, 1.0);
  if (y >= 0) return mix(kHorizon, kZenith, std::pow(y, 0.55));
  return mix(kHorizon, kBelow, std::min(1.0, std::pow(-y, 0.5) * 1.3));
}

namespace detail {

/// Temporal reuse: how far in front of the reprojected surface a ray starts, in clearances
/// (TileTracer::clearance over the cosine), tried in turn until a certificate holds.
constexpr double kReuseBackoffs[] = {1.1, 2.0, 6.0, 24.0, 96.0};
/// Whole-ray miss certificates: a failed piece is split in two, up to this many times (the
/// pieces are tried front to back and the first that fails at the last level ends the attempt,
/// so a ray costs at most about 2 * kMissSplits + 1 queries).
constexpr int kMissSplits = 8;

namespace {

/// True when every piece of [a, b] is certified clear, splitting a failed piece in two up to
/// `splits` times.
bool certifyPieces(TileTracer& tr, const Ray& r, double a, double b, int splits, Counters& c) {
  double advance = 0.0;
  if (tr.certifyClear(r, a, b, c, &advance)) return true;
  if (splits <= 0) return false;
  const double m = 0.5 * (a + b);
  return certifyPieces(tr, r, a, m, splits - 1, c) && certifyPieces(tr, r, m, b, splits - 1, c);
}

/// The camera's frame and what primary rays need of it, computed once per image.
struct CameraBasis {
  Vec3 right, up, back, eye;
  double tanHalfFov = 1.0, aspect = 1.0, footprint = 0.0;
  int width = 1, height = 1;
};

CameraBasis cameraBasis(const RenderOptions& opt) {
  const glm::dmat4 m = opt.camera.worldFromCamera();
  CameraBasis b;
  b.right = Vec3(m[0]), b.up = Vec3(m[1]), b.back = Vec3(m[2]), b.eye = Vec3(m[3]);
  b.tanHalfFov = std::tan(0.5 * opt.camera.fovDegrees * kPi / 180.0);
  b.aspect = double(opt.width) / double(opt.height);
  b.footprint = opt.camera.footprint(opt.height * opt.samples);
  b.width = opt.width, b.height = opt.height;
  return b;
}

/// The primary ray through image point (fx, fy) (pixels from the top left), clipped to the
/// driver's bounds (an empty segment when it misses them).
Ray primaryRay(const CameraBasis& b, double fx, double fy, const DriverSetup& setup) {
  const double cx = (2.0 * fx / b.width - 1.0) * b.aspect * b.tanHalfFov, cy = (1.0 - 2.0 * fy / b.height) * b.tanHalfFov;
  Ray r;
  r.origin = b.eye;
  r.direction = glm::normalize(b.right * cx + b.up * cy - b.back);
  r.tMin = 0.0;
  r.tMax = setup.maxDistance;
  r.footprint = b.footprint;
  if (setup.clipRays && !clipRay(r, setup.clipBounds)) {
    r.tMin = 1.0;
    r.tMax = 0.0;
  }
  return r;
}

/// Temporal reuse: applies the previous frame's hints to a tile's rays (grid: each ray's index
/// on the sample grid). A certified miss gets an empty segment; a Start ray starts where a
/// certificate holds in front of the reprojected surface; every other ray stays as it is.
void applyHints(TileTracer& tr, const std::vector<RayHint>& hints, const std::vector<size_t>& grid, std::vector<Ray>& rays,
                Counters& c) {
  for (size_t i = 0; i < rays.size(); ++i) {
    Ray& r = rays[i];
    const RayHint& h = hints[grid[i]];
    if (!(r.tMin <= r.tMax) || h.kind == RayHint::None) continue;
    if (h.kind == RayHint::Miss) {
      if (certifyPieces(tr, r, r.tMin, r.tMax, kMissSplits, c)) {
        r.tMin = 1.0, r.tMax = 0.0;  // certified: no hit anywhere on the ray
        ++c.certifiedMisses;
      }
      continue;
    }
    double advance = 0.0;
    // start just in front of the reprojected surface, backing off farther when that fails
    const double margin = tr.clearance(r, h.t) * h.invCosine;
    for (double k : kReuseBackoffs) {
      const double ts = std::min(h.t - k * margin, r.tMax);
      if (!(ts > r.tMin)) break;  // nothing left to skip
      if (tr.certifyClear(r, r.tMin, ts, c, &advance)) {
        r.tMin = std::min(ts + advance, r.tMax);
        ++c.reusedRays;
        break;
      }
    }
  }
}

struct Lighting {
  Vec3 toLight;  ///< unit, towards the sun
};

Vec3 shadeSurface(const Surface& s, const Vec3& n, const Vec3& toEye, const Lighting& li, double shadow, double ao) {
  const Vec3 L = li.toLight, V = toEye;
  const double rough = std::clamp(s.roughness, 0.04, 1.0);
  const double metal = std::clamp(s.metallic, 0.0, 1.0);
  const Vec3 base = glm::clamp(s.baseColor, Vec3(0.0), Vec3(1.0));
  const double ndl = std::max(0.0, glm::dot(n, L));
  const double ndv = std::max(0.0, glm::dot(n, V));
  const Vec3 F0 = mix(Vec3(0.04), base, metal);
  const Vec3 diffuseColor = base * (1.0 - metal);
  Vec3 H = L + V;
  double hl = glm::length(H);
  H = hl > 0 ? H / hl : n;
  const double ndh = std::max(0.0, glm::dot(n, H));
  const double shin = std::clamp(2.0 / std::pow(rough, 4.0) - 2.0, 1.0, 4096.0);
  const double norm = (shin + 8.0) / (8.0 * kPi);
  const double vh = std::max(0.0, glm::dot(V, H));
  const Vec3 fresnel = F0 + (Vec3(1.0) - F0) * std::pow(1.0 - vh, 5.0);
  const Vec3 sun = kSun * (kSunIntensity * shadow);
  Vec3 color = diffuseColor * (sun * ndl + skyAmbient(n) * (0.75 * ao));
  color += fresnel * (norm * std::pow(ndh, shin) * ndl) * sun;
  // environment: the sky seen in the mirror direction, blurred towards the ambient with roughness
  Vec3 R = glm::reflect(-V, n);
  Vec3 env = mix(skyColor(R) * 1.1, skyAmbient(n), rough);
  Vec3 fenv = F0 + (Vec3(1.0) - F0) * std::pow(1.0 - ndv, 5.0) * (1.0 - rough);
  color += env * fenv * ao;
  return color;
}

/// Quilez soft shadows (improved penumbra estimate) for a batch of shadow rays.
void softShadows(TileTracer& tr, const std::vector<Vec3>& origins, const std::vector<double>& tStart,
                 const std::vector<double>& tEnd, const Vec3& dir, std::vector<double>& result, Counters& c) {
  const size_t n = origins.size();
  result.assign(n, 1.0);
  std::vector<double> t(tStart), ph(n, 1e20);
  std::vector<uint32_t> active;
  for (size_t i = 0; i < n; ++i)
    if (t[i] < tEnd[i]) active.push_back(uint32_t(i));
  const double k = 10.0, invL = tr.invLipschitz(), far = tr.farValue();
  std::vector<double> xs, ys, zs, ds;
  for (int step = 0; step < 128 && !active.empty(); ++step) {
    const size_t m = active.size();
    xs.resize(m); ys.resize(m); zs.resize(m); ds.resize(m);
    for (size_t j = 0; j < m; ++j) {
      Vec3 p = origins[active[j]] + dir * t[active[j]];
      xs[j] = p.x; ys[j] = p.y; zs[j] = p.z;
    }
    tr.field(xs.data(), ys.data(), zs.data(), m, ds.data());
    c.shadingEvaluations += m;
    size_t keep = 0;
    for (size_t j = 0; j < m; ++j) {
      const uint32_t i = active[j];
      const double raw = ds[j];
      const double h = raw * invL;
      const double minStep = 0.5 * tStart[i];
      if (h < 0.1 * tStart[i]) {
        result[i] = 0.0;
        continue;
      }
      if (raw < far) {
        double y = h * h / (2.0 * ph[i]);
        double d = std::sqrt(std::max(0.0, h * h - y * y));
        result[i] = std::min(result[i], k * d / std::max(1e-12, t[i] - y));
        ph[i] = h;
      }
      t[i] += std::max(h, minStep);
      if (result[i] < 0.002) {
        result[i] = 0.0;
        continue;
      }
      if (t[i] < tEnd[i]) active[keep++] = i;
    }
    active.resize(keep);
  }
  for (double& r : result) {
    r = std::clamp(r, 0.0, 1.0);
    r = r * r * (3.0 - 2.0 * r);
  }
}

/// Five-tap ambient occlusion along the normal (Quilez).
void ambientOcclusion(TileTracer& tr, const std::vector<Vec3>& points, const std::vector<Vec3>& normals, double scale,
                      std::vector<double>& result, Counters& c) {
  const size_t n = points.size();
  constexpr int kTaps = 5;
  std::vector<double> xs(n * kTaps), ys(n * kTaps), zs(n * kTaps), ds(n * kTaps);
  auto tapDistance = [&](int i) { return scale * (0.01 + 0.12 * double(i) / 4.0); };
  for (size_t i = 0; i < n; ++i)
    for (int k = 0; k < kTaps; ++k) {
      Vec3 p = points[i] + normals[i] * tapDistance(k);
      xs[i * kTaps + size_t(k)] = p.x; ys[i * kTaps + size_t(k)] = p.y; zs[i * kTaps + size_t(k)] = p.z;
    }
  if (n) tr.field(xs.data(), ys.data(), zs.data(), n * kTaps, ds.data());
  c.shadingEvaluations += n * kTaps;
  const double invL = tr.invLipschitz(), far = tr.farValue();
  result.resize(n);
  for (size_t i = 0; i < n; ++i) {
    double occ = 0.0, sca = 1.0;
    for (int k = 0; k < kTaps; ++k) {
      double h = tapDistance(k), raw = ds[i * kTaps + size_t(k)];
      double d = raw >= far ? h : raw * invL;  // beyond the narrow band outside: "at least h"
      occ += std::max(0.0, h - d) * sca;
      sca *= 0.95;
    }
    result[i] = std::clamp(1.0 - 3.0 * occ / scale, 0.0, 1.0);
  }
}

Vec3 boxFaceNormal(const Aabb& box, const Vec3& p) {
  int best = 0;
  double bestD = std::numeric_limits<double>::infinity();
  Vec3 n(0.0);
  for (int a = 0; a < 3; ++a) {
    double dmin = std::abs(p[a] - box.min[a]), dmax = std::abs(p[a] - box.max[a]);
    if (dmin < bestD) { bestD = dmin; best = a * 2; }
    if (dmax < bestD) { bestD = dmax; best = a * 2 + 1; }
  }
  n[best / 2] = (best & 1) ? 1.0 : -1.0;
  return n;
}

/// What every tile of one frame shares: the camera, the light, the scene's scales and the
/// temporal-reuse buffers (read-only while the tiles run, but `keep`, whose samples each tile
/// writes for its own pixels only).
struct Frame {
  const RenderOptions& opt;
  const DriverSetup& setup;
  int W, H, S, T, tilesX, GW;  ///< image, samples per axis, tile size, tiles per row, sample-grid width
  CameraBasis basis;
  Lighting li;
  double radius, aoScale, floorY;
  bool floorOn;
  Vec3 centre;
  Aabb shadowBox;
  std::vector<RayHint> hints;  ///< from the previous frame (empty: march every ray)
  SurfaceBuffer* keep;         ///< this frame's surfaces for the next (null: not kept)

  Frame(const RenderOptions& o, const DriverSetup& su)
      : opt(o), setup(su), W(o.width), H(o.height), S(o.samples), T(o.tileSize), basis(cameraBasis(o)) {
    tilesX = (W + T - 1) / T;
    GW = W * S;
    const Vec3 right = basis.right, back = basis.back;
    li.toLight = glm::normalize(Vec3(0.0, 1.0, 0.0) * 1.15 - right * 0.55 + back * 0.5);
    const Aabb& sb = setup.sceneBounds;
    radius = std::max(1e-6, 0.5 * glm::length(sb.size()));
    aoScale = 0.8 * radius;
    floorOn = opt.floor && !opt.transparent;
    floorY = sb.min.y;
    centre = sb.center();
    shadowBox = sb.expanded(0.05 * radius);
    const FrameReuse* reuse = setup.reuse;
    if (reuse && reuse->previous && !reuse->previous->empty()) hints = reprojectHints(*reuse->previous, opt);
    keep = reuse ? reuse->keep : nullptr;
    if (keep) {
      keep->camera = opt.camera;
      keep->width = GW;
      keep->height = H * S;
      keep->hit.assign(size_t(GW) * size_t(H * S), 0);
      keep->point.assign(keep->hit.size(), Vec3(0.0));
      keep->normal.assign(keep->hit.size(), Vec3(0.0));
      keep->color.assign(keep->hit.size(), Vec3(0.0));
    }
  }
  /// The hit threshold at distance t along a ray (what shadow and AO rays start beyond).
  double threshold(double t) const { return std::max(opt.march.epsilon * basis.footprint * t, 1e-5 * radius); }
};

/// One tile's primary rays (pixel by pixel, the samples inside), each ray's index on the sample
/// grid (temporal reuse), and what tracing them found.
struct TileRays {
  int x0, y0, x1, y1;
  std::vector<Ray> rays;
  std::vector<size_t> grid;
  std::vector<Primary> prim;
};

TileRays primaryRays(const Frame& f, int tile) {
  TileRays tr;
  tr.x0 = (tile % f.tilesX) * f.T, tr.y0 = (tile / f.tilesX) * f.T;
  tr.x1 = std::min(f.W, tr.x0 + f.T), tr.y1 = std::min(f.H, tr.y0 + f.T);
  const int S = f.S;
  tr.rays.reserve(size_t((tr.x1 - tr.x0) * (tr.y1 - tr.y0) * S * S));
  for (int py = tr.y0; py < tr.y1; ++py)
    for (int px = tr.x0; px < tr.x1; ++px)
      for (int sy = 0; sy < S; ++sy)
        for (int sx = 0; sx < S; ++sx) {
          tr.rays.push_back(primaryRay(f.basis, px + (sx + 0.5) / S, py + (sy + 0.5) / S, f.setup));
          if (!f.hints.empty() || f.keep) tr.grid.push_back(size_t(py * S + sy) * size_t(f.GW) + size_t(px * S + sx));
        }
  return tr;
}

/// The tile's rays that hit the model (their points, directions, primaries and surfaces) and
/// those that reach the floor instead.
struct TileHits {
  std::vector<uint32_t> hitIdx, floorIdx;
  std::vector<Vec3> hp, hd;
  std::vector<Primary> hprim;
  std::vector<Surface> surf;
};

TileHits sortHits(const Frame& f, const TileRays& tr, Counters& c) {
  TileHits h;
  for (size_t i = 0; i < tr.rays.size(); ++i) {
    const Ray& ray = tr.rays[i];
    const Primary& pr = tr.prim[i];
    c.steps += uint64_t(pr.steps);
    c.maxSteps = std::max<uint64_t>(c.maxSteps, uint64_t(pr.steps));
    if (pr.hit) {
      h.hitIdx.push_back(uint32_t(i));
      h.hp.push_back(ray.origin + ray.direction * pr.t);
      h.hd.push_back(ray.direction);
      h.hprim.push_back(pr);
    } else if (f.floorOn && ray.direction.y < -1e-9) {
      double tf = (f.floorY - ray.origin.y) / ray.direction.y;
      if (tf > 0) h.floorIdx.push_back(uint32_t(i));
    }
  }
  c.hits += h.hitIdx.size();
  return h;
}

/// Surfaces at the hits (the clip box's face where a ray hit its entry), kept for the next frame.
void hitSurfaces(const Frame& f, TileTracer& tracer, const TileRays& tr, TileHits& h, Counters& c) {
  tracer.surface(h.hp, h.hd, h.hprim, h.surf, c);
  for (size_t j = 0; j < h.hitIdx.size(); ++j) {
    Surface& sj = h.surf[j];
    if (h.hprim[j].atEntry) sj.normal = boxFaceNormal(f.setup.clipBounds, h.hp[j]);
    if (glm::dot(sj.normal, h.hd[j]) > 0 && h.hprim[j].atEntry) sj.normal = -sj.normal;
    if (f.keep) {
      const size_t g = tr.grid[h.hitIdx[j]];
      f.keep->hit[g] = 1;
      f.keep->point[g] = h.hp[j];
      f.keep->normal[g] = sj.normal;
    }
  }
}

/// The points that get shaded: model hits, then floor hits, with their normals, hit thresholds,
/// and light visibility (soft shadow) and ambient occlusion.
struct ShadingPoints {
  std::vector<Vec3> sp, sn;
  std::vector<double> thr;
  std::vector<double> shadow, ao;
};

ShadingPoints shadingPoints(const Frame& f, TileTracer& tracer, const TileRays& tr, const TileHits& h, Counters& c) {
  ShadingPoints s;
  for (size_t j = 0; j < h.hitIdx.size(); ++j) {
    s.sp.push_back(h.hp[j]);
    s.sn.push_back(h.surf[j].normal);
    s.thr.push_back(f.threshold(h.hprim[j].t));
  }
  for (uint32_t i : h.floorIdx) {
    const Ray& ray = tr.rays[i];
    double tf = (f.floorY - ray.origin.y) / ray.direction.y;
    s.sp.push_back(ray.origin + ray.direction * tf);
    s.sn.push_back(Vec3(0.0, 1.0, 0.0));
    s.thr.push_back(f.threshold(tf));
  }
  const size_t ns = s.sp.size();
  const Vec3& toLight = f.li.toLight;
  s.shadow.assign(ns, 1.0);
  s.ao.assign(ns, 1.0);
  if (f.opt.shadows && ns) {
    std::vector<Vec3> origins(ns);
    std::vector<double> t0(ns), t1(ns);
    for (size_t i = 0; i < ns; ++i) {
      double off = std::max(2.0 * s.thr[i], tracer.surfaceOffset());
      origins[i] = s.sp[i] + s.sn[i] * off;
      t0[i] = off;
      Ray r{origins[i], toLight, 0.0, 1e30, 0.0};
      t1[i] = (glm::dot(s.sn[i], toLight) <= 0.0) ? 0.0 : (clipRay(r, f.shadowBox) ? r.tMax : 0.0);
    }
    softShadows(tracer, origins, t0, t1, toLight, s.shadow, c);
    for (size_t i = 0; i < ns; ++i)
      if (glm::dot(s.sn[i], toLight) <= 0.0) s.shadow[i] = 0.0;
  }
  if (f.opt.ao && ns) ambientOcclusion(tracer, s.sp, s.sn, f.aoScale, s.ao, c);
  return s;
}

/// Per ray: the sky, the shaded model or the fading floor (linear, tone-mapped), and its alpha.
void composite(const Frame& f, const TileRays& tr, const TileHits& h, const ShadingPoints& s, std::vector<Vec3>& color,
               std::vector<double>& alpha) {
  const size_t n = tr.rays.size();
  color.resize(n);
  alpha.assign(n, f.opt.transparent ? 0.0 : 1.0);
  for (size_t i = 0; i < n; ++i) color[i] = skyColor(tr.rays[i].direction);
  for (size_t j = 0; j < h.hitIdx.size(); ++j) {
    uint32_t i = h.hitIdx[j];
    color[i] = aces(shadeSurface(h.surf[j], h.surf[j].normal, -h.hd[j], f.li, s.shadow[j], s.ao[j]));
    alpha[i] = 1.0;
    if (f.keep)
      f.keep->color[tr.grid[i]] = Vec3(linearToSrgb8(color[i].x), linearToSrgb8(color[i].y), linearToSrgb8(color[i].z));
  }
  for (size_t k = 0; k < h.floorIdx.size(); ++k) {
    uint32_t i = h.floorIdx[k];
    size_t si = h.hitIdx.size() + k;
    Vec3 p = s.sp[si];
    double ndl = std::max(0.0, f.li.toLight.y);
    Vec3 lit = kFloorAlbedo * (kSun * (kSunIntensity * ndl * s.shadow[si]) + skyAmbient(Vec3(0, 1, 0)) * (0.75 * s.ao[si]));
    double r = glm::length(Vec3(p.x - f.centre.x, 0.0, p.z - f.centre.z)) / (3.5 * f.radius);
    double fade = std::exp(-r * r);
    color[i] = mix(color[i], aces(lit), fade);
  }
}

/// The tile's pixels: the samples averaged (premultiplied), encoded, and their mean steps.
void resolvePixels(const Frame& f, const TileRays& tr, const std::vector<Vec3>& color, const std::vector<double>& alpha,
                   RenderResult& res) {
  const int SS = f.S * f.S;
  size_t ri = 0;
  for (int py = tr.y0; py < tr.y1; ++py)
    for (int px = tr.x0; px < tr.x1; ++px) {
      Vec3 acc(0.0);
      double a = 0.0, steps = 0.0;
      for (int k = 0; k < SS; ++k, ++ri) {
        acc += color[ri] * alpha[ri];
        a += alpha[ri];
        steps += tr.prim[ri].steps;
      }
      Vec3 col = a > 0 ? acc / a : Vec3(0.0);
      uint8_t* d = res.image.at(px, py);
      d[0] = linearToSrgb8(col.x);
      d[1] = linearToSrgb8(col.y);
      d[2] = linearToSrgb8(col.z);
      d[3] = uint8_t(std::lround(255.0 * a / SS));
      res.steps[size_t(py) * size_t(f.W) + size_t(px)] = float(steps / SS);
    }
}

void renderTile(const Frame& f, TileTracer& tracer, int tile, Counters& c, RenderResult& res) {
  TileRays tr = primaryRays(f, tile);
  tracer.prepass(tr.rays, c);
  if (!f.hints.empty()) applyHints(tracer, f.hints, tr.grid, tr.rays, c);
  tracer.trace(tr.rays, tr.prim, c);
  TileHits h = sortHits(f, tr, c);
  hitSurfaces(f, tracer, tr, h, c);
  const ShadingPoints s = shadingPoints(f, tracer, tr, h, c);
  std::vector<Vec3> color;
  std::vector<double> alpha;
  composite(f, tr, h, s, color, alpha);
  resolvePixels(f, tr, color, alpha, res);
}

TraceStats sumCounters(const std::vector<Counters>& counters) {
  TraceStats st;
  for (const Counters& c : counters) {
    st.hits += c.hits;
    st.steps += c.steps;
    st.maxSteps = std::max(st.maxSteps, c.maxSteps);
    st.traceEvaluations += c.traceEvaluations;
    st.shadingEvaluations += c.shadingEvaluations;
    st.lipschitzQueries += c.lipschitzQueries;
    st.reusedRays += c.reusedRays;
    st.certifiedMisses += c.certifiedMisses;
    st.reuseQueries += c.reuseQueries;
    st.coneEvaluations += c.coneEvaluations;
  }
  return st;
}

}  // namespace

RenderResult renderTiles(const RenderOptions& opt, const DriverSetup& setup,
                         const std::function<std::unique_ptr<TileTracer>()>& makeTracer) {
  if (opt.width < 1 || opt.height < 1 || opt.width > 16384 || opt.height > 16384)
    throwOptionError("width/height", "expected integers in [1, 16384]");
  if (opt.samples < 1 || opt.samples > 8) throwOptionError("samples", "expected an integer in [1, 8]");
  if (opt.tileSize < 1) throwOptionError("tile_size", "expected a positive number of pixels");
  Stopwatch clock;
  const Frame frame(opt, setup);
  const int nTiles = frame.tilesX * ((opt.height + opt.tileSize - 1) / opt.tileSize);
  std::vector<Counters> counters(static_cast<size_t>(nTiles));
  RenderResult res;
  res.image = Image(opt.width, opt.height);
  res.steps.assign(size_t(opt.width) * size_t(opt.height), 0.0f);

  ProgressStage progress("rendering", uint64_t(nTiles));
  sdfkit::core::parallelFor(tbb::blocked_range<int>(0, nTiles, 1),
                    [&](const tbb::blocked_range<int>& r) {
                      for (int tile = r.begin(); tile != r.end(); ++tile) {
                        std::unique_ptr<TileTracer> tracer = makeTracer();  // one per tile: never shared
                        renderTile(frame, *tracer, tile, counters[size_t(tile)], res);
                        progress.add();
                      }
                    },
                    tbb::simple_partitioner());

  res.stats = sumCounters(counters);
  res.stats.rays = uint64_t(opt.width) * uint64_t(opt.height) * uint64_t(opt.samples * opt.samples);
  res.stats.seconds = clock.seconds();
  return res;
}

}  // namespace detail
}  // namespace sdfkit::render
