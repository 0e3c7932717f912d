#pragma once
// Pinhole camera: eye, target, up and a vertical field of view. Camera space is
// right-handed, x right, y up, looking down -z; worldFromCamera() maps it to world space.
#include <string>

#include "core/math.h"
#include "sdf/scene.h"

namespace sdfkit::render {

struct Ray {
  Vec3 origin{0.0};
  Vec3 direction{0.0, 0.0, -1.0};  ///< unit length
  double tMin = 0.0;
  double tMax = std::numeric_limits<double>::infinity();
  /// Width of one pixel at unit distance along the ray (the cone's footprint growth):
  /// hit thresholds are `epsilon * footprint * t`.
  double footprint = 0.0;
};

struct Camera {
  Vec3 eye{0.0, 0.0, 5.0};
  Vec3 target{0.0};
  Vec3 up{0.0, 1.0, 0.0};
  double fovDegrees = 45.0;  ///< vertical field of view

  static Camera fromScene(const sdf::Camera& c) { return Camera{c.eye, c.target, c.up, c.fovDegrees}; }

  /// Columns: right, true up, backward (camera +z), eye. Throws Error(InvalidInput) when
  /// eye == target or up is parallel to the view direction.
  glm::dmat4 worldFromCamera() const;

  /// The primary ray through image point (px, py) in pixels, origin at the top-left corner
  /// of the image (pixel centres at +0.5).
  Ray ray(double px, double py, int width, int height) const;

  /// Pixel width at unit distance for an image of the given height.
  double footprint(int height) const;

  /// Checks the camera; throws Error(InvalidInput) naming what is wrong.
  void validate() const;
};

/// A camera looking at the box from a three-quarter view above it, far enough for the
/// box's bounding sphere to fit in the view at the given aspect ratio (width / height).
Camera frameBounds(const Aabb& box, double aspect, double fovDegrees = 40.0);

/// Parses "eye=x,y,z:target=x,y,z:up=x,y,z:fov=deg" (any subset of the four keys, in any
/// order) over `base`. Throws Error(InvalidInput) about option "camera" ("camera: ...") naming what was
/// expected.
Camera parseCamera(const std::string& spec, const Camera& base);

}  // namespace sdfkit::render
