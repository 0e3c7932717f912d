#pragma once
// Ray marching of SDF programs and ray tracing of level sets (docs/rendering.md).
//
// Tracers:
//  - sphere:   Hart 1996. Step = f / L (L the program's Lipschitz bound); a ray is clipped
//              to the scene bounds first and hits when f / L < epsilon * footprint * t.
//  - enhanced: Keinert et al. 2014 over-relaxation: step = w f / L, w from the slope of the
//              last two distances, capped per ray by an omega that grows while the unbounding
//              spheres keep overlapping and shrinks after a rollback (Balint and Valasek 2018);
//              when two consecutive spheres do not overlap the step is taken back to a plain
//              sphere-tracing step; a relaxed step past the end of the ray is checked there.
//  - segment:  Galin et al. 2020: step = min(s, f / lambda) with lambda the local
//              directional Lipschitz bound of the tree over the candidate segment [t, t + s]
//              (eval::LocalBounds); the next candidate is s = kappa * step.
//  - vdb:      OpenVDB's LevelSetRayIntersector on a level set (hierarchical DDA over the
//              tree, then linear root finding in the narrow band).
// Images are rendered in tiles in parallel (TBB); the result does not depend on the
// number of threads: every tile is computed the same way and statistics are summed per
// tile, then over tiles in tile order.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/math.h"
#include "eval/interval.h"
#include "eval/program.h"
#include "grid/level_set.h"
#include "render/camera.h"
#include "render/image.h"

