// Tree -> flat program. Registers are allocated as a stack: the value of the i-th
// operand of a combinator lives in register (depth + i), so the register count is the
// tree depth, not the node count. Nested transforms are folded into one affine map.
#include <algorithm>
#include <atomic>
#include <limits>
#include <string>
#include <glm/gtc/constants.hpp>
#include <glm/gtc/quaternion.hpp>

#include "core/error.h"
#include "eval/counter.h"
#include "eval/noise.h"
#include "eval/program.h"

namespace sdfkit::eval {

using sdf::Node;
using sdf::NodeType;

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

    if (sdf::isPrimitive(n.type())) return emitPrimitive(n, preg, vreg, material);

    if (sdf::isCombinator(n.type())) {
      Op op = Op::Min;
      double k = 0.0;  // blend radius or chamfer size
      bool expo = false;
      if (const sdf::SmoothBlend* s = n.tryAs<sdf::SmoothBlend>()) {
        k = s->k;
        expo = s->blend == sdf::BlendKind::Exponential;
      }
      if (const sdf::Chamfer* c = n.tryAs<sdf::Chamfer>()) k = c->radius;
      enum class BoxRule { Unite, UniteGrown, Intersect, First } rule = BoxRule::Unite;  // difference: the first child's
      switch (n.type()) {
        case NodeType::Union: op = Op::Min; break;
        case NodeType::Intersection: op = Op::Max; rule = BoxRule::Intersect; break;
        case NodeType::Difference: op = Op::Subtract; rule = BoxRule::First; break;
        case NodeType::Xor: op = Op::Xor; break;
        case NodeType::SmoothUnion: op = expo ? Op::ExpMin : Op::SmoothMin; rule = BoxRule::UniteGrown; break;
        case NodeType::SmoothIntersection: op = expo ? Op::ExpMax : Op::SmoothMax; rule = BoxRule::Intersect; break;
        case NodeType::SmoothDifference: op = expo ? Op::ExpSubtract : Op::SmoothSubtract; rule = BoxRule::First; break;
        case NodeType::ChamferUnion: op = Op::ChamferMin; rule = BoxRule::UniteGrown; break;
        case NodeType::ChamferIntersection: op = Op::ChamferMax; rule = BoxRule::Intersect; break;
        case NodeType::ChamferDifference: op = Op::ChamferSubtract; rule = BoxRule::First; break;
        case NodeType::Sphere: case NodeType::Box: case NodeType::RoundBox: case NodeType::Torus:
        case NodeType::Capsule: case NodeType::Cylinder: case NodeType::Plane: case NodeType::Gyroid:
        case NodeType::SchwarzP: case NodeType::BoxFrame: case NodeType::CappedTorus: case NodeType::Link:
        case NodeType::InfiniteCylinder: case NodeType::RoundedCylinder: case NodeType::Cone:
        case NodeType::RoundCone: case NodeType::HexPrism: case NodeType::TriPrism: case NodeType::Pyramid:
        case NodeType::Octahedron: case NodeType::Rhombus: case NodeType::Ellipsoid:
        case NodeType::Mandelbulb: case NodeType::Menger: case NodeType::Circle: case NodeType::Rect:
        case NodeType::Polygon: case NodeType::Translate: case NodeType::Rotate: case NodeType::Scale:
        case NodeType::Mirror: case NodeType::Repeat: case NodeType::PolarRepeat: case NodeType::Elongate:
        case NodeType::Twist: case NodeType::Bend: case NodeType::Round: case NodeType::Onion:
        case NodeType::Extrude: case NodeType::Revolve: case NodeType::Displace: case NodeType::Warp:
          fail(n, "internal error: not a combinator");
      }
      bool hasK = op != Op::Min && op != Op::Max && op != Op::Subtract && op != Op::Xor;
      // Unions that lower the field (smooth, chamfer) grow the interior by at most `grow` where the
      // children are at least their box distance: children that are only bounds are floored by it.
      double grow = op == Op::SmoothMin ? 0.25 * k : op == Op::ExpMin ? k : op == Op::ChamferMin ? k : 0.0;
      Aabb box = emit(n.children[0], preg, vreg, material);
      if (grow > 0) floorToBox(box, preg, vreg);
      double L = L_;
      bool exact = E_ && n.children.size() == 1;
      for (size_t i = 1; i < n.children.size(); ++i) {
        Aabb cb = emit(n.children[i], preg, vreg + 1, material);
        if (grow > 0) floorToBox(cb, preg, vreg + 1);
        // min, max, smooth and exponential blends take convex combinations of the operands'
        // gradients: L = max. The chamfer term (a + b -/+ r) / sqrt(2) has slope (La + Lb) / sqrt(2).
        bool chamfer = op == Op::ChamferMin || op == Op::ChamferMax || op == Op::ChamferSubtract;
        L = chamfer ? std::max({L, L_, (L + L_) / std::sqrt(2.0)}) : std::max(L, L_);
        Instr in{op, static_cast<uint16_t>(vreg), static_cast<uint16_t>(vreg), static_cast<uint16_t>(vreg + 1)};
        if (hasK) in.param = pushParams({k});
        prog_.code_.push_back(in);
        switch (rule) {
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

    if (n.type() == NodeType::Mirror) {
      const unsigned mirrorAxes = n.as<sdf::Mirror>().axes;
      int dst = preg + 1;
      prog_.pointRegs_ = std::max(prog_.pointRegs_, dst + 1);
      Instr in{Op::Mirror, static_cast<uint16_t>(dst), static_cast<uint16_t>(preg), 0};
      in.param = pushParams({static_cast<double>(mirrorAxes)});
      prog_.code_.push_back(in);
      Aabb cb = emit(n.children[0], dst, vreg, material);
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

    if (n.type() != NodeType::Translate && n.type() != NodeType::Rotate && n.type() != NodeType::Scale)
      return emitModifier(n, preg, vreg, material);

    // Rigid and uniform-scale transforms: fold a chain of them into one affine map.
    Affine local;  // childFromParent
    Mat3 parentFromChild(1.0);
    Vec3 parentOffset(0.0);  // parent = parentFromChild * child + parentOffset
    const Node* cur = &n;
    bool nonUniform = false;
    while (cur->type() == NodeType::Translate || cur->type() == NodeType::Rotate || cur->type() == NodeType::Scale) {
      if (cur != &n) prog_.nodeCount_++;
      if (cur->material >= 0) material = cur->material;
      Affine step;  // nodeChildFromNodeParent
      Mat3 fwd(1.0);
      Vec3 fwdT(0.0);
      switch (cur->type()) {
        case NodeType::Translate:
          step.t = -cur->as<sdf::Translate>().offset;
          fwdT = cur->as<sdf::Translate>().offset;
          break;
        case NodeType::Rotate: {
          Mat3 r = glm::mat3_cast(cur->as<sdf::Rotate>().rotation());
          step.m = glm::transpose(r);
          fwd = r;
          break;
        }
        case NodeType::Scale: {
          // non-uniform: f(p / s) min(s) (the notes' correction keeps it a bound, L unchanged)
          const Vec3 s3 = cur->as<sdf::Scale>().factors();
          step.m = Mat3(1.0);
          fwd = Mat3(1.0);
          for (int c = 0; c < 3; ++c) {
            step.m[c][c] = 1.0 / s3[c];
            fwd[c][c] = s3[c];
          }
          step.s = std::min({s3.x, s3.y, s3.z});
          if (!(s3.x == s3.y && s3.y == s3.z)) nonUniform = true;
          break;
        }
        case NodeType::Sphere: case NodeType::Box: case NodeType::RoundBox: case NodeType::Torus:
        case NodeType::Capsule: case NodeType::Cylinder: case NodeType::Plane: case NodeType::Gyroid:
        case NodeType::SchwarzP: case NodeType::BoxFrame: case NodeType::CappedTorus: case NodeType::Link:
        case NodeType::InfiniteCylinder: case NodeType::RoundedCylinder: case NodeType::Cone:
        case NodeType::RoundCone: case NodeType::HexPrism: case NodeType::TriPrism: case NodeType::Pyramid:
        case NodeType::Octahedron: case NodeType::Rhombus: case NodeType::Ellipsoid:
        case NodeType::Mandelbulb: case NodeType::Menger: case NodeType::Circle: case NodeType::Rect:
        case NodeType::Polygon: case NodeType::Union: case NodeType::Intersection: case NodeType::Difference:
        case NodeType::Xor: case NodeType::SmoothUnion: case NodeType::SmoothIntersection:
        case NodeType::SmoothDifference: case NodeType::ChamferUnion: case NodeType::ChamferIntersection:
        case NodeType::ChamferDifference: case NodeType::Mirror: case NodeType::Repeat:
        case NodeType::PolarRepeat: case NodeType::Elongate: case NodeType::Twist: case NodeType::Bend:
        case NodeType::Round: case NodeType::Onion: case NodeType::Extrude: case NodeType::Revolve:
        case NodeType::Displace: case NodeType::Warp:
          break;  // not reached: the loop runs over transforms only
      }
      // compose: child = step.m * (local.m * parent + local.t) + step.t
      local.m = step.m * local.m;
      local.t = step.m * local.t + step.t;
      local.s = local.s * step.s;
      parentOffset = parentFromChild * fwdT + parentOffset;
      parentFromChild = parentFromChild * fwd;
      cur = &cur->children[0];
    }
    int dst = preg + 1;
    prog_.pointRegs_ = std::max(prog_.pointRegs_, dst + 1);
    const Mat3& m = local.m;  // glm is column-major: m[col][row]
    Instr in{m == Mat3(1.0) ? Op::Translate : Op::Affine, static_cast<uint16_t>(dst), static_cast<uint16_t>(preg), 0};
    in.param = pushParams({m[0][0], m[1][0], m[2][0], m[0][1], m[1][1], m[2][1], m[0][2], m[1][2], m[2][2],
                           local.t.x, local.t.y, local.t.z});
    prog_.code_.push_back(in);
    // `cur` is emitted as a fresh node (it is not a foldable transform).
    Aabb cb = emit(*cur, dst, vreg, material);
    if (nonUniform) E_ = false;
    if (local.s != 1.0) {
      Instr sc{Op::Scale, static_cast<uint16_t>(vreg), static_cast<uint16_t>(vreg), 0};
      sc.param = pushParams({local.s});
      prog_.code_.push_back(sc);
    }
    return transformBox(cb, parentFromChild, parentOffset);
  }

 private:
  Program& prog_;

 public:
  double L_ = 1.0;   ///< Lipschitz constant of the node emitted last (in its parent's frame)
  bool E_ = true;    ///< whether the node emitted last is an exact signed distance

 private:
  uint16_t u16(int r) const { return static_cast<uint16_t>(r); }

  int pointReg(int r) {
    prog_.pointRegs_ = std::max(prog_.pointRegs_, r + 1);
    if (prog_.pointRegs_ > 65000) throw Error(ErrorKind::InvalidInput, "the SDF tree is too deep");
    return r;
  }

  void pushValueOp(Op op, int vreg, int preg, std::initializer_list<double> params) {
    Instr in{op, u16(vreg), u16(preg), 0};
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

  Aabb emitModifier(const Node& n, int preg, int vreg, int material);

  void pushPointOp(Op op, int dst, int src, std::initializer_list<double> params) {
    Instr in{op, u16(dst), u16(src), 0};
    in.param = pushParams(params);
    prog_.code_.push_back(in);
  }

  Aabb childBounds(const Node& child, int material) {
    Program scratch;
    Compiler c(scratch);
    return c.emit(child, 0, 0, material);
  }

  uint32_t pushParams(std::initializer_list<double> values) {
    uint32_t at = static_cast<uint32_t>(prog_.params_->size());
    prog_.params_->insert(prog_.params_->end(), values.begin(), values.end());
    return at;
  }

  Aabb emitPrimitive(const Node& n, int preg, int vreg, int material) {
    L_ = 1.0;
    E_ = true;
    Instr in{Op::Sphere, static_cast<uint16_t>(vreg), static_cast<uint16_t>(preg), 0};
    in.material = material;
    Aabb box;
    switch (n.type()) {
      case NodeType::Sphere:
        in.op = Op::Sphere;
        in.param = pushParams({n.as<sdf::Sphere>().radius});
        box = {Vec3(-n.as<sdf::Sphere>().radius), Vec3(n.as<sdf::Sphere>().radius)};
        break;
      case NodeType::Box:
        in.op = Op::Box;
        {
          const Vec3& h = n.as<sdf::Box>().halfExtents;
          in.param = pushParams({h.x, h.y, h.z});
          box = {-h, h};
        }
        break;
      case NodeType::RoundBox:
        in.op = Op::RoundBox;
        {
          const sdf::RoundBox& p = n.as<sdf::RoundBox>();
          in.param = pushParams({p.halfExtents.x, p.halfExtents.y, p.halfExtents.z, p.radius});
          box = {-p.halfExtents, p.halfExtents};
        }
        break;
      case NodeType::Torus: {
        in.op = Op::Torus;
        const sdf::Torus& p = n.as<sdf::Torus>();
        in.param = pushParams({p.majorRadius, p.minorRadius});
        double r = p.majorRadius + p.minorRadius;
        box = {Vec3(-r, -p.minorRadius, -r), Vec3(r, p.minorRadius, r)};
        break;
      }
      case NodeType::Capsule: {
        in.op = Op::Capsule;
        const sdf::Capsule& p = n.as<sdf::Capsule>();
        in.param = pushParams({p.a.x, p.a.y, p.a.z, p.b.x, p.b.y, p.b.z, p.radius});
        box = {glm::min(p.a, p.b) - Vec3(p.radius), glm::max(p.a, p.b) + Vec3(p.radius)};
        break;
      }
      case NodeType::Cylinder: {
        in.op = Op::Cylinder;
        const sdf::Cylinder& p = n.as<sdf::Cylinder>();
        in.param = pushParams({p.radius, p.halfHeight});
        box = {Vec3(-p.radius, -p.halfHeight, -p.radius), Vec3(p.radius, p.halfHeight, p.radius)};
        break;
      }
      case NodeType::Plane: {
        in.op = Op::Plane;
        const Vec3 normal = n.as<sdf::Plane>().unitNormal();
        const double planeOffset = n.as<sdf::Plane>().offset;
        in.param = pushParams({normal.x, normal.y, normal.z, planeOffset});
        box = halfSpaceBounds(normal, planeOffset);
        break;
      }
      case NodeType::Gyroid:
      case NodeType::SchwarzP: {
        // |grad g| <= sqrt(3) k for both surfaces (k = 2 pi / period), so |g| / (sqrt(3) k) - t
        // is 1-Lipschitz: a distance bound, not exact.
        in.op = n.type() == NodeType::Gyroid ? Op::Gyroid : Op::SchwarzP;
        const sdf::TriplyPeriodic& p = n.as<sdf::TriplyPeriodic>();
        double k = 2.0 * glm::pi<double>() / p.period;
        in.param = pushParams({k, 1.0 / (std::sqrt(3.0) * k), p.thickness});
        box = Aabb::infinite();
        E_ = false;
        break;
      }
      case NodeType::BoxFrame: {
        in.op = Op::BoxFrame;
        const sdf::BoxFrame& p = n.as<sdf::BoxFrame>();
        in.param = pushParams({p.halfExtents.x, p.halfExtents.y, p.halfExtents.z, p.thickness});
        box = {-p.halfExtents, p.halfExtents};
        break;
      }
      case NodeType::CappedTorus: {
        in.op = Op::CappedTorus;
        const sdf::CappedTorus& p = n.as<sdf::CappedTorus>();
        double th = glm::radians(p.angleDegrees);
        in.param = pushParams({std::sin(th), std::cos(th), p.majorRadius, p.minorRadius});
        double xr = p.majorRadius * std::sin(std::min(th, 0.5 * glm::pi<double>())) + p.minorRadius;
        box = {Vec3(-xr, p.majorRadius * std::cos(th) - p.minorRadius, -p.minorRadius),
               Vec3(xr, p.majorRadius + p.minorRadius, p.minorRadius)};
        break;
      }
      case NodeType::Link: {
        in.op = Op::Link;
        const sdf::Link& p = n.as<sdf::Link>();
        in.param = pushParams({p.halfLength, p.majorRadius, p.minorRadius});
        double r = p.majorRadius + p.minorRadius;
        box = {Vec3(-r, -p.halfLength - r, -p.minorRadius), Vec3(r, p.halfLength + r, p.minorRadius)};
        break;
      }
      case NodeType::InfiniteCylinder: {
        in.op = Op::InfiniteCylinder;
        const double radius = n.as<sdf::InfiniteCylinder>().radius;
        in.param = pushParams({radius});
        const double inf = std::numeric_limits<double>::infinity();
        box = {Vec3(-radius, -inf, -radius), Vec3(radius, inf, radius)};
        break;
      }
      case NodeType::RoundedCylinder: {
        in.op = Op::RoundedCylinder;
        const sdf::RoundedCylinder& p = n.as<sdf::RoundedCylinder>();
        in.param = pushParams({p.radius, p.rounding, p.halfHeight});
        box = {Vec3(-p.radius, -p.halfHeight, -p.radius), Vec3(p.radius, p.halfHeight, p.radius)};
        break;
      }
      case NodeType::Cone: {
        in.op = Op::Cone;
        const sdf::Cone& p = n.as<sdf::Cone>();
        in.param = pushParams({p.halfHeight, p.radius1, p.radius2});
        double r = std::max(p.radius1, p.radius2);
        box = {Vec3(-r, -p.halfHeight, -r), Vec3(r, p.halfHeight, r)};
        break;
      }
      case NodeType::RoundCone: {
        in.op = Op::RoundCone;
        const sdf::RoundCone& p = n.as<sdf::RoundCone>();
        double bb = (p.radius1 - p.radius2) / p.height, aa = std::sqrt(1.0 - bb * bb);
        in.param = pushParams({p.radius1, p.radius2, p.height, bb, aa});
        double r = std::max(p.radius1, p.radius2);
        box = {Vec3(-r, -p.radius1, -r), Vec3(r, p.height + p.radius2, r)};
        break;
      }
      case NodeType::HexPrism: {
        in.op = Op::HexPrism;
        const sdf::Prism& p = n.as<sdf::Prism>();
        in.param = pushParams({p.radius, p.halfHeight});
        double xr = p.radius * 2.0 / std::sqrt(3.0);
        box = {Vec3(-xr, -p.radius, -p.halfHeight), Vec3(xr, p.radius, p.halfHeight)};
        break;
      }
      case NodeType::TriPrism: {
        in.op = Op::TriPrism;
        const sdf::Prism& p = n.as<sdf::Prism>();
        in.param = pushParams({p.radius, p.halfHeight});
        double xr = p.radius * std::sqrt(3.0) / 2.0;
        box = {Vec3(-xr, -0.5 * p.radius, -p.halfHeight), Vec3(xr, p.radius, p.halfHeight)};
        E_ = false;
        break;
      }
      case NodeType::Pyramid:
        in.op = Op::Pyramid;
        in.param = pushParams({n.as<sdf::Pyramid>().height});
        box = {Vec3(-0.5, 0.0, -0.5), Vec3(0.5, n.as<sdf::Pyramid>().height, 0.5)};
        break;
      case NodeType::Octahedron:
        in.op = Op::Octahedron;
        in.param = pushParams({n.as<sdf::Octahedron>().radius});
        box = {Vec3(-n.as<sdf::Octahedron>().radius), Vec3(n.as<sdf::Octahedron>().radius)};
        break;
      case NodeType::Rhombus: {
        in.op = Op::Rhombus;
        const sdf::Rhombus& p = n.as<sdf::Rhombus>();
        in.param = pushParams({p.la, p.lb, p.halfHeight, p.rounding});
        box = {Vec3(-p.la - p.rounding, -p.halfHeight, -p.lb - p.rounding),
               Vec3(p.la + p.rounding, p.halfHeight, p.lb + p.rounding)};
        break;
      }
      case NodeType::Ellipsoid: {
        in.op = Op::Ellipsoid;
        const Vec3& radii = n.as<sdf::Ellipsoid>().radii;
        in.param = pushParams({radii.x, radii.y, radii.z, std::min({radii.x, radii.y, radii.z})});
        box = {-radii, radii};
        E_ = false;
        break;
      }
      case NodeType::Mandelbulb:
        // Orbits starting outside |p| = 2 grow monotonically, so the interior lies in that ball.
        in.op = Op::Mandelbulb;
        in.param = pushParams({n.as<sdf::Mandelbulb>().power, double(n.as<sdf::Mandelbulb>().iterations),
                               n.as<sdf::Mandelbulb>().bailout});
        box = {Vec3(-2.0), Vec3(2.0)};
        E_ = false;
        break;
      case NodeType::Menger: {
        in.op = Op::Menger;
        const sdf::Menger& p = n.as<sdf::Menger>();
        in.param = pushParams({double(p.iterations), p.halfSize});
        box = {Vec3(-p.halfSize), Vec3(p.halfSize)};
        E_ = p.iterations == 0;
        break;
      }
      case NodeType::Circle: case NodeType::Rect:
      case NodeType::Polygon: {
        const double inf = std::numeric_limits<double>::infinity();
        Vec3 lo(0.0, 0.0, -inf), hi(0.0, 0.0, inf);
        if (n.type() == NodeType::Circle) {
          const double radius = n.as<sdf::Circle>().radius;
          in.op = Op::Circle;
          in.param = pushParams({radius});
          lo.x = lo.y = -radius;
          hi.x = hi.y = radius;
        } else if (n.type() == NodeType::Rect) {
          const glm::dvec2& h = n.as<sdf::Rect>().halfExtents;
          in.op = Op::Rect;
          in.param = pushParams({h.x, h.y});
          lo.x = -h.x; lo.y = -h.y;
          hi.x = h.x; hi.y = h.y;
        } else {
          const std::vector<glm::dvec2>& vertices = n.as<sdf::Polygon>().vertices;
          in.op = Op::Polygon;
          in.param = pushParams({double(vertices.size())});
          lo.x = lo.y = inf;
          hi.x = hi.y = -inf;
          for (const auto& v : vertices) {
            prog_.params_->push_back(v.x);
            prog_.params_->push_back(v.y);
            lo.x = std::min(lo.x, v.x); lo.y = std::min(lo.y, v.y);
            hi.x = std::max(hi.x, v.x); hi.y = std::max(hi.y, v.y);
          }
        }
        box = {lo, hi};
        break;
      }
      case NodeType::Union: case NodeType::Intersection: case NodeType::Difference: case NodeType::Xor:
      case NodeType::SmoothUnion: case NodeType::SmoothIntersection: case NodeType::SmoothDifference:
      case NodeType::ChamferUnion: case NodeType::ChamferIntersection: case NodeType::ChamferDifference:
      case NodeType::Translate: case NodeType::Rotate: case NodeType::Scale: case NodeType::Mirror:
      case NodeType::Repeat: case NodeType::PolarRepeat: case NodeType::Elongate: case NodeType::Twist:
      case NodeType::Bend: case NodeType::Round: case NodeType::Onion: case NodeType::Extrude:
      case NodeType::Revolve: case NodeType::Displace: case NodeType::Warp:
        fail(n, "internal error: not a primitive");
    }
    prog_.code_.push_back(in);
    return box;
  }
};

Aabb Compiler::emitModifier(const Node& n, int preg, int vreg, int material) {
  const Node& child = n.children[0];
  const double inf = std::numeric_limits<double>::infinity();
  switch (n.type()) {
    case NodeType::Repeat: {
      const sdf::Repeat& rep = n.as<sdf::Repeat>();
      int dst = pointReg(preg + 1);
      Vec3 lim = rep.limit ? Vec3(*rep.limit) : Vec3(-1.0);  // < 0: unlimited
      unsigned active = 0;
      for (int a = 0; a < 3; ++a)
        if (lim[a] != 0.0) active |= 1u << a;
      double clampAt = inf;
      for (int a = 0; a < 3; ++a)
        if (active & (1u << a)) clampAt = std::min(clampAt, 0.5 * rep.spacing[a]);
      Aabb cb;
      double Lc = 1.0;
      bool Ec = true;
      if (rep.mirrored) {
        Instr in{Op::RepeatCell, u16(dst), u16(preg), 0};
        in.param = pushParams({rep.spacing.x, rep.spacing.y, rep.spacing.z, lim.x, lim.y, lim.z, 0.0, 1.0});
        prog_.code_.push_back(in);
        cb = emit(child, dst, vreg, material);
        Lc = L_;
        Ec = E_;
        // mirrored cells fold space by reflections: always continuous, L unchanged; exact when the child
        // lies inside its cell (the nearest copy is then the one of the point's own cell)
        bool fits = !cb.empty() && cb.finite();
        for (int a = 0; a < 3 && fits; ++a)
          if ((active & (1u << a)) && (cb.min[a] < -0.5 * rep.spacing[a] || cb.max[a] > 0.5 * rep.spacing[a])) fits = false;
        E_ = Ec && fits;
        L_ = Lc;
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
      unsigned nbits = 0;
      for (unsigned bits = 0; bits < 8; ++bits) {
        if (bits & ~active) continue;
        int v = nbits == 0 ? vreg : vreg + 1;
        prog_.valueRegs_ = std::max(prog_.valueRegs_, v + 1);
        Instr in{Op::RepeatCell, u16(dst), u16(preg), 0};
        in.param = pushParams({rep.spacing.x, rep.spacing.y, rep.spacing.z, lim.x, lim.y, lim.z, double(bits), 0.0});
        prog_.code_.push_back(in);
        size_t countBefore = prog_.nodeCount_;
        cb = emit(child, dst, v, material);
        if (nbits > 0) prog_.nodeCount_ = countBefore;  // the copies are one node
        Lc = L_;
        Ec = E_;
        if (cb.empty() || !cb.finite()) fail(n, "repeat needs a bounded child (its bounds must fit in one cell)");
        for (int a = 0; a < 3; ++a)
          if ((active & (1u << a)) && (cb.min[a] < -0.5 * rep.spacing[a] - 1e-9 || cb.max[a] > 0.5 * rep.spacing[a] + 1e-9))
            fail(n, std::string("the child's bounds [") + std::to_string(cb.min[a]) + ", " + std::to_string(cb.max[a]) +
                        "] exceed the repetition cell [-spacing/2, spacing/2] on axis " + "xyz"[a] +
                        "; increase \"spacing\" (or use \"mirrored\": true)");
        Vec3 c = cb.center(), h = 0.5 * cb.size();
        pushValueOp(Op::BoxFloor, v, dst, {c.x, c.y, c.z, h.x, h.y, h.z});
        if (nbits > 0) {
          Instr mn{Op::Min, u16(vreg), u16(vreg), u16(vreg + 1)};
          prog_.code_.push_back(mn);
        }
        ++nbits;
      }
      (void)Ec;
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
    case NodeType::PolarRepeat: {
      int dst = pointReg(preg + 1);
      pushPointOp(Op::PolarFold, dst, preg, {2.0 * glm::pi<double>() / n.as<sdf::PolarRepeat>().count});
      Aabb cb = emit(child, dst, vreg, material);
      E_ = false;  // exact only when the child lies in the wedge; reported as a bound
      if (cb.empty() || !cb.finite()) return cb.empty() ? cb : Aabb::infinite();
      double R = radiusAround(cb, 0, 2);
      return {Vec3(-R, cb.min.y, -R), Vec3(R, cb.max.y, R)};
    }
    case NodeType::Elongate: {
      int dst = pointReg(preg + 1);
      const Vec3& h = n.as<sdf::Elongate>().elongation;
      pushPointOp(Op::Elongate, dst, preg, {h.x, h.y, h.z});
      Aabb cb = emit(child, dst, vreg, material);
      E_ = false;  // exact outside for an exact child; inside the stretched core it is a bound
      if (cb.empty()) return cb;
      return {cb.min - h, cb.max + h};
    }
    case NodeType::Twist:
    case NodeType::Bend: {
      bool twist = n.type() == NodeType::Twist;
      const double k = n.as<sdf::Deform>().k;
      // The child's bounds are needed first (for the clamp radius): compile it into a scratch
      // program to learn them, then emit for real.
      Aabb cb = childBounds(child, material);
      if (cb.empty()) { emit(child, preg, vreg, material); return cb; }
      if (!cb.finite()) fail(n, std::string(twist ? "twist" : "bend") + " needs a bounded child");
      double R = twist ? radiusAround(cb, 0, 2) : radiusAround(cb, 0, 1);
      double kr = std::abs(k) * R;
      // Largest singular value of the map's Jacobian within radius R (docs/scene-format.md).
      double sigma = twist ? 0.5 * kr + std::sqrt(1.0 + 0.25 * kr * kr) : std::sqrt(2.0 + 2.0 * kr + kr * kr);
      if (k == 0.0) sigma = 1.0;
      int dst = pointReg(preg + 1);
      pushPointOp(twist ? Op::Twist : Op::Bend, dst, preg, {k, R});
      emit(child, dst, vreg, material);
      double Lc = L_;
      pushValueOp(Op::ClampCylinder, vreg, preg, {R, twist ? 1.0 : 0.0});
      L_ = std::max(sigma * Lc, 1.0);
      E_ = false;
      if (twist) return {Vec3(-R, cb.min.y, -R), Vec3(R, cb.max.y, R)};
      return {Vec3(-R, -R, cb.min.z), Vec3(R, R, cb.max.z)};
    }
    case NodeType::Round:
    case NodeType::Onion: {
      Aabb cb = emit(child, preg, vreg, material);
      floorToBox(cb, preg, vreg);
      bool round = n.type() == NodeType::Round;
      double r = round ? n.as<sdf::Round>().radius : n.as<sdf::Onion>().thickness;
      pushValueOp(round ? Op::Offset : Op::Onion, vreg, preg, {r});
      E_ = false;
      return cb.empty() ? cb : cb.expanded(r);
    }
    case NodeType::Extrude: {
      const double halfHeight = n.as<sdf::Extrude>().halfHeight;
      Aabb cb = emit(child, preg, vreg, material);
      pushValueOp(Op::Extrude, vreg, preg, {halfHeight});
      L_ = std::max(L_, 1.0);
      if (cb.empty()) return cb;
      return {Vec3(cb.min.x, cb.min.y, -halfHeight), Vec3(cb.max.x, cb.max.y, halfHeight)};
    }
    case NodeType::Revolve: {
      const double offset = n.as<sdf::Revolve>().offset;
      int dst = pointReg(preg + 1);
      pushPointOp(Op::Revolve, dst, preg, {offset});
      Aabb cb = emit(child, dst, vreg, material);
      if (!(cb.min.x >= -offset)) E_ = false;  // the shape crosses the axis: a bound
      if (cb.empty()) return cb;
      if (!std::isfinite(cb.max.x) || !std::isfinite(cb.min.y) || !std::isfinite(cb.max.y)) return Aabb::infinite();
      double R = std::max(0.0, offset + cb.max.x);
      return {Vec3(-R, cb.min.y, -R), Vec3(R, cb.max.y, R)};
    }
    case NodeType::Displace: {
      const sdf::Displace& d = n.as<sdf::Displace>();
      Aabb cb = emit(child, preg, vreg, material);
      floorToBox(cb, preg, vreg);
      double grow, slope;
      if (d.kind == sdf::Displacement::Sine) {
        // |grad sin(wx) sin(wy) sin(wz)| <= w
        pushValueOp(Op::DisplaceSine, vreg, preg, {d.amplitude, d.frequency});
        grow = d.amplitude;
        slope = d.amplitude * d.frequency;
      } else {
        pushValueOp(Op::DisplaceNoise, vreg, preg,
                    {d.amplitude, d.frequency, double(d.octaves), d.lacunarity, d.gain, double(d.seed)});
        grow = d.amplitude * noise::kNoiseMax * noise::fbmAmplitude(d.octaves, d.gain);
        slope = d.amplitude * d.frequency * noise::kNoiseLipschitz * noise::fbmSlope(d.octaves, d.lacunarity, d.gain);
      }
      L_ += slope;
      E_ = false;
      return cb.empty() ? cb : cb.expanded(grow);
    }
    case NodeType::Warp: {
      const sdf::Warp& w = n.as<sdf::Warp>();
      int dst = pointReg(preg + 1);
      pushPointOp(Op::Warp, dst, preg, {w.amplitude, w.frequency, double(w.octaves), w.lacunarity, w.gain, double(w.seed)});
      Aabb cb = emit(child, dst, vreg, material);
      // |J| <= 1 + A w sqrt(3) L_fbm (three components, each with gradient <= w L_fbm)
      double mapL = 1.0 + w.amplitude * w.frequency * std::sqrt(3.0) * noise::kNoiseLipschitz *
                              noise::fbmSlope(w.octaves, w.lacunarity, w.gain);
      L_ *= mapL;
      E_ = false;
      double grow = w.amplitude * noise::kNoiseMax * noise::fbmAmplitude(w.octaves, w.gain);
      return cb.empty() ? cb : cb.expanded(grow);
    }
    case NodeType::Sphere: case NodeType::Box: case NodeType::RoundBox: case NodeType::Torus:
    case NodeType::Capsule: case NodeType::Cylinder: case NodeType::Plane: case NodeType::Gyroid:
    case NodeType::SchwarzP: case NodeType::BoxFrame: case NodeType::CappedTorus: case NodeType::Link:
    case NodeType::InfiniteCylinder: case NodeType::RoundedCylinder: case NodeType::Cone:
    case NodeType::RoundCone: case NodeType::HexPrism: case NodeType::TriPrism: case NodeType::Pyramid:
    case NodeType::Octahedron: case NodeType::Rhombus: case NodeType::Ellipsoid: case NodeType::Mandelbulb:
    case NodeType::Menger: case NodeType::Circle: case NodeType::Rect: case NodeType::Polygon:
    case NodeType::Union: case NodeType::Intersection: case NodeType::Difference: case NodeType::Xor:
    case NodeType::SmoothUnion: case NodeType::SmoothIntersection: case NodeType::SmoothDifference:
    case NodeType::ChamferUnion: case NodeType::ChamferIntersection: case NodeType::ChamferDifference:
    case NodeType::Translate: case NodeType::Rotate: case NodeType::Scale: case NodeType::Mirror:
      break;
  }
  fail(n, "internal error: unhandled node type");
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
  Program prog = compile(scene.root);
  prog.materials_ = scene.materials;
  if (prog.materials_.empty()) prog.materials_.push_back(Material{"default"});
  return prog;
}

}  // namespace sdfkit::eval
