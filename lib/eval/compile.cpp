// Tree -> flat program. Registers are allocated as a stack: the value of the i-th
// operand of a combinator lives in register (depth + i), so the register count is the
// tree depth, not the node count. Nested transforms are folded into one affine map.
//
// Each node type has one lowering function, an overload on its parameter struct (sdf/node.h),
// chosen by std::visit in Compiler::emit:
//   - primitives: `Leaf lowerPrimitive(const sdf::Torus&)` (below): the op, its parameter block,
//     the bounds and the exactness (every primitive is 1-Lipschitz);
//   - combinators, transforms and modifiers: `Aabb Compiler::lower(const sdf::Twist&, ...)`, which
//     emits the children and the node's code, sets the Lipschitz constant and exactness and returns
//     the bounds.
// Both overload sets end in a deleted template, so a node struct without its own overload does not
// compile (not even through a shared base such as sdf::Chamfer).
#include <algorithm>
#include <atomic>
#include <limits>
#include <optional>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>
#include <glm/gtc/constants.hpp>
#include <glm/gtc/quaternion.hpp>

#include "core/error.h"
#include "eval/counter.h"
#include "eval/noise.h"
#include "eval/program.h"

namespace sdfkit::eval {

using sdf::Node;

namespace {

/// localFromParent affine map p_local = M p_parent + t, with a distance scale s
/// (distance_parent = s * distance_local).
struct Affine {
  Mat3 m{1.0};
  Vec3 t{0.0};
  double s = 1.0;
  bool identity() const { return m == Mat3(1.0) && t == Vec3(0.0) && s == 1.0; }
};

/// Bounds of the half-space n.p + offset <= 0: bounded on one side when it is axis-aligned.
Aabb halfSpaceBounds(const Vec3& normal, double offset) {
  Aabb box = Aabb::infinite();
  for (int axis = 0; axis < 3; ++axis) {
    if (std::abs(std::abs(normal[axis]) - 1.0) < 1e-12) {
      double c = -offset / normal[axis];
      if (normal[axis] > 0) box.max[axis] = c;
      else box.min[axis] = c;
    }
  }
  return box;
}

Aabb transformBox(const Aabb& box, const Mat3& parentFromLocal, const Vec3& offset) {
  if (!box.finite()) {
    if (box.empty()) return box;
    return Aabb::infinite();
  }
  Aabb out;
  for (int c = 0; c < 8; ++c) {
    Vec3 p((c & 1) ? box.max.x : box.min.x, (c & 2) ? box.max.y : box.min.y, (c & 4) ? box.max.z : box.min.z);
    out.extend(parentFromLocal * p + offset);
  }
  return out;
}

// ---- Primitives ----

enum class Exactness { Exact, Bound };

/// What a primitive lowers to: one instruction `op` reading the parameter block `params`, the
/// bounds of its interior and whether it is an exact distance. Primitives are all 1-Lipschitz.
/// No member has a default: every lowering names its op, bounds and exactness.
struct Leaf {
  Leaf(Op op, std::vector<double> params, const Aabb& box, Exactness exactness)
      : op(op), params(std::move(params)), box(box), exact(exactness == Exactness::Exact) {}
  Op op;
  std::vector<double> params;
  Aabb box;
  bool exact;
};

/// Every primitive struct has its own overload below; this one makes a missing one a compile error.
template <class T>
Leaf lowerPrimitive(const T&) = delete;

Leaf lowerPrimitive(const sdf::Sphere& p) {
  return {Op::Sphere, {p.radius}, {Vec3(-p.radius), Vec3(p.radius)}, Exactness::Exact};
}

Leaf lowerPrimitive(const sdf::Box& p) {
  const Vec3& h = p.halfExtents;
  return {Op::Box, {h.x, h.y, h.z}, {-h, h}, Exactness::Exact};
}

Leaf lowerPrimitive(const sdf::RoundBox& p) {
  return {Op::RoundBox, {p.halfExtents.x, p.halfExtents.y, p.halfExtents.z, p.radius}, {-p.halfExtents, p.halfExtents},
          Exactness::Exact};
}

Leaf lowerPrimitive(const sdf::Torus& p) {
  double r = p.majorRadius + p.minorRadius;
  return {Op::Torus, {p.majorRadius, p.minorRadius}, {Vec3(-r, -p.minorRadius, -r), Vec3(r, p.minorRadius, r)},
          Exactness::Exact};
}

Leaf lowerPrimitive(const sdf::Capsule& p) {
  return {Op::Capsule, {p.a.x, p.a.y, p.a.z, p.b.x, p.b.y, p.b.z, p.radius},
          {glm::min(p.a, p.b) - Vec3(p.radius), glm::max(p.a, p.b) + Vec3(p.radius)}, Exactness::Exact};
}

Leaf lowerPrimitive(const sdf::Cylinder& p) {
  return {Op::Cylinder, {p.radius, p.halfHeight},
          {Vec3(-p.radius, -p.halfHeight, -p.radius), Vec3(p.radius, p.halfHeight, p.radius)}, Exactness::Exact};
}

Leaf lowerPrimitive(const sdf::Plane& p) {
  const Vec3 normal = p.unitNormal();
  return {Op::Plane, {normal.x, normal.y, normal.z, p.offset}, halfSpaceBounds(normal, p.offset), Exactness::Exact};
}

/// |grad g| <= sqrt(3) k for both triply periodic surfaces (k = 2 pi / period), so
/// |g| / (sqrt(3) k) - t is 1-Lipschitz: a distance bound, not exact.
std::vector<double> triplyPeriodicParams(const sdf::TriplyPeriodic& p) {
  double k = 2.0 * glm::pi<double>() / p.period;
  return {k, 1.0 / (std::sqrt(3.0) * k), p.thickness};
}

Leaf lowerPrimitive(const sdf::Gyroid& p) {
  return {Op::Gyroid, triplyPeriodicParams(p), Aabb::infinite(), Exactness::Bound};
}

Leaf lowerPrimitive(const sdf::SchwarzP& p) {
  return {Op::SchwarzP, triplyPeriodicParams(p), Aabb::infinite(), Exactness::Bound};
}

Leaf lowerPrimitive(const sdf::BoxFrame& p) {
  return {Op::BoxFrame, {p.halfExtents.x, p.halfExtents.y, p.halfExtents.z, p.thickness},
          {-p.halfExtents, p.halfExtents}, Exactness::Exact};
}

Leaf lowerPrimitive(const sdf::CappedTorus& p) {
  double th = glm::radians(p.angleDegrees);
  double xr = p.majorRadius * std::sin(std::min(th, 0.5 * glm::pi<double>())) + p.minorRadius;
  return {Op::CappedTorus, {std::sin(th), std::cos(th), p.majorRadius, p.minorRadius},
          {Vec3(-xr, p.majorRadius * std::cos(th) - p.minorRadius, -p.minorRadius),
           Vec3(xr, p.majorRadius + p.minorRadius, p.minorRadius)},
          Exactness::Exact};
}

Leaf lowerPrimitive(const sdf::Link& p) {
  double r = p.majorRadius + p.minorRadius;
  return {Op::Link, {p.halfLength, p.majorRadius, p.minorRadius},
          {Vec3(-r, -p.halfLength - r, -p.minorRadius), Vec3(r, p.halfLength + r, p.minorRadius)}, Exactness::Exact};
}

Leaf lowerPrimitive(const sdf::InfiniteCylinder& p) {
  const double inf = std::numeric_limits<double>::infinity();
  return {Op::InfiniteCylinder, {p.radius}, {Vec3(-p.radius, -inf, -p.radius), Vec3(p.radius, inf, p.radius)},
          Exactness::Exact};
}

Leaf lowerPrimitive(const sdf::RoundedCylinder& p) {
  return {Op::RoundedCylinder, {p.radius, p.rounding, p.halfHeight},
          {Vec3(-p.radius, -p.halfHeight, -p.radius), Vec3(p.radius, p.halfHeight, p.radius)}, Exactness::Exact};
}

Leaf lowerPrimitive(const sdf::Cone& p) {
  double r = std::max(p.radius1, p.radius2);
  return {Op::Cone, {p.halfHeight, p.radius1, p.radius2}, {Vec3(-r, -p.halfHeight, -r), Vec3(r, p.halfHeight, r)},
          Exactness::Exact};
}

Leaf lowerPrimitive(const sdf::RoundCone& p) {
  double bb = (p.radius1 - p.radius2) / p.height, aa = std::sqrt(1.0 - bb * bb);
  double r = std::max(p.radius1, p.radius2);
  return {Op::RoundCone, {p.radius1, p.radius2, p.height, bb, aa},
          {Vec3(-r, -p.radius1, -r), Vec3(r, p.height + p.radius2, r)}, Exactness::Exact};
}

Leaf lowerPrimitive(const sdf::HexPrism& p) {
  double xr = p.radius * 2.0 / std::sqrt(3.0);
  return {Op::HexPrism, {p.radius, p.halfHeight}, {Vec3(-xr, -p.radius, -p.halfHeight), Vec3(xr, p.radius, p.halfHeight)},
          Exactness::Exact};
}

Leaf lowerPrimitive(const sdf::TriPrism& p) {
  double xr = p.radius * std::sqrt(3.0) / 2.0;
  return {Op::TriPrism, {p.radius, p.halfHeight},
          {Vec3(-xr, -0.5 * p.radius, -p.halfHeight), Vec3(xr, p.radius, p.halfHeight)}, Exactness::Bound};
}

Leaf lowerPrimitive(const sdf::Pyramid& p) {
  return {Op::Pyramid, {p.height}, {Vec3(-0.5, 0.0, -0.5), Vec3(0.5, p.height, 0.5)}, Exactness::Exact};
}

Leaf lowerPrimitive(const sdf::Octahedron& p) {
  return {Op::Octahedron, {p.radius}, {Vec3(-p.radius), Vec3(p.radius)}, Exactness::Exact};
}

Leaf lowerPrimitive(const sdf::Rhombus& p) {
  return {Op::Rhombus, {p.la, p.lb, p.halfHeight, p.rounding},
          {Vec3(-p.la - p.rounding, -p.halfHeight, -p.lb - p.rounding),
           Vec3(p.la + p.rounding, p.halfHeight, p.lb + p.rounding)},
          Exactness::Exact};
}

Leaf lowerPrimitive(const sdf::Ellipsoid& p) {
  const Vec3& radii = p.radii;
  return {Op::Ellipsoid, {radii.x, radii.y, radii.z, std::min({radii.x, radii.y, radii.z})}, {-radii, radii},
          Exactness::Bound};
}

Leaf lowerPrimitive(const sdf::Mandelbulb& p) {
  // Orbits starting outside |p| = 2 grow monotonically, so the interior lies in that ball.
  return {Op::Mandelbulb, {p.power, double(p.iterations), p.bailout}, {Vec3(-2.0), Vec3(2.0)}, Exactness::Bound};
}

Leaf lowerPrimitive(const sdf::Menger& p) {
  return {Op::Menger, {double(p.iterations), p.halfSize}, {Vec3(-p.halfSize), Vec3(p.halfSize)},
          p.iterations == 0 ? Exactness::Exact : Exactness::Bound};
}

// 2D leaves: bounded in x and y, unbounded in z (extrude and revolve bound them).

Leaf lowerPrimitive(const sdf::Circle& p) {
  const double inf = std::numeric_limits<double>::infinity();
  return {Op::Circle, {p.radius}, {Vec3(-p.radius, -p.radius, -inf), Vec3(p.radius, p.radius, inf)},
          Exactness::Exact};
}

Leaf lowerPrimitive(const sdf::Rect& p) {
  const double inf = std::numeric_limits<double>::infinity();
  const glm::dvec2& h = p.halfExtents;
  return {Op::Rect, {h.x, h.y}, {Vec3(-h.x, -h.y, -inf), Vec3(h.x, h.y, inf)}, Exactness::Exact};
}

/// Parameters: the vertex count, then x, y of each vertex.
Leaf lowerPrimitive(const sdf::Polygon& p) {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> params{double(p.vertices.size())};
  Vec3 lo(inf, inf, -inf), hi(-inf, -inf, inf);
  for (const auto& v : p.vertices) {
    params.push_back(v.x);
    params.push_back(v.y);
    lo.x = std::min(lo.x, v.x); lo.y = std::min(lo.y, v.y);
    hi.x = std::max(hi.x, v.x); hi.y = std::max(hi.y, v.y);
  }
  return {Op::Polygon, std::move(params), {lo, hi}, Exactness::Exact};
}

template <class T>
constexpr bool kIsLeaf = T::kKind == sdf::NodeKind::Primitive || T::kKind == sdf::NodeKind::Primitive2D;

// ---- Rigid and uniform-scale transforms: folded into one affine map ----

/// One transform node as an affine step: child = childFromParent(parent) and
/// parent = parentFromChild * child + offset.
struct AffineStep {
  Affine childFromParent;
  Mat3 parentFromChild{1.0};
  Vec3 offset{0.0};
  bool nonUniform = false;  ///< a per-axis scale: f(p / s) min(s) is a bound (L unchanged)
};

AffineStep affineStep(const sdf::Translate& p) {
  AffineStep step;
  step.childFromParent.t = -p.offset;
  step.offset = p.offset;
  return step;
}

AffineStep affineStep(const sdf::Rotate& p) {
  AffineStep step;
  Mat3 r = glm::mat3_cast(p.rotation());
  step.childFromParent.m = glm::transpose(r);
  step.parentFromChild = r;
  return step;
}

AffineStep affineStep(const sdf::Scale& p) {
  // non-uniform: f(p / s) min(s) (the notes' correction keeps it a bound, L unchanged)
  AffineStep step;
  const Vec3 s3 = p.factors();
  for (int c = 0; c < 3; ++c) {
    step.childFromParent.m[c][c] = 1.0 / s3[c];
    step.parentFromChild[c][c] = s3[c];
  }
  step.childFromParent.s = std::min({s3.x, s3.y, s3.z});
  step.nonUniform = !(s3.x == s3.y && s3.y == s3.z);
  return step;
}

template <class T>
constexpr bool kFoldable = std::is_same_v<T, sdf::Translate> || std::is_same_v<T, sdf::Rotate> ||
                           std::is_same_v<T, sdf::Scale>;

/// The affine step of a translate, rotate or scale node; nothing for other nodes.
std::optional<AffineStep> foldableStep(const Node& n) {
  return std::visit(
      [](const auto& p) -> std::optional<AffineStep> {
        if constexpr (kFoldable<std::decay_t<decltype(p)>>) return affineStep(p);
        else return std::nullopt;
      },
      n.params);
}

// ---- Combinators ----

/// How a combinator's bounds follow from its children's.
enum class BoxRule { Unite, UniteGrown, Intersect, First };  // First: difference, the first child's
/// The Lipschitz constant of a fold step: min, max, smooth and exponential blends take convex
/// combinations of the operands' gradients (L = max); the chamfer term (a + b -/+ r) / sqrt(2) has
/// slope (La + Lb) / sqrt(2).
enum class Slope { Max, Chamfer };

/// The lowering of a combinator: the binary op folded over the children, its parameter (blend
/// radius or chamfer size; none for min, max, subtract and xor) and how bounds and slope combine.
/// No member has a default.
struct Blend {
  Blend(Op op, BoxRule rule, std::optional<double> k, double grow, Slope slope)
      : op(op), rule(rule), k(k), grow(grow), slope(slope) {}
  Op op;
  BoxRule rule;
  std::optional<double> k;
  /// Unions that lower the field (smooth, chamfer) grow the interior by at most `grow` where the
  /// children are at least their box distance: children that are only bounds are floored by it.
  double grow;
  Slope slope;
};

Blend plainBlend(Op op, BoxRule rule) { return {op, rule, std::nullopt, 0.0, Slope::Max}; }
bool exponential(const sdf::SmoothBlend& p) { return p.blend == sdf::BlendKind::Exponential; }

}  // namespace

class Compiler {
 public:
  explicit Compiler(Program& prog) : prog_(prog) {}

