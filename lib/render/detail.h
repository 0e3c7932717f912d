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
  uint64_t reusedRays = 0, certifiedMisses = 0, reuseQueries = 0;
  uint64_t coneEvaluations = 0;  ///< cone pre-pass evaluations (also counted in traceEvaluations)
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
  /// Before anything else sees the tile's primary rays: may move each ray's tMin forward over a
  /// part certified to hold no hit (the SDF tracers' cone pre-pass; tMin > tMax: certified clear).
  /// Runs on the same rays with and without temporal reuse, so a ray that reuse leaves alone is
  /// marched exactly as in a render without it. Default: nothing.
  virtual void prepass(std::vector<Ray>& /*rays*/, Counters& /*c*/) {}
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
  /// Temporal reuse: true when the part [t0, t1] of the ray provably holds no hit of this tracer
  /// (SDF tracers: f / L >= the hit threshold everywhere on it; level sets: no sign change of the
  /// trilinear field). Counts its queries in c.reuseQueries. Default: nothing is certified.
  /// *advance receives a distance the march may skip beyond t1 as well (the radius of an empty
  /// ball about the point at t1; 0 when the tracer cannot use one).
  virtual bool certifyClear(const Ray& /*ray*/, double /*t0*/, double /*t1*/, Counters& /*c*/, double* advance) {
    *advance = 0.0;
    return false;
  }
  /// The distance from the surface, in world units, below which certifyClear cannot succeed at
  /// distance t along the ray (the hit threshold; a level set's voxel margin).
  virtual double clearance(const Ray& /*ray*/, double /*t*/) const { return 0.0; }
};

/// A distance bound at n points (the tracer's field).
using FieldFn = std::function<void(const double* x, const double* y, const double* z, size_t n, double* d)>;

/// Cone pre-pass (lib/render/cones.cpp): start[i] >= rays[i].tMin such that no point of ray i in
/// [tMin, start[i]] is within the hit threshold of MarchOptions (f / L >= epsilon * footprint * t and
/// >= minEpsilon), certified by cones over groups of the rays; start[i] > tMax when the whole ray
/// is clear. Deterministic: depends only on the rays, their order and the field.
void coneStarts(const std::vector<Ray>& rays, const MarchOptions& mo, double invL, const FieldFn& field,
                std::vector<double>& start, uint64_t* evaluations);

/// Temporal reuse, per ray of the sample grid: what the previous frame suggests.
struct RayHint {
  enum Kind : uint8_t { None, Start, Miss } kind = None;
  double t = 0.0;          ///< Start: the reprojected surface's distance along the ray (its tangent plane)
  double invCosine = 1.0;  ///< Start: 1 / |n . d| of the reprojected surface
};

/// Reprojects the previous frame's surfaces into the camera of `options` (forward splatting of
/// interior hits, nearest wins) and classifies every ray of the sample grid.
std::vector<RayHint> reprojectHints(const SurfaceBuffer& previous, const RenderOptions& options);

struct DriverSetup {
  Aabb clipBounds;      ///< rays are clipped to these (infinite: no clip)
  Aabb sceneBounds;     ///< finite box of the model: floor height, shading scales
  double maxDistance = 1e4;
  bool clipRays = true;  ///< clip primary rays to clipBounds before trace()
  const FrameReuse* reuse = nullptr;  ///< temporal reuse (null: none)
};

RenderResult renderTiles(const RenderOptions& options, const DriverSetup& setup,
                         const std::function<std::unique_ptr<TileTracer>()>& makeTracer);

}  // namespace sdfkit::render::detail
