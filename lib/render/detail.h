#pragma once
// Internal to lib/render: the tile driver shared by the SDF and level-set renderers.
// A tracer supplies, per tile, a TileTracer (its own workspace or OpenVDB accessors);
// the driver generates rays, asks for primary hits and surface attributes, then shades
// (lighting, soft shadows and AO through the tracer's field) and writes the pixels.
#include <functional>
#include <memory>
#include <vector>

#include "render/tracer.h"

namespace sdfkit::render::detail {

/// Per-tile counters, summed over tiles in tile order.
struct Counters {
  uint64_t steps = 0, maxSteps = 0, hits = 0, traceEvaluations = 0, shadingEvaluations = 0, lipschitzQueries = 0;
};

struct Primary {
  bool hit = false;
  double t = 0.0;
  int steps = 0;
  bool atEntry = false;  ///< hit at the clipped entry point: the normal is the bounds face's
};

struct Surface {
  Vec3 normal{0.0, 1.0, 0.0};
  Vec3 baseColor{0.8};
  double metallic = 0.0;
  double roughness = 0.5;
};

class TileTracer {
 public:
  virtual ~TileTracer() = default;
  /// Primary hits of the rays (rays are already clipped to the scene bounds for the SDF
  /// tracers; tMin > tMax marks a ray that missed the bounds).
  virtual void trace(const std::vector<Ray>& rays, std::vector<Primary>& out, Counters& c) = 0;
  /// Normals and materials at hit points p (world), i-th for the i-th hit.
  virtual void surface(const std::vector<Vec3>& points, const std::vector<Vec3>& dirs,
                       const std::vector<Primary>& hits, std::vector<Surface>& out, Counters& c) = 0;
  /// The field for shadows and AO: a distance bound at n points. Values whose magnitude
  /// reaches farValue() only say "at least this far" (narrow-band background).
  virtual void field(const double* x, const double* y, const double* z, size_t n, double* d) = 0;
  virtual double farValue() const { return std::numeric_limits<double>::infinity(); }
  /// Smallest offset of shadow-ray origins from the surface (a voxel for level sets,
  /// whose trilinear field is only accurate to about that).
  virtual double surfaceOffset() const { return 0.0; }
  /// 1 / Lipschitz bound of the field.
  virtual double invLipschitz() const { return 1.0; }
};

struct DriverSetup {
  Aabb clipBounds;      ///< rays are clipped to these (infinite: no clip)
  Aabb sceneBounds;     ///< finite box of the model: floor height, shading scales
  double maxDistance = 1e4;
  bool clipRays = true;  ///< clip primary rays to clipBounds before trace()
};

RenderResult renderTiles(const RenderOptions& options, const DriverSetup& setup,
                         const std::function<std::unique_ptr<TileTracer>()>& makeTracer);

}  // namespace sdfkit::render::detail