  /// Emits code leaving the node's value in value register `vreg`, reading points from
  /// point register `preg`. Returns the node's bounds in the parent frame.
  Aabb emit(const Node& n, int preg, int vreg, int material) {
    prog_.nodeCount_++;
    if (n.material >= 0) material = n.material;
    prog_.valueRegs_ = std::max(prog_.valueRegs_, vreg + 1);
    prog_.pointRegs_ = std::max(prog_.pointRegs_, preg + 1);
    if (prog_.valueRegs_ > 65000 || prog_.pointRegs_ > 65000)
      throw Error(ErrorKind::InvalidInput, n.jsonPath + ": the SDF tree is too deep");
    const Slot at{preg, vreg, material};
    return std::visit(
        [&](const auto& p) -> Aabb {
          using T = std::decay_t<decltype(p)>;
          if constexpr (std::is_same_v<T, sdf::Custom>) return emitCustom(p, n, at);
          else if constexpr (std::is_same_v<T, sdf::MeshFile> || std::is_same_v<T, sdf::GridFile>)
            return emitFile(p.resolved, n, at);
          else if constexpr (kIsLeaf<T>) return emitLeaf(lowerPrimitive(p), at);
          else return lower(p, n, at);
        },
        n.params);
  }

 private:
  Program& prog_;

