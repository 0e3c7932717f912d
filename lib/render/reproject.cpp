// Temporal reuse: the previous frame's surfaces reprojected into the current camera.
//
// 1. Interior hits of the previous frame: a hit whose four neighbours on the sample grid are hits
//    of the same smooth, evenly shaded surface (normal, depth and colour deltas within bounds),
//    seen not grazing. Only these are reused: where the shading changes fast, a hit point moved
//    by a fraction of the hit threshold changes the colour by more than 1/255.
// 2. They are splatted into the current sample grid (each onto the 2 x 2 cells nearest to its
//    projection, nearest point first), keeping point, normal and distance.
// 3. A ray whose cell and its four neighbours hold splats of one smooth surface (depth and
//    normal deltas again) gets a Start hint: the distance of the centre splat's tangent plane
//    along the ray. Every other ray gets a Miss hint (its whole segment is tried for a miss),
//    unless a previous hit projects into its cell.
// The hints are only suggestions: the driver asks the tracer to certify every part of a ray it
// skips (TileTracer::certifyClear) and marches the ray from its start otherwise. Serial and in a
// fixed order, so the hints do not depend on the thread count.
#include <algorithm>
#include <cmath>
#include <limits>

#include "render/detail.h"

namespace sdfkit::render::detail {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kCosNormal = 0.8192;  // normal delta: at most 35 degrees between neighbours
constexpr double kDepthSlack = 3.0;    // depth delta: pixel footprints (over the cosine) per cell
constexpr double kColourSlack = 16.0;  // colour delta: sRGB levels per cell, times the cosine
constexpr double kMinCos = 0.15;       // grazing (|n . d| below this): marched from the start

/// Depth delta allowed between neighbouring cells of a surface seen at cosine `cosine`.
double depthTolerance(double depth, double footprint, double cosine) {
  return kDepthSlack * footprint * depth / std::max(cosine, kMinCos);
}

double maxChannel(const Vec3& v) { return std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)}); }
}  // namespace

