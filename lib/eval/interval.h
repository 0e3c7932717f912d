#pragma once
// Local bounds of a compiled SDF over a ray segment or a box, by one walk over
// Program::code()/params() (Galin et al. 2020, "Segment Tracing Using Local Lipschitz
// Bounds": per-primitive and per-operator bounds, combined bottom-up).
//
// For every value register the walk keeps an interval [lo, hi] that contains the node's
// value everywhere on the segment (or box) and a bound `lipschitz` on the node's rate of
// change there: for a segment a -> b, |d f(a + t u) / dt| <= lipschitz with u the unit
// direction of the segment (a directional bound, much smaller than 1 for rays grazing a
// surface); for a box, |f(x) - f(y)| <= lipschitz |x - y| inside the box.
//  - primitives: distance-to-a-core-set bounds (the core of a sphere is its centre, of a
//    capsule its segment, of a torus its circle, ...): |grad f . u| <= max|(p - c).u| / |p - c|
//    over segment points p and core points c, exact for spheres;
//  - min / max / difference keep only the child that can be the result (interval pruning);
//  - smooth blends: grad = h grad a + (1 - h) grad b, and h is constant 0 or 1 when the
//    children's intervals are k apart.
// Every bound is clamped by the program's global Lipschitz bound, and a program holding an
// op that this walker does not know returns the global bound with an infinite interval
// (safe when new ops are added to the evaluator).
//
// Not thread-safe: one LocalBounds per thread (it holds scratch registers).
#include <memory>
#include <vector>

#include "core/math.h"
#include "eval/program.h"

namespace sdfkit::eval {

struct LocalBound {
  double lo = -std::numeric_limits<double>::infinity();  ///< f >= lo on the segment / box
  double hi = std::numeric_limits<double>::infinity();   ///< f <= hi on the segment / box
  double lipschitz = 1.0;  ///< segment: bound on |df/dt| along it; box: Lipschitz bound in it
};

class LocalBounds {
 public:
  explicit LocalBounds(const Program& program);
  ~LocalBounds();
  LocalBounds(LocalBounds&&) noexcept;
  LocalBounds& operator=(LocalBounds&&) = delete;

  /// Bounds over the world-space segment a -> b (a == b is allowed: a point).
  LocalBound segment(const Vec3& a, const Vec3& b);
  /// Bounds over a finite world-space box.
  LocalBound box(const Aabb& boxWS);

  /// Intervals of the two operands of every instruction over a box (NaN-free; infinite when
  /// unknown), as seen just before the instruction runs. Used to prune programs per region.
  struct OperandIntervals {
    double aLo = -1e300, aHi = 1e300, bLo = -1e300, bHi = 1e300;
  };
  std::vector<OperandIntervals> boxOperands(const Aabb& boxWS);

  /// False when the program holds an op the walker does not know (every answer is then
  /// the global Lipschitz bound with an infinite interval).
  bool complete() const;
  /// Number of segment() and box() queries made through this object.
  uint64_t queries() const { return queries_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  uint64_t queries_ = 0;
};

}  // namespace sdfkit::eval
