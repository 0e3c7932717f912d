#include "render/camera.h"

#include <cmath>
#include <cstdlib>
#include <sstream>
#include <vector>

#include "core/error.h"

namespace sdfkit::render {

namespace {
constexpr double kPi = 3.14159265358979323846;
const char* kCameraSyntax = "expected eye=x,y,z:target=x,y,z:up=x,y,z:fov=degrees (any of the four keys, ':'-separated)";

[[noreturn]] void fail(const std::string& what) {
  throwOptionError("camera", what);
}

bool parseNumber(const std::string& s, double* out) {
  if (s.empty()) return false;
  char* end = nullptr;
  *out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && std::isfinite(*out);
}
}  // namespace

void Camera::validate() const {
  if (!(fovDegrees > 0.0 && fovDegrees < 180.0)) fail("fov: expected degrees in (0, 180), got " + std::to_string(fovDegrees));
  Vec3 f = target - eye;
  if (!(glm::length(f) > 0.0)) fail("eye and target are the same point; the camera needs a view direction");
  if (!(glm::length(up) > 0.0)) fail("up: expected a non-zero vector");
  if (glm::length(glm::cross(glm::normalize(f), glm::normalize(up))) < 1e-9)
    fail("up is parallel to the view direction (target - eye); give another up vector");
}

glm::dmat4 Camera::worldFromCamera() const {
  validate();
  Vec3 fwd = glm::normalize(target - eye);
  Vec3 right = glm::normalize(glm::cross(fwd, up));
  Vec3 u = glm::cross(right, fwd);
  glm::dmat4 m(1.0);
  m[0] = glm::dvec4(right, 0.0);
  m[1] = glm::dvec4(u, 0.0);
  m[2] = glm::dvec4(-fwd, 0.0);
  m[3] = glm::dvec4(eye, 1.0);
  return m;
}

double Camera::footprint(int height) const {
  return 2.0 * std::tan(0.5 * fovDegrees * kPi / 180.0) / double(height);
}

Ray Camera::ray(double px, double py, int width, int height) const {
  glm::dmat4 m = worldFromCamera();
  double th = std::tan(0.5 * fovDegrees * kPi / 180.0);
  double aspect = double(width) / double(height);
  double x = (2.0 * px / width - 1.0) * aspect * th;
  double y = (1.0 - 2.0 * py / height) * th;
  Vec3 dc = glm::normalize(Vec3(x, y, -1.0));
  Ray r;
  r.origin = eye;
  r.direction = glm::normalize(Vec3(m * glm::dvec4(dc, 0.0)));
  r.footprint = footprint(height);
  return r;
}

Camera frameBounds(const Aabb& box, double aspect, double fovDegrees) {
  Camera c;
  c.fovDegrees = fovDegrees;
  if (box.empty() || !box.finite()) return c;
  Vec3 centre = box.center();
  double radius = std::max(1e-6, 0.5 * glm::length(box.size()));
  double half = 0.5 * fovDegrees * kPi / 180.0;
  double halfH = std::atan(std::tan(half) * std::min(1.0, aspect));  // the narrower half angle
  double dist = radius / std::sin(halfH) * 1.02;
  Vec3 dir = glm::normalize(Vec3(1.0, 0.75, 1.35));
  c.eye = centre + dir * dist;
  c.target = centre;
  c.up = Vec3(0.0, 1.0, 0.0);
  return c;
}

Camera parseCamera(const std::string& spec, const Camera& base) {
  Camera c = base;
  if (spec.empty()) fail(std::string(kCameraSyntax) + ", got an empty string");
  std::stringstream ss(spec);
  std::string item;
  while (std::getline(ss, item, ':')) {
    size_t eq = item.find('=');
    if (eq == std::string::npos)
      fail(std::string(kCameraSyntax) + "; '" + item + "' has no '='");
    std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    if (key == "fov") {
      double d;
      if (!parseNumber(value, &d)) fail("fov: expected a number of degrees, got '" + value + "'");
      c.fovDegrees = d;
      continue;
    }
    Vec3* target = key == "eye" ? &c.eye : key == "target" ? &c.target : key == "up" ? &c.up : nullptr;
    if (!target) fail("unknown key '" + key + "'; " + kCameraSyntax);
    std::vector<double> xs;
    std::stringstream vs(value);
    std::string num;
    while (std::getline(vs, num, ',')) {
      double d;
      if (!parseNumber(num, &d)) fail(key + ": expected three numbers x,y,z, got '" + value + "'");
      xs.push_back(d);
    }
    if (xs.size() != 3 || value.back() == ',') fail(key + ": expected three numbers x,y,z, got '" + value + "'");
    *target = Vec3(xs[0], xs[1], xs[2]);
  }
  c.validate();
  return c;
}

}  // namespace sdfkit::render