std::vector<RayHint> reprojectHints(const SurfaceBuffer& prev, const RenderOptions& opt) {
  const int S = opt.samples, GW = opt.width * S, GH = opt.height * S;
  std::vector<RayHint> hints(size_t(GW) * size_t(GH));
  if (prev.empty() || prev.width <= 0 || prev.height <= 0) return hints;
  const int PW = prev.width, PH = prev.height;
  auto pidx = [PW](int x, int y) { return size_t(y) * size_t(PW) + size_t(x); };
  const Vec3 prevEye = prev.camera.eye;
  const double prevFootprint = prev.camera.footprint(PH);

  // 1. interior hits of the previous frame
  std::vector<uint8_t> interior(prev.hit.size(), 0);
  for (int y = 1; y + 1 < PH; ++y)
    for (int x = 1; x + 1 < PW; ++x) {
      const size_t i = pidx(x, y);
      if (!prev.hit[i]) continue;
      const double depth = glm::length(prev.point[i] - prevEye);
      const Vec3 dir = (prev.point[i] - prevEye) / std::max(depth, 1e-300);
      const double cosine = std::abs(glm::dot(prev.normal[i], dir));
      if (cosine < kMinCos) continue;
      const double tol = depthTolerance(depth, prevFootprint, cosine);
      bool ok = true;
      const size_t nb[4] = {pidx(x - 1, y), pidx(x + 1, y), pidx(x, y - 1), pidx(x, y + 1)};
      for (size_t j : nb)
        ok = ok && prev.hit[j] && glm::dot(prev.normal[i], prev.normal[j]) >= kCosNormal &&
             maxChannel(prev.color[j] - prev.color[i]) <= kColourSlack * cosine &&
             std::abs(glm::length(prev.point[j] - prevEye) - depth) <= tol;
      interior[i] = ok;
    }

  // 2. splat them into the current camera, nearest first
  const glm::dmat4 m = opt.camera.worldFromCamera();
  const Vec3 right(m[0]), up(m[1]), back(m[2]), eye(m[3]);
  const double th = std::tan(0.5 * opt.camera.fovDegrees * kPi / 180.0), aspect = double(opt.width) / double(opt.height);
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> depth(hints.size(), inf);
  std::vector<Vec3> normal(hints.size(), Vec3(0.0)), point(hints.size(), Vec3(0.0));
  std::vector<uint8_t> anyHit(hints.size(), 0);  // cells that a previous hit of any kind projects to
  for (size_t i = 0; i < interior.size(); ++i) {
    if (!prev.hit[i]) continue;
    const Vec3 v = prev.point[i] - eye;
    const double cz = -glm::dot(v, back);
    if (!(cz > 0)) continue;
    const double cx = glm::dot(v, right) / cz, cy = glm::dot(v, up) / cz;
    const double gx = (cx / (aspect * th) + 1.0) * 0.5 * GW, gy = (1.0 - cy / th) * 0.5 * GH;
    if (!(gx >= -1 && gx < GW + 1 && gy >= -1 && gy < GH + 1)) continue;
    const int x0 = int(std::floor(gx - 0.5)), y0 = int(std::floor(gy - 0.5));
    if (gx >= 0 && gx < GW && gy >= 0 && gy < GH) anyHit[size_t(int(gy)) * size_t(GW) + size_t(int(gx))] = 1;
    if (!interior[i]) continue;
    const double d = glm::length(v);
    for (int yy = y0; yy <= y0 + 1; ++yy)
      for (int xx = x0; xx <= x0 + 1; ++xx) {
        if (xx < 0 || yy < 0 || xx >= GW || yy >= GH) continue;
        const size_t c = size_t(yy) * size_t(GW) + size_t(xx);
        if (d < depth[c]) depth[c] = d, normal[c] = prev.normal[i], point[c] = prev.point[i];
      }
  }

  // 3. classify the rays
  const double footprint = opt.camera.footprint(GH);
  for (int y = 0; y < GH; ++y)
    for (int x = 0; x < GW; ++x) {
      const size_t ci = size_t(y) * size_t(GW) + size_t(x);
      RayHint& h = hints[ci];
      // a miss unless it qualifies below; a cell that a hit projects to is probably a hit, whose
      // miss certificate would only fail
      h.kind = anyHit[ci] ? RayHint::None : RayHint::Miss;
      if (depth[ci] == inf || x == 0 || y == 0 || x + 1 == GW || y + 1 == GH) continue;
      const size_t nb[4] = {ci - 1, ci + 1, ci - size_t(GW), ci + size_t(GW)};
      double dmin = depth[ci], dmax = depth[ci];
      bool covered = true;
      for (size_t j : nb) {
        covered = covered && depth[j] != inf;
        dmin = std::min(dmin, depth[j]);
        dmax = std::max(dmax, depth[j]);
      }
      if (!covered) continue;
      const double fx = (x + 0.5) / S, fy = (y + 0.5) / S;
      const double cx = (2.0 * fx / opt.width - 1.0) * aspect * th, cy = (1.0 - 2.0 * fy / opt.height) * th;
      const Vec3 dir = glm::normalize(right * cx + up * cy - back);
      const double dn = glm::dot(dir, normal[ci]), cosine = std::abs(dn);
      if (cosine < kMinCos) continue;
      bool smooth = dmax - dmin <= 2.0 * depthTolerance(dmin, footprint, cosine);
      for (size_t j : nb) smooth = smooth && glm::dot(normal[j], normal[ci]) >= kCosNormal;
      if (!smooth) continue;
      const double tPlane = glm::dot(point[ci] - eye, normal[ci]) / dn;  // the centre splat's tangent plane
      if (!(tPlane > 0) || !std::isfinite(tPlane)) continue;
      h.kind = RayHint::Start;
      h.t = std::min(tPlane, dmax);
      h.invCosine = 1.0 / cosine;
    }
  return hints;
}

}  // namespace sdfkit::render::detail