 public:
  double L_ = 1.0;   ///< Lipschitz constant of the node emitted last (in its parent's frame)
  bool E_ = true;    ///< whether the node emitted last is an exact signed distance

 private:
  /// Where a node's code reads its points and leaves its value, and the material it inherits.
  struct Slot {
    int preg;
    int vreg;
    int material;
  };

  uint16_t u16(int r) const { return static_cast<uint16_t>(r); }

  int pointReg(int r) {
    prog_.pointRegs_ = std::max(prog_.pointRegs_, r + 1);
    if (prog_.pointRegs_ > 65000) throw Error(ErrorKind::InvalidInput, "the SDF tree is too deep");
    return r;
  }

  uint32_t pushParams(const double* values, size_t count) {
    uint32_t at = static_cast<uint32_t>(prog_.params_->size());
    prog_.params_->insert(prog_.params_->end(), values, values + count);
    return at;
  }
  uint32_t pushParams(std::initializer_list<double> values) { return pushParams(values.begin(), values.size()); }

  void pushValueOp(Op op, int vreg, int preg, std::initializer_list<double> params) {
    Instr in{op, u16(vreg), u16(preg), 0};
    in.param = pushParams(params);
    prog_.code_.push_back(in);
  }

  void pushPointOp(Op op, int dst, int src, std::initializer_list<double> params) {
    Instr in{op, u16(dst), u16(src), 0};
    in.param = pushParams(params);
    prog_.code_.push_back(in);
  }