namespace sdfkit::render {

enum class TracerKind { Sphere, Enhanced, Segment, Vdb };

const char* tracerName(TracerKind kind);
/// Parses "sphere" | "enhanced" | "segment" | "vdb"; throws Error(InvalidInput) naming them.
TracerKind parseTracer(const std::string& name);

/// Ray-marching parameters shared by the SDF tracers.
struct MarchOptions {
  int maxSteps = 256;       ///< a ray that has not hit after this many steps is a miss
  double epsilon = 0.25;    ///< hit threshold in pixel widths: f / L < epsilon * footprint * t
  double minEpsilon = 1e-7; ///< absolute floor of the hit threshold (world units)
  double omega = 1.6;       ///< enhanced: starting cap of the per-ray adaptive over-relaxation, in [1, 2)
  double kappa = 2.0;       ///< segment: growth of the candidate segment after each step
  /// Cone pre-pass of the image tracers (docs/rendering.md): the rays of each tile start where
  /// cones over groups of them proved the way clear. Unset: on for the enhanced tracer only (the
  /// sphere and segment tracers stay the published algorithms unless asked). Single-ray
  /// functions (traceSphere, ...) never use it.
  std::optional<bool> cones;
};

/// Whether the image tracers run the cone pre-pass for this tracer and these options.
bool usesCones(TracerKind kind, const MarchOptions& options);

/// The result of marching one ray.
struct RayHit {
  bool hit = false;
  double t = 0.0;            ///< distance along the ray of the hit (or where it stopped)
  int steps = 0;             ///< marching iterations (one SDF evaluation each)
  bool atEntry = false;      ///< hit at the clipped entry point (the ray started inside the solid)
};

/// Single-ray tracers (tests, tools). `ray.tMin`/`tMax` bound the march; clip them to the
/// scene bounds first (clipRay). Each step evaluates the program once through `ws`.
RayHit traceSphere(const eval::Program& program, const Ray& ray, const MarchOptions& options, eval::Workspace& ws);
RayHit traceEnhanced(const eval::Program& program, const Ray& ray, const MarchOptions& options, eval::Workspace& ws);
RayHit traceSegment(const eval::Program& program, const Ray& ray, const MarchOptions& options, eval::Workspace& ws,
                    eval::LocalBounds& bounds);
/// Intersects the ray with the level set's zero surface (OpenVDB LevelSetRayIntersector).
RayHit traceLevelSet(const grid::LevelSet& levelSet, const Ray& ray);

/// Clips [ray.tMin, ray.tMax] to the box; false when the ray misses it.
bool clipRay(Ray& ray, const Aabb& box);

struct RenderOptions {
  int width = 640;
  int height = 360;
  Camera camera;
  TracerKind tracer = TracerKind::Sphere;
  MarchOptions march;
  int samples = 1;           ///< supersampling: samples x samples rays per pixel
  bool shadows = false;      ///< Quilez soft shadows from the key light
  bool ao = false;           ///< five-tap ambient occlusion
  bool transparent = false;  ///< alpha 0 where the ray missed (and no floor)
  bool floor = true;         ///< a shadow-catching floor under the model (opaque images only)
  int tileSize = 16;         ///< tile edge in pixels (parallel work unit)
  bool pruneRegions = true;  ///< evaluate long programs pruned per region of the bounds (same images)
};

struct TraceStats {
  uint64_t rays = 0;                ///< primary rays (pixels x samples^2)
  uint64_t hits = 0;                ///< primary rays that hit the model
  uint64_t steps = 0;               ///< marching steps of all primary rays
  uint64_t maxSteps = 0;            ///< most steps of one ray
  uint64_t traceEvaluations = 0;    ///< SDF evaluations of the primary tracer (vdb: trilinear samples)
  uint64_t shadingEvaluations = 0;  ///< normals, materials, shadows, AO (field evaluations)
  uint64_t lipschitzQueries = 0;    ///< segment tracer: local-bound queries
  double regionInstructions = 0.0;  ///< region pruning: mean instructions of the regions' programs (0: off)
  uint64_t reusedRays = 0;          ///< temporal reuse: rays started at the reprojected depth (certified)
  uint64_t certifiedMisses = 0;     ///< temporal reuse: rays certified to miss (no evaluation)
  uint64_t reuseQueries = 0;        ///< temporal reuse: local-bound queries of the certificates
  uint64_t coneEvaluations = 0;     ///< cone pre-pass: evaluations on cone axes (part of traceEvaluations)
  double seconds = 0.0;
  double meanSteps() const { return rays ? double(steps) / double(rays) : 0.0; }
  uint64_t sdfEvaluations() const { return traceEvaluations + shadingEvaluations; }
  double mraysPerSecond() const { return seconds > 0 ? double(rays) / seconds * 1e-6 : 0.0; }
};

struct RenderResult {
  Image image;
  std::vector<float> steps;  ///< per-pixel primary-ray steps (mean over the pixel's samples)
  TraceStats stats;
};

/// What the renderer knows about the scene besides its field.
struct SceneFrame {
  Aabb bounds;          ///< rays are clipped to these bounds (may be infinite: then maxDistance)
  double maxDistance = 1e4;
};

/// What a frame leaves for the next one (temporal reuse): per primary ray, on the sample grid
/// of (width * samples) x (height * samples) rays, row-major from the top row.
struct SurfaceBuffer {
  Camera camera;
  int width = 0, height = 0;   ///< the sample grid
  std::vector<uint8_t> hit;    ///< 1 where the ray hit the model
  std::vector<Vec3> point;     ///< world hit point (where hit)
  std::vector<Vec3> normal;    ///< shading normal (where hit)
  std::vector<Vec3> color;     ///< the ray's shaded colour, sRGB in [0, 255] (where hit)
  bool empty() const { return hit.empty(); }
};

/// Temporal reuse (docs/rendering.md, "Sequences"): every ray of the frame whose pixel neighbourhood
/// reprojects from `previous` onto one smooth surface (3 x 3 reprojected hits, depth and normal
/// deltas within bounds, not grazing) starts its march just before the reprojected depth, once
/// eval::LocalBounds has certified that the skipped part of the ray holds no surface (no point of
/// it within the hit threshold; for vdb, no sign change of the trilinear field); rays that
/// reproject onto nothing are certified misses when the bounds prove their whole segment clear.
/// Every other ray is marched from the start, so a skipped surface is impossible whatever the
/// reprojection says: the certificate, not the heuristic, carries the guarantee.
struct FrameReuse {
  const SurfaceBuffer* previous = nullptr;  ///< the previous frame (null or empty: march every ray)
  SurfaceBuffer* keep = nullptr;            ///< filled with this frame's surfaces (null: not kept)
  /// The program whose local bounds certify skipped segments (the level-set renderer's scene
  /// program; the SDF renderer uses its own). Without it, nothing is reused.
  const eval::Program* certifier = nullptr;
  double voxelSize = 0.0;                   ///< level sets: the grid's voxel (certificate margin)
};

/// Renders an SDF program with the sphere, enhanced or segment tracer.
RenderResult renderProgram(const eval::Program& program, const SceneFrame& frame, const RenderOptions& options);
/// The same, reusing the previous frame (FrameReuse) and/or keeping this one's surfaces.
RenderResult renderProgram(const eval::Program& program, const SceneFrame& frame, const RenderOptions& options,
                           const FrameReuse& reuse);

/// Renders a level set with OpenVDB's ray intersector. Colours come from `materials` when
/// given (the scene the level set was sampled from), else the default material.
/// `frame.bounds` places the floor and scales shadows and AO (the level set's own active
/// bounds are used when it is empty).
RenderResult renderLevelSet(const grid::LevelSet& levelSet, const SceneFrame& frame, const RenderOptions& options,
                            const eval::Program* materials = nullptr);
/// The same with temporal reuse: `reuse.certifier` (the program the level set was sampled from,
/// unclamped values, voxel size `reuse.voxelSize`) certifies the skipped segments.
RenderResult renderLevelSet(const grid::LevelSet& levelSet, const SceneFrame& frame, const RenderOptions& options,
                            const eval::Program* materials, const FrameReuse& reuse);

/// The background colour (linear RGB) seen along a world direction.
Vec3 skyColor(const Vec3& direction);

/// Unit normal of the program at p: analytic (forward-mode derivative of the flat program)
/// when every op is known and the gradient is defined, else tetrahedral finite differences
/// with step h.
Vec3 programNormal(const eval::Program& program, const Vec3& p, double h, eval::Workspace& ws);

}  // namespace sdfkit::render
