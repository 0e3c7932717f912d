// Tree -> flat program. Registers are allocated as a stack: the value of the i-th
// operand of a combinator lives in register (depth + i), so the register count is the
// tree depth, not the node count. Nested transforms are folded into one affine map.
#include <algorithm>
#include <atomic>
#include <glm/gtc/constants.hpp>
#include <glm/gtc/quaternion.hpp>

#include "core/error.h"
#include "eval/counter.h"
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

    if (sdf::isPrimitive(n.type)) return emitPrimitive(n, preg, vreg, material);

    if (sdf::isCombinator(n.type)) {
      Aabb box = emit(n.children[0], preg, vreg, material);
      Op op = Op::Min;
      switch (n.type) {
        case NodeType::Union: op = Op::Min; break;
        case NodeType::Intersection: op = Op::Max; break;
        case NodeType::Difference: op = Op::Subtract; break;
        case NodeType::SmoothUnion: op = Op::SmoothMin; break;
        case NodeType::SmoothIntersection: op = Op::SmoothMax; break;
        case NodeType::SmoothDifference: op = Op::SmoothSubtract; break;
        default: break;
      }
      bool smooth = op == Op::SmoothMin || op == Op::SmoothMax || op == Op::SmoothSubtract;
      // min/max of exact SDFs is exact on one side of the surface only, and smooth blends
      // are bounds: any combination of two or more children is reported as a bound.
      if (n.children.size() > 1) prog_.exact_ = false;
      for (size_t i = 1; i < n.children.size(); ++i) {
        Aabb cb = emit(n.children[i], preg, vreg + 1, material);
        Instr in{op, static_cast<uint16_t>(vreg), static_cast<uint16_t>(vreg), static_cast<uint16_t>(vreg + 1)};
        if (smooth) in.param = pushParams({n.k});
        prog_.code_.push_back(in);
        switch (op) {
          case Op::Min: box = Aabb::unite(box, cb); break;
          case Op::SmoothMin: box = Aabb::unite(box, cb).expanded(0.25 * n.k * lipschitzOfSubtree_); break;
          case Op::Max:
          case Op::SmoothMax: box = Aabb::intersect(box, cb); break;
          default: break;  // difference: subset of the first child
        }
      }
      return box;
    }

    if (n.type == NodeType::Mirror) {
      int dst = preg + 1;
      prog_.pointRegs_ = std::max(prog_.pointRegs_, dst + 1);
      Instr in{Op::Mirror, static_cast<uint16_t>(dst), static_cast<uint16_t>(preg), 0};
      in.param = pushParams({static_cast<double>(n.mirrorAxes)});
      prog_.code_.push_back(in);
      Aabb cb = emit(n.children[0], dst, vreg, material);
      if (cb.empty() || !cb.finite()) return cb;
      Aabb out = cb;
      for (int axis = 0; axis < 3; ++axis) {
        if (!(n.mirrorAxes & (1u << axis))) continue;
        if (cb.max[axis] < 0.0) return Aabb{};  // child entirely on the discarded side
        out.min[axis] = -cb.max[axis];
        out.max[axis] = cb.max[axis];
      }
      return out;
    }

    // Rigid and uniform-scale transforms: fold a chain of them into one affine map.
    Affine local;  // childFromParent
    Mat3 parentFromChild(1.0);
    Vec3 parentOffset(0.0);  // parent = parentFromChild * child + parentOffset
    const Node* cur = &n;
    while (cur->type == NodeType::Translate || cur->type == NodeType::Rotate || cur->type == NodeType::Scale) {
      if (cur != &n) prog_.nodeCount_++;
      if (cur->material >= 0) material = cur->material;
      Affine step;  // nodeChildFromNodeParent
      Mat3 fwd(1.0);
      Vec3 fwdT(0.0);
      switch (cur->type) {
        case NodeType::Translate:
          step.t = -cur->offset;
          fwdT = cur->offset;
          break;
        case NodeType::Rotate: {
          Mat3 r = glm::mat3_cast(cur->rotation);
          step.m = glm::transpose(r);
          fwd = r;
          break;
        }
        case NodeType::Scale:
          step.m = Mat3(1.0 / cur->factor);
          step.s = cur->factor;
          fwd = Mat3(cur->factor);
          break;
        default: break;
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
    Instr in{Op::Affine, static_cast<uint16_t>(dst), static_cast<uint16_t>(preg), 0};
    const Mat3& m = local.m;  // glm is column-major: m[col][row]
    in.param = pushParams({m[0][0], m[1][0], m[2][0], m[0][1], m[1][1], m[2][1], m[0][2], m[1][2], m[2][2],
                           local.t.x, local.t.y, local.t.z});
    prog_.code_.push_back(in);
    // `cur` is emitted as a fresh node (it is not a foldable transform).
    Aabb cb = emit(*cur, dst, vreg, material);
    if (local.s != 1.0) {
      Instr sc{Op::Scale, static_cast<uint16_t>(vreg), static_cast<uint16_t>(vreg), 0};
      sc.param = pushParams({local.s});
      prog_.code_.push_back(sc);
    }
    return transformBox(cb, parentFromChild, parentOffset);
  }

 private:
  Program& prog_;
  double lipschitzOfSubtree_ = 1.0;  // every node of the foundation set is 1-Lipschitz

  uint32_t pushParams(std::initializer_list<double> values) {
    uint32_t at = static_cast<uint32_t>(prog_.params_->size());
    prog_.params_->insert(prog_.params_->end(), values.begin(), values.end());
    return at;
  }

  Aabb emitPrimitive(const Node& n, int preg, int vreg, int material) {
    Instr in{Op::Sphere, static_cast<uint16_t>(vreg), static_cast<uint16_t>(preg), 0};
    in.material = material;
    Aabb box;
    switch (n.type) {
      case NodeType::Sphere:
        in.op = Op::Sphere;
        in.param = pushParams({n.radius});
        box = {Vec3(-n.radius), Vec3(n.radius)};
        break;
      case NodeType::Box:
        in.op = Op::Box;
        in.param = pushParams({n.halfExtents.x, n.halfExtents.y, n.halfExtents.z});
        box = {-n.halfExtents, n.halfExtents};
        break;
      case NodeType::RoundBox:
        in.op = Op::RoundBox;
        in.param = pushParams({n.halfExtents.x, n.halfExtents.y, n.halfExtents.z, n.radius});
        box = {-n.halfExtents, n.halfExtents};
        break;
      case NodeType::Torus: {
        in.op = Op::Torus;
        in.param = pushParams({n.majorRadius, n.minorRadius});
        double r = n.majorRadius + n.minorRadius;
        box = {Vec3(-r, -n.minorRadius, -r), Vec3(r, n.minorRadius, r)};
        break;
      }
      case NodeType::Capsule:
        in.op = Op::Capsule;
        in.param = pushParams({n.a.x, n.a.y, n.a.z, n.b.x, n.b.y, n.b.z, n.radius});
        box = {glm::min(n.a, n.b) - Vec3(n.radius), glm::max(n.a, n.b) + Vec3(n.radius)};
        break;
      case NodeType::Cylinder:
        in.op = Op::Cylinder;
        in.param = pushParams({n.radius, n.halfHeight});
        box = {Vec3(-n.radius, -n.halfHeight, -n.radius), Vec3(n.radius, n.halfHeight, n.radius)};
        break;
      case NodeType::Plane: {
        in.op = Op::Plane;
        in.param = pushParams({n.normal.x, n.normal.y, n.normal.z, n.planeOffset});
        box = Aabb::infinite();
        // An axis-aligned half-space is bounded on one side: n.p + offset <= 0.
        for (int axis = 0; axis < 3; ++axis) {
          if (std::abs(std::abs(n.normal[axis]) - 1.0) < 1e-12) {
            double c = -n.planeOffset / n.normal[axis];
            if (n.normal[axis] > 0) box.max[axis] = c;
            else box.min[axis] = c;
          }
        }
        break;
      }
      case NodeType::Gyroid:
      case NodeType::SchwarzP: {
        // |grad g| <= sqrt(3) k for both surfaces (k = 2 pi / period), so |g| / (sqrt(3) k) - t
        // is 1-Lipschitz: a distance bound, not exact.
        in.op = n.type == NodeType::Gyroid ? Op::Gyroid : Op::SchwarzP;
        double k = 2.0 * glm::pi<double>() / n.period;
        in.param = pushParams({k, 1.0 / (std::sqrt(3.0) * k), n.thickness});
        box = Aabb::infinite();
        prog_.exact_ = false;
        break;
      }
      default: break;
    }
    prog_.code_.push_back(in);
    return box;
  }
};

Program compile(const sdf::Node& root) {
  Program prog;
  prog.counter_ = std::make_shared<Counter>();
  Compiler c(prog);
  prog.bounds_ = c.emit(root, 0, 0, 0);
  prog.lipschitz_ = 1.0;
  return prog;
}

Program compile(const sdf::Scene& scene) {
  Program prog = compile(scene.root);
  prog.materials_ = scene.materials;
  if (prog.materials_.empty()) prog.materials_.push_back(Material{"default"});
  return prog;
}

}  // namespace sdfkit::eval