  /// value = max(value, distance to `box`) when the last node is only a bound: afterwards the value
  /// is at least the distance to the box, so interiors grown by blends stay inside grown boxes.
  void floorToBox(const Aabb& box, int preg, int vreg) {
    if (E_ || box.empty() || !box.finite()) return;
    Vec3 c = box.center(), h = 0.5 * box.size();
    pushValueOp(Op::BoxFloor, vreg, preg, {c.x, c.y, c.z, h.x, h.y, h.z});
    L_ = std::max(L_, 1.0);
  }

  [[noreturn]] void fail(const Node& n, const std::string& what) const {
    throw Error(ErrorKind::InvalidInput, (n.jsonPath.empty() ? std::string("/") : n.jsonPath) + ": " + what);
  }

  static double radiusAround(const Aabb& b, int u, int v) {
    double r = 0;
    for (int c = 0; c < 4; ++c) {
      double x = (c & 1) ? b.max[u] : b.min[u], y = (c & 2) ? b.max[v] : b.min[v];
      r = std::max(r, std::sqrt(x * x + y * y));
    }
    return r;
  }

  Aabb childBounds(const Node& child, int material) {
    Program scratch;
    Compiler c(scratch);
    return c.emit(child, 0, 0, material);
  }

  Aabb emitLeaf(const Leaf& leaf, const Slot& at) {
    L_ = 1.0;
    E_ = leaf.exact;
    Instr in{leaf.op, u16(at.vreg), u16(at.preg), 0};
    in.material = at.material;
    in.param = pushParams(leaf.params.data(), leaf.params.size());
    prog_.code_.push_back(in);
    return leaf.box;
  }

  /// A custom node: its function joins the program's table (once per function), the instruction
  /// names it by index; its box and Lipschitz constant are the ones declared.
  Aabb emitCustom(const sdf::Custom& c, const Node& n, const Slot& at) {
    if (!c.impl) fail(n, "custom function \"" + c.function + "\" has no implementation");
    auto& table = *prog_.customs_;
    size_t index = std::find(table.begin(), table.end(), c.impl) - table.begin();
    if (index == table.size()) table.push_back(c.impl);
    Aabb box = emitLeaf(Leaf(Op::Custom, {double(index)}, Aabb{c.min, c.max}, Exactness::Bound), at);
    L_ = c.lipschitz;
    return box;
  }

  /// A mesh or grid node: the field its file resolver made, evaluated as a custom function.
  Aabb emitFile(const std::shared_ptr<const sdf::FileField>& field, const Node& n, const Slot& at) {
    if (!field || !field->function) fail(n, std::string(sdf::typeName(n.type())) + " node without its file's field");
    auto& table = *prog_.customs_;
    size_t index = std::find(table.begin(), table.end(), field->function) - table.begin();
    if (index == table.size()) table.push_back(field->function);
    Aabb box = emitLeaf(Leaf(Op::Custom, {double(index)}, field->boundsLS, field->exact ? Exactness::Exact : Exactness::Bound), at);
    L_ = field->lipschitz;
    return box;
  }

