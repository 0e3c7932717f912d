#include "render/camera_path.h"

#include <cmath>
#include <string>

#include "core/error.h"

namespace sdfkit::render {

namespace {
constexpr double kPi = 3.14159265358979323846;

Vec3 turnAboutY(const Vec3& p, const Vec3& centre, double c, double s) {
  const Vec3 q = p - centre;
  return centre + Vec3(c * q.x + s * q.z, q.y, -s * q.x + c * q.z);
}
}  // namespace

void checkOrbitDegrees(double degreesPerFrame) {
  if (!(std::abs(degreesPerFrame) <= 360.0)) throwOptionError("orbit", "expected degrees per frame in [-360, 360]");
}

std::vector<Camera> orbitCameras(const Camera& start, const Vec3& centre, double degreesPerFrame, int frames) {
  if (frames < 1) throwOptionError("frames", "expected a number of frames >= 1");
  checkOrbitDegrees(degreesPerFrame);
  std::vector<Camera> out;
  out.reserve(size_t(frames));
  for (int i = 0; i < frames; ++i) {
    const double a = double(i) * degreesPerFrame * kPi / 180.0, c = std::cos(a), s = std::sin(a);
    Camera k = start;
    k.eye = turnAboutY(start.eye, centre, c, s);
    k.target = turnAboutY(start.target, centre, c, s);
    out.push_back(k);
  }
  return out;
}

std::vector<Camera> interpolateCameras(const std::vector<Camera>& keys, int frames) {
  if (frames < 1) throwOptionError("frames", "expected a number of frames >= 1");
  if (keys.empty()) throwOptionError("path", "expected at least one camera");
  std::vector<Camera> out;
  out.reserve(size_t(frames));
  const size_t K = keys.size();
  for (int i = 0; i < frames; ++i) {
    const double u = frames == 1 || K == 1 ? 0.0 : double(i) * double(K - 1) / double(frames - 1);
    const size_t k = std::min(K - 1, size_t(std::floor(u)));
    const double f = u - double(k);
    Camera c = keys[k];
    if (k + 1 < K && f > 0) {
      const Camera& b = keys[k + 1];
      c.eye = c.eye + (b.eye - c.eye) * f;
      c.target = c.target + (b.target - c.target) * f;
      c.up = c.up + (b.up - c.up) * f;
      c.fovDegrees = c.fovDegrees + (b.fovDegrees - c.fovDegrees) * f;
    }
    try {
      c.validate();
    } catch (const Error& e) {
      throwOptionError("path", "frame " + std::to_string(i) + " (between cameras " + std::to_string(k) + " and " +
                                   std::to_string(std::min(K - 1, k + 1)) + "): " + e.what());
    }
    out.push_back(c);
  }
  return out;
}

}  // namespace sdfkit::render
