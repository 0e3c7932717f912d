#pragma once
// Collision and physics queries on a compiled SDF (docs/queries.md): closest surface points,
// ray casts, sphere sweeps (time of impact of a moving sphere) and shape casts (first contact of
// a second SDF in rigid motion: a linear translation and a rotation about its origin).
//
// Every query relies only on what the program states about itself: its values, its analytic
// gradients, its global Lipschitz bound L (|f(a) - f(b)| <= L |a - b|, so the surface is at
// least |f(p)| / L away from p) and its conservative bounds; marches use the local, directional
// bounds of eval::LocalBounds (eval/interval.h) to take longer steps where they prove more.
//
// Guarantees (per query, docs/queries.md):
//  - ray casts, sweeps and shape casts never report a hit later than the true first contact:
//    every step is covered by a Lipschitz or interval bound, so nothing before the reported
//    time touches the surface; they report Status::Miss only when the whole segment is proven
//    clear that way, and Status::Unknown when the step budget ran out first;
//  - closest points: `lowerBound` (|f(p)| / L, or |f(p)| / lambda with lambda a local Lipschitz
//    bound around p after a search) is proven; `point` is on the surface (|f| <= the
//    tolerance) and `distance` is |p - point|, an upper bound of the true distance;
//    `certified` says the two agree within the tolerance (then `point` is a closest point).
//
// Coordinates are world space (WS). Thread safety: the functions are reentrant; each batch call
// runs its queries in parallel (TBB) with per-task workspaces, and every result depends only on
// its own query, so the output does not depend on the thread count.
#include <cstdint>
#include <limits>
#include <vector>

#include "core/math.h"
#include "eval/program.h"

namespace sdfkit::query {

enum class Status : uint8_t {
  Hit,      ///< a contact, reported no later than the true first contact
  Miss,     ///< the segment (path) is proven clear of the surface
  Unknown,  ///< the step (or cell) budget ran out before either was proven
};
const char* statusName(Status status);

// ---------------------------------------------------------------------------------------------
// Closest points

struct ClosestOptions {
  /// A point q counts as on the surface when |f(q)| <= tolerance (world units, for L = 1).
  double tolerance = 1e-10;
  /// Newton projection steps along the gradient per start point.
  int maxIterations = 64;
  /// Directions (a Fibonacci sphere) of the local search, used when projection does not certify.
  int searchDirections = 96;
};

struct ClosestResult {
  Vec3 point{0.0};     ///< a surface point (|f| <= tolerance)
  double distance = 0; ///< |p - point|, negative inside (f(p) < 0)
  /// No surface point is nearer (proven): |f(p)| / L, and after a search at least
  /// min(|distance|, |f(p)| / lambda), lambda the local Lipschitz bound of eval::LocalBounds over
  /// the cube of half size |distance| around p.
  double lowerBound = 0;
  Vec3 normal{0.0};    ///< unit gradient at `point`
  int32_t material = 0;
  bool certified = false;  ///< |distance| <= lowerBound + tolerance-scaled slack: a closest point
  bool searched = false;   ///< the local search ran (projection alone did not certify)
  bool found = true;       ///< false when no surface point was found (the field has no zero nearby)
};

std::vector<ClosestResult> closestPoints(const eval::Program& program, const std::vector<Vec3>& pointsWS,
                                         const ClosestOptions& options = {});

// ---------------------------------------------------------------------------------------------
// Ray casts and sphere sweeps (one marcher: a ray is a sweep of radius 0)

struct QueryRay {
  Vec3 origin{0.0};
  Vec3 direction{0.0, 0.0, 1.0};  ///< any length > 0 (normalised internally)
  double maxDistance = std::numeric_limits<double>::infinity();  ///< along the unit direction
};

struct MarchOptions {
  /// Contact when f / L <= radius + tolerance (world units).
  double tolerance = 1e-10;
  int maxSteps = 100000;
  /// After a few plain steps, use the directional local Lipschitz bounds and intervals of
  /// eval::LocalBounds (segment tracing): fewer steps on grazing rays, but each costs a walk over
  /// the program; off (the default, faster on the example scenes, docs/benchmarks.md): plain
  /// sphere tracing with the global bound. The guarantees are the same.
  bool localBounds = false;
};

struct RayHit {
  Status status = Status::Miss;
  double distance = 0;  ///< along the unit direction (Hit; Unknown: the proven-clear length)
  Vec3 point{0.0};
  Vec3 normal{0.0};     ///< unit gradient at the hit point
  int32_t material = 0;
  int steps = 0;
  bool inside = false;  ///< the origin is on or inside the surface (distance 0)
};

std::vector<RayHit> raycast(const eval::Program& program, const std::vector<QueryRay>& rays,
                            const MarchOptions& options = {});

struct SphereSweep {
  double radius = 0.0;
  Vec3 from{0.0}, to{0.0};  ///< the centre moves linearly from `from` (time 0) to `to` (time 1)
};

struct SweepHit {
  Status status = Status::Miss;
  double time = 0;     ///< in [0, 1] (Hit; Unknown: the proven-clear time)
  Vec3 centre{0.0};    ///< the sphere's centre at `time`
  Vec3 contact{0.0};   ///< the nearest surface point estimate: centre - (f / L) normal
  Vec3 normal{0.0};    ///< unit gradient at the centre
  int32_t material = 0;
  int steps = 0;
  bool initiallyOverlapping = false;  ///< the sphere touches or overlaps at time 0
};

std::vector<SweepHit> sweepSpheres(const eval::Program& program, const std::vector<SphereSweep>& sweeps,
                                   const MarchOptions& options = {});

// ---------------------------------------------------------------------------------------------
// Shape casts: a second SDF (`moving`, given in its own frame, with finite bounds) placed by a
// rigid motion: a rotation about its own origin growing linearly from none (time 0) to `degrees`
// about `axis` (time 1), then a translation moving linearly from `from` to `to`. A point y of
// the moving frame is at from + t (to - from) + R(t) y at time t.

struct ShapeCastPath {
  Vec3 from{0.0}, to{0.0};
  Vec3 axis{0.0, 1.0, 0.0};  ///< rotation axis (any length > 0 when degrees != 0)
  double degrees = 0.0;      ///< rotation at time 1, right-handed about `axis` (as the rotate node)
};

struct ShapeCastOptions {
  /// Stop when the proven lower bound of the contact time is within this of a contact found.
  double timeTolerance = 1e-5;
  /// Distance tolerance of the per-cell sweeps and of contact (world units).
  double tolerance = 1e-10;
  /// Cells of the moving shape's surface examined at most (then Status::Unknown, or Hit with a gap).
  size_t maxCells = 2000000;
};

struct ShapeCastHit {
  Status status = Status::Miss;
  double time = 0;       ///< proven lower bound of the first contact time (Hit; Unknown)
  double timeUpper = 1;  ///< a time at which a point of the moving shape touches (within tolerance)
  Vec3 contact{0.0};     ///< that point, in world space
  Vec3 normal{0.0};      ///< unit gradient of the static scene there
  int32_t material = 0;  ///< the static scene's material there
  size_t cells = 0;      ///< cells of the moving shape examined
};

/// Throws Error(InvalidInput) when `moving` has infinite or empty bounds.
std::vector<ShapeCastHit> shapeCast(const eval::Program& scene, const eval::Program& moving,
                                    const std::vector<ShapeCastPath>& paths, const ShapeCastOptions& options = {});

}  // namespace sdfkit::query