  // ---- Lowerings of the nodes with children: one overload per node struct ----

  /// Every non-primitive struct has its own overload below; this one makes a missing one a compile error.
  template <class T>
  Aabb lower(const T&, const Node&, const Slot&) = delete;

  // combinators: a binary op folded over the children
  Aabb lower(const sdf::Union&, const Node& n, const Slot& at) { return fold(n, at, plainBlend(Op::Min, BoxRule::Unite)); }
  Aabb lower(const sdf::Intersection&, const Node& n, const Slot& at) {
    return fold(n, at, plainBlend(Op::Max, BoxRule::Intersect));
  }
  Aabb lower(const sdf::Difference&, const Node& n, const Slot& at) {
    return fold(n, at, plainBlend(Op::Subtract, BoxRule::First));
  }
  Aabb lower(const sdf::Xor&, const Node& n, const Slot& at) { return fold(n, at, plainBlend(Op::Xor, BoxRule::Unite)); }
  Aabb lower(const sdf::SmoothUnion& p, const Node& n, const Slot& at) {
    const bool expo = exponential(p);
    return fold(n, at, {expo ? Op::ExpMin : Op::SmoothMin, BoxRule::UniteGrown, p.k, expo ? p.k : 0.25 * p.k, Slope::Max});
  }
  Aabb lower(const sdf::SmoothIntersection& p, const Node& n, const Slot& at) {
    return fold(n, at, {exponential(p) ? Op::ExpMax : Op::SmoothMax, BoxRule::Intersect, p.k, 0.0, Slope::Max});
  }
  Aabb lower(const sdf::SmoothDifference& p, const Node& n, const Slot& at) {
    return fold(n, at, {exponential(p) ? Op::ExpSubtract : Op::SmoothSubtract, BoxRule::First, p.k, 0.0, Slope::Max});
  }
  Aabb lower(const sdf::ChamferUnion& p, const Node& n, const Slot& at) {
    return fold(n, at, {Op::ChamferMin, BoxRule::UniteGrown, p.radius, p.radius, Slope::Chamfer});
  }
  Aabb lower(const sdf::ChamferIntersection& p, const Node& n, const Slot& at) {
    return fold(n, at, {Op::ChamferMax, BoxRule::Intersect, p.radius, 0.0, Slope::Chamfer});
  }
  Aabb lower(const sdf::ChamferDifference& p, const Node& n, const Slot& at) {
    return fold(n, at, {Op::ChamferSubtract, BoxRule::First, p.radius, 0.0, Slope::Chamfer});
  }

  // rigid and uniform-scale transforms: a chain of them is one affine map
  Aabb lower(const sdf::Translate&, const Node& n, const Slot& at) { return foldTransforms(n, at); }
  Aabb lower(const sdf::Rotate&, const Node& n, const Slot& at) { return foldTransforms(n, at); }
  Aabb lower(const sdf::Scale&, const Node& n, const Slot& at) { return foldTransforms(n, at); }

  // modifiers (one child)
  Aabb lower(const sdf::Mirror& p, const Node& n, const Slot& at);
  Aabb lower(const sdf::Repeat& p, const Node& n, const Slot& at);
  Aabb lower(const sdf::PolarRepeat& p, const Node& n, const Slot& at);
  Aabb lower(const sdf::Elongate& p, const Node& n, const Slot& at);
  Aabb lower(const sdf::Twist& p, const Node& n, const Slot& at) { return deform(n, at, true, p.k); }
  Aabb lower(const sdf::Bend& p, const Node& n, const Slot& at) { return deform(n, at, false, p.k); }
  Aabb lower(const sdf::Round& p, const Node& n, const Slot& at) { return offsetBy(n, at, Op::Offset, p.radius); }
  Aabb lower(const sdf::Onion& p, const Node& n, const Slot& at) { return offsetBy(n, at, Op::Onion, p.thickness); }
  Aabb lower(const sdf::Extrude& p, const Node& n, const Slot& at);
  Aabb lower(const sdf::Revolve& p, const Node& n, const Slot& at);
  Aabb lower(const sdf::Displace& p, const Node& n, const Slot& at);
  Aabb lower(const sdf::Warp& p, const Node& n, const Slot& at);

  // shared by several node types
  Aabb fold(const Node& n, const Slot& at, const Blend& blend);
  Aabb foldTransforms(const Node& n, const Slot& at);
  Aabb repeatMirrored(const sdf::Repeat& rep, const Vec3& lim, unsigned active, const Node& n, const Slot& at, int dst);
  Aabb repeatPlain(const sdf::Repeat& rep, const Vec3& lim, unsigned active, const Node& n, const Slot& at, int dst);
  Aabb deform(const Node& n, const Slot& at, bool twist, double k);
  Aabb offsetBy(const Node& n, const Slot& at, Op op, double r);
};

Aabb Compiler::fold(const Node& n, const Slot& at, const Blend& blend) {
  const int preg = at.preg, vreg = at.vreg;
  const double grow = blend.grow;
  Aabb box = emit(n.children[0], preg, vreg, at.material);
  if (grow > 0) floorToBox(box, preg, vreg);
  double L = L_;
  bool exact = E_ && n.children.size() == 1;
  for (size_t i = 1; i < n.children.size(); ++i) {
    Aabb cb = emit(n.children[i], preg, vreg + 1, at.material);
    if (grow > 0) floorToBox(cb, preg, vreg + 1);
    L = blend.slope == Slope::Chamfer ? std::max({L, L_, (L + L_) / std::sqrt(2.0)}) : std::max(L, L_);
    Instr in{blend.op, u16(vreg), u16(vreg), u16(vreg + 1)};
    if (blend.k) in.param = pushParams({*blend.k});
    prog_.code_.push_back(in);
    switch (blend.rule) {
      case BoxRule::Unite: box = Aabb::unite(box, cb); break;
      case BoxRule::UniteGrown: box = Aabb::unite(box, cb).expanded(grow); break;
      case BoxRule::Intersect: box = Aabb::intersect(box, cb); break;
      case BoxRule::First: break;  // difference: subset of the first child
    }
  }
  L_ = L;
  E_ = exact;
  return box;
}

Aabb Compiler::foldTransforms(const Node& n, const Slot& at) {
  Affine local;  // childFromParent
  Mat3 parentFromChild(1.0);
  Vec3 parentOffset(0.0);  // parent = parentFromChild * child + parentOffset
  int material = at.material;
  const Node* cur = &n;
  bool nonUniform = false;
  while (std::optional<AffineStep> step = foldableStep(*cur)) {
    if (cur != &n) prog_.nodeCount_++;
    if (cur->material >= 0) material = cur->material;
    // compose: child = step.m * (local.m * parent + local.t) + step.t
    const Affine& s = step->childFromParent;
    local.m = s.m * local.m;
    local.t = s.m * local.t + s.t;
    local.s = local.s * s.s;
    parentOffset = parentFromChild * step->offset + parentOffset;
    parentFromChild = parentFromChild * step->parentFromChild;
    if (step->nonUniform) nonUniform = true;
    cur = &cur->children[0];
  }
  int dst = at.preg + 1;
  prog_.pointRegs_ = std::max(prog_.pointRegs_, dst + 1);
  const Mat3& m = local.m;  // glm is column-major: m[col][row]
  Instr in{m == Mat3(1.0) ? Op::Translate : Op::Affine, u16(dst), u16(at.preg), 0};
  in.param = pushParams({m[0][0], m[1][0], m[2][0], m[0][1], m[1][1], m[2][1], m[0][2], m[1][2], m[2][2],
                         local.t.x, local.t.y, local.t.z});
  prog_.code_.push_back(in);
  // `cur` is emitted as a fresh node (it is not a foldable transform).
  Aabb cb = emit(*cur, dst, at.vreg, material);
  if (nonUniform) E_ = false;
  if (local.s != 1.0) {
    Instr sc{Op::Scale, u16(at.vreg), u16(at.vreg), 0};
    sc.param = pushParams({local.s});
    prog_.code_.push_back(sc);
  }
  return transformBox(cb, parentFromChild, parentOffset);
}

Aabb Compiler::lower(const sdf::Mirror& p, const Node& n, const Slot& at) {
  const unsigned mirrorAxes = p.axes;
  int dst = at.preg + 1;
  prog_.pointRegs_ = std::max(prog_.pointRegs_, dst + 1);
  pushPointOp(Op::Mirror, dst, at.preg, {static_cast<double>(mirrorAxes)});
  Aabb cb = emit(n.children[0], dst, at.vreg, at.material);
  for (int axis = 0; axis < 3; ++axis)
    if ((mirrorAxes & (1u << axis)) && !(cb.min[axis] >= 0.0)) E_ = false;
  if (cb.empty()) return cb;
  Aabb out = cb;
  for (int axis = 0; axis < 3; ++axis) {
    if (!(mirrorAxes & (1u << axis))) continue;
    if (cb.max[axis] < 0.0) return Aabb{};  // child entirely on the discarded side
    out.min[axis] = -cb.max[axis];
    out.max[axis] = cb.max[axis];
  }
  return out;
}

Aabb Compiler::lower(const sdf::Repeat& p, const Node& n, const Slot& at) {
  int dst = pointReg(at.preg + 1);
  Vec3 lim = p.limit ? Vec3(*p.limit) : Vec3(-1.0);  // < 0: unlimited
  unsigned active = 0;
  for (int a = 0; a < 3; ++a)
    if (lim[a] != 0.0) active |= 1u << a;
  return p.mirrored ? repeatMirrored(p, lim, active, n, at, dst) : repeatPlain(p, lim, active, n, at, dst);
}

Aabb Compiler::repeatMirrored(const sdf::Repeat& rep, const Vec3& lim, unsigned active, const Node& n, const Slot& at,
                              int dst) {
  const double inf = std::numeric_limits<double>::infinity();
  pushPointOp(Op::RepeatCell, dst, at.preg, {rep.spacing.x, rep.spacing.y, rep.spacing.z, lim.x, lim.y, lim.z, 0.0, 1.0});
  Aabb cb = emit(n.children[0], dst, at.vreg, at.material);
  // mirrored cells fold space by reflections: always continuous, L unchanged; exact when the child
  // lies inside its cell (the nearest copy is then the one of the point's own cell)
  bool fits = !cb.empty() && cb.finite();
  for (int a = 0; a < 3 && fits; ++a)
    if ((active & (1u << a)) && (cb.min[a] < -0.5 * rep.spacing[a] || cb.max[a] > 0.5 * rep.spacing[a])) fits = false;
  E_ = E_ && fits;
  if (cb.empty()) return cb;
  Aabb out = cb;
  for (int a = 0; a < 3; ++a) {
    if (!(active & (1u << a))) continue;
    if (lim[a] < 0) { out.min[a] = -inf; out.max[a] = inf; continue; }
    double e = std::max(std::abs(cb.min[a]), std::abs(cb.max[a]));
    if (lim[a] >= 1) { out.min[a] = -e - lim[a] * rep.spacing[a]; out.max[a] = e + lim[a] * rep.spacing[a]; }
  }
  return out;
}

// Plain repetition: the child of the point's cell and of the nearer neighbour on every
// repeated axis (2^k copies), each floored by the distance to its box, then clamped at half
// the smallest spacing (a lower bound of the distance to every other copy). The floor makes
// the field continuous where the neighbour switches sides, so L = max(L_child, 1).
Aabb Compiler::repeatPlain(const sdf::Repeat& rep, const Vec3& lim, unsigned active, const Node& n, const Slot& at,
                           int dst) {
  const double inf = std::numeric_limits<double>::infinity();
  const int preg = at.preg, vreg = at.vreg;
  double clampAt = inf;
  for (int a = 0; a < 3; ++a)
    if (active & (1u << a)) clampAt = std::min(clampAt, 0.5 * rep.spacing[a]);
  Aabb cb;
  double Lc = 1.0;
  unsigned nbits = 0;
  for (unsigned bits = 0; bits < 8; ++bits) {
    if (bits & ~active) continue;
    int v = nbits == 0 ? vreg : vreg + 1;
    prog_.valueRegs_ = std::max(prog_.valueRegs_, v + 1);
    pushPointOp(Op::RepeatCell, dst, preg,
                {rep.spacing.x, rep.spacing.y, rep.spacing.z, lim.x, lim.y, lim.z, double(bits), 0.0});
    size_t countBefore = prog_.nodeCount_;
    cb = emit(n.children[0], dst, v, at.material);
    if (nbits > 0) prog_.nodeCount_ = countBefore;  // the copies are one node
    Lc = L_;
    if (cb.empty() || !cb.finite()) fail(n, "repeat needs a bounded child (its bounds must fit in one cell)");
    for (int a = 0; a < 3; ++a)
      if ((active & (1u << a)) && (cb.min[a] < -0.5 * rep.spacing[a] - 1e-9 || cb.max[a] > 0.5 * rep.spacing[a] + 1e-9))
        fail(n, std::string("the child's bounds [") + std::to_string(cb.min[a]) + ", " + std::to_string(cb.max[a]) +
                    "] exceed the repetition cell [-spacing/2, spacing/2] on axis " + "xyz"[a] +
                    "; increase \"spacing\" (or use \"mirrored\": true)");
    Vec3 c = cb.center(), h = 0.5 * cb.size();
    pushValueOp(Op::BoxFloor, v, dst, {c.x, c.y, c.z, h.x, h.y, h.z});
    if (nbits > 0) prog_.code_.push_back(Instr{Op::Min, u16(vreg), u16(vreg), u16(vreg + 1)});
    ++nbits;
  }
  if (std::isfinite(clampAt)) pushValueOp(Op::ClampAbove, vreg, preg, {clampAt});
  L_ = std::max(Lc, 1.0);
  E_ = false;
  Aabb out = cb;
  for (int a = 0; a < 3; ++a) {
    if (!(active & (1u << a))) continue;
    if (lim[a] < 0) { out.min[a] = -inf; out.max[a] = inf; }
    else { out.min[a] -= lim[a] * rep.spacing[a]; out.max[a] += lim[a] * rep.spacing[a]; }
  }
  return out;
}

Aabb Compiler::lower(const sdf::PolarRepeat& p, const Node& n, const Slot& at) {
  int dst = pointReg(at.preg + 1);
  pushPointOp(Op::PolarFold, dst, at.preg, {2.0 * glm::pi<double>() / p.count});
  Aabb cb = emit(n.children[0], dst, at.vreg, at.material);
  E_ = false;  // exact only when the child lies in the wedge; reported as a bound
  if (cb.empty() || !cb.finite()) return cb.empty() ? cb : Aabb::infinite();
  double R = radiusAround(cb, 0, 2);
  return {Vec3(-R, cb.min.y, -R), Vec3(R, cb.max.y, R)};
}

Aabb Compiler::lower(const sdf::Elongate& p, const Node& n, const Slot& at) {
  int dst = pointReg(at.preg + 1);
  const Vec3& h = p.elongation;
  pushPointOp(Op::Elongate, dst, at.preg, {h.x, h.y, h.z});
  Aabb cb = emit(n.children[0], dst, at.vreg, at.material);
  E_ = false;  // exact outside for an exact child; inside the stretched core it is a bound
  if (cb.empty()) return cb;
  return {cb.min - h, cb.max + h};
}

/// Twist (about y) or bend (about z) at k radians per unit, clamped to the cylinder of radius R
/// around the child's bounds.
Aabb Compiler::deform(const Node& n, const Slot& at, bool twist, double k) {
  const Node& child = n.children[0];
  // The child's bounds are needed first (for the clamp radius): compile it into a scratch
  // program to learn them, then emit for real.
  Aabb cb = childBounds(child, at.material);
  if (cb.empty()) { emit(child, at.preg, at.vreg, at.material); return cb; }
  if (!cb.finite()) fail(n, std::string(twist ? "twist" : "bend") + " needs a bounded child");
  double R = twist ? radiusAround(cb, 0, 2) : radiusAround(cb, 0, 1);
  double kr = std::abs(k) * R;
  // Largest singular value of the map's Jacobian within radius R (docs/scene-format.md).
  double sigma = twist ? 0.5 * kr + std::sqrt(1.0 + 0.25 * kr * kr) : std::sqrt(2.0 + 2.0 * kr + kr * kr);
  if (k == 0.0) sigma = 1.0;
  int dst = pointReg(at.preg + 1);
  pushPointOp(twist ? Op::Twist : Op::Bend, dst, at.preg, {k, R});
  emit(child, dst, at.vreg, at.material);
  double Lc = L_;
  pushValueOp(Op::ClampCylinder, at.vreg, at.preg, {R, twist ? 1.0 : 0.0});
  L_ = std::max(sigma * Lc, 1.0);
  E_ = false;
  if (twist) return {Vec3(-R, cb.min.y, -R), Vec3(R, cb.max.y, R)};
  return {Vec3(-R, -R, cb.min.z), Vec3(R, R, cb.max.z)};
}

/// Round (f - r) or onion (|f| - r): the child floored by its box when it is only a bound.
Aabb Compiler::offsetBy(const Node& n, const Slot& at, Op op, double r) {
  Aabb cb = emit(n.children[0], at.preg, at.vreg, at.material);
  floorToBox(cb, at.preg, at.vreg);
  pushValueOp(op, at.vreg, at.preg, {r});
  E_ = false;
  return cb.empty() ? cb : cb.expanded(r);
}

Aabb Compiler::lower(const sdf::Extrude& p, const Node& n, const Slot& at) {
  Aabb cb = emit(n.children[0], at.preg, at.vreg, at.material);
  pushValueOp(Op::Extrude, at.vreg, at.preg, {p.halfHeight});
  L_ = std::max(L_, 1.0);
  if (cb.empty()) return cb;
  return {Vec3(cb.min.x, cb.min.y, -p.halfHeight), Vec3(cb.max.x, cb.max.y, p.halfHeight)};
}

Aabb Compiler::lower(const sdf::Revolve& p, const Node& n, const Slot& at) {
  int dst = pointReg(at.preg + 1);
  pushPointOp(Op::Revolve, dst, at.preg, {p.offset});
  Aabb cb = emit(n.children[0], dst, at.vreg, at.material);
  if (!(cb.min.x >= -p.offset)) E_ = false;  // the shape crosses the axis: a bound
  if (cb.empty()) return cb;
  if (!std::isfinite(cb.max.x) || !std::isfinite(cb.min.y) || !std::isfinite(cb.max.y)) return Aabb::infinite();
  double R = std::max(0.0, p.offset + cb.max.x);
  return {Vec3(-R, cb.min.y, -R), Vec3(R, cb.max.y, R)};
}

Aabb Compiler::lower(const sdf::Displace& d, const Node& n, const Slot& at) {
  Aabb cb = emit(n.children[0], at.preg, at.vreg, at.material);
  floorToBox(cb, at.preg, at.vreg);
  double grow, slope;
  if (d.kind == sdf::Displacement::Sine) {
    // |grad sin(wx) sin(wy) sin(wz)| <= w
    pushValueOp(Op::DisplaceSine, at.vreg, at.preg, {d.amplitude, d.frequency});
    grow = d.amplitude;
    slope = d.amplitude * d.frequency;
  } else {
    pushValueOp(Op::DisplaceNoise, at.vreg, at.preg,
                {d.amplitude, d.frequency, double(d.octaves), d.lacunarity, d.gain, double(d.seed)});
    grow = d.amplitude * noise::kNoiseMax * noise::fbmAmplitude(d.octaves, d.gain);
    slope = d.amplitude * d.frequency * noise::kNoiseLipschitz * noise::fbmSlope(d.octaves, d.lacunarity, d.gain);
  }
  L_ += slope;
  E_ = false;
  return cb.empty() ? cb : cb.expanded(grow);
}

Aabb Compiler::lower(const sdf::Warp& w, const Node& n, const Slot& at) {
  int dst = pointReg(at.preg + 1);
  pushPointOp(Op::Warp, dst, at.preg, {w.amplitude, w.frequency, double(w.octaves), w.lacunarity, w.gain, double(w.seed)});
  Aabb cb = emit(n.children[0], dst, at.vreg, at.material);
  // |J| <= 1 + A w sqrt(3) L_fbm (three components, each with gradient <= w L_fbm)
  double mapL = 1.0 + w.amplitude * w.frequency * std::sqrt(3.0) * noise::kNoiseLipschitz *
                          noise::fbmSlope(w.octaves, w.lacunarity, w.gain);
  L_ *= mapL;
  E_ = false;
  double grow = w.amplitude * noise::kNoiseMax * noise::fbmAmplitude(w.octaves, w.gain);
  return cb.empty() ? cb : cb.expanded(grow);
}

Program compile(const sdf::Node& root) {
  Program prog;
  prog.counter_ = std::make_shared<Counter>();
  Compiler c(prog);
  prog.bounds_ = c.emit(root, 0, 0, 0);
  prog.lipschitz_ = c.L_;
  prog.exact_ = c.E_;
  return prog;
}

Program compile(const sdf::Scene& scene) {
  Program prog;
  try {
    prog = compile(scene.root);
  } catch (const Error& e) {
    throw e.inFile(scene.sourceName);  // "/sdf: twist needs a bounded child" names the scene file
  }
  prog.materials_ = scene.materials;
  if (prog.materials_.empty()) prog.materials_.push_back(Material{"default"});
  return prog;
}

}  // namespace sdfkit::eval
