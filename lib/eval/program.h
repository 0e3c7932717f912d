#pragma once
// A compiled SDF: the tree flattened into a linear program of instructions over
// register arrays, evaluated over batches of points (no virtual call per node per point;
// each instruction runs one tight loop over the batch, which the compiler vectorises).
//
// Thread safety: a Program is immutable after compile() and may be shared by threads;
// each thread needs its own Workspace.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/material.h"
#include "core/math.h"
#include "sdf/scene.h"

namespace sdfkit::eval {

struct Counter;
class Program;
Program compile(const sdf::Node& root);
Program compile(const sdf::Scene& scene);

enum class Op : uint8_t {
  // primitives: value[dst] = f(point[a]); they set the material of value[dst]
  Sphere, Box, RoundBox, Torus, Capsule, Cylinder, Plane, Gyroid, SchwarzP,
  BoxFrame, CappedTorus, Link, InfiniteCylinder, RoundedCylinder, Cone, RoundCone, HexPrism, TriPrism,
  Pyramid, Octahedron, Rhombus, Ellipsoid, Mandelbulb, Menger,
  Circle, Rect, Polygon,  ///< 2D: read point[a].x, .y only
  Custom,  ///< a function given by code (sdf/custom.h): value[dst] = customFunctions()[param](point[a]), batched
  // point ops: point[dst] = g(point[a])
  Affine,      ///< p' = M p + t  (params: 9 row-major + 3)
  Translate,   ///< p' = p + t  (params as Affine, with M = identity: 3 adds instead of 9 mul + 9 add)
  Mirror,      ///< p'.axis = |p.axis| for the axes in the mask (param: mask)
  RepeatCell,  ///< p' = p - s c(p): cell (or neighbour cell) of a lattice, optionally limited / mirrored
  PolarFold,   ///< dihedral fold around y: p' in the wedge 0 <= angle <= pi / n
  Elongate,    ///< p' = p - clamp(p, -h, h)
  Twist,       ///< radial clamp to R, then rotate xz by k y
  Bend,        ///< radial clamp to R (in xy), then rotate xy by k x
  Revolve,     ///< p' = (|p.xz| - o, p.y, 0)
  Warp,        ///< p' = p + A fbm3(w p)
  // value ops: value[dst] = g(value[dst], point[a])
  Scale,          ///< value[dst] *= s
  Offset,         ///< value[dst] -= r (round)
  Onion,          ///< value[dst] = |value[dst]| - t
  Extrude,        ///< value[dst] = extrusion of the 2D value along point[a].z by h
  DisplaceSine,   ///< value[dst] += A sin(w x) sin(w y) sin(w z)
  DisplaceNoise,  ///< value[dst] += A fbm(w p)
  ClampCylinder,  ///< value[dst] = max(value[dst], |p.(two axes)| - R)
  BoxFloor,       ///< value[dst] = max(value[dst], box(point[a]))
  ClampAbove,     ///< value[dst] = min(value[dst], c)
  // binary: value[dst] = op(value[a], value[b])
  Min, Max, Subtract, Xor, SmoothMin, SmoothMax, SmoothSubtract, ExpMin, ExpMax, ExpSubtract,
  ChamferMin, ChamferMax, ChamferSubtract,
};
constexpr bool isPrimitiveOp(Op op) { return static_cast<int>(op) <= static_cast<int>(Op::Custom); }
/// Binary ops (value[dst] = op(value[a], value[b])) close the enum.
constexpr bool isBinaryOp(Op op) { return static_cast<int>(op) >= static_cast<int>(Op::Min); }

struct Instr {
  Op op;
  uint16_t dst = 0;
  uint16_t a = 0;
  uint16_t b = 0;
  uint32_t param = 0;    ///< offset into Program::params()
  int32_t material = 0;  ///< primitives: the material index of their surface
};

/// Material parameters at a point: those of the dominant surface, blended across smooth
/// unions with the same weight h as the distance (the notes' "materials travel with distance").
struct MaterialSample {
  Vec3 baseColor{0.8};
  double metallic = 0.0;
  double roughness = 0.5;
  int32_t dominant = 0;  ///< index of the dominant material
};

/// Per-thread scratch memory for evaluation. Create with Program::workspace().
class Workspace {
 public:
  struct Impl;
  explicit Workspace(std::unique_ptr<Impl> impl);
  ~Workspace();
  Workspace(Workspace&&) noexcept;
  Workspace& operator=(Workspace&&) noexcept;
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

class Program {
 public:
  /// Points per batch; eval() accepts any count and chunks internally.
  static constexpr size_t kBatch = 256;

  /// Distances at n points given as separate coordinate arrays (structure of arrays).
  /// `material`, when non-null, receives the material index of the surface that
  /// dominates at each point. Counts n evaluations in evaluationCount().
  void eval(const float* x, const float* y, const float* z, size_t n, float* distance, Workspace& ws,
            int32_t* material = nullptr) const;
  void eval(const double* x, const double* y, const double* z, size_t n, double* distance, Workspace& ws,
            int32_t* material = nullptr) const;

  /// Distances plus blended material parameters at n points (double precision; shading).
  void evalMaterials(const double* x, const double* y, const double* z, size_t n, double* distance,
                     MaterialSample* out, Workspace& ws) const;
  MaterialSample materialSample(const Vec3& pointWS) const;
  /// The material table (index 0 = default) the program was compiled with.
  const std::vector<Material>& materials() const { return materials_; }

  /// Convenience single-point evaluation in double precision (slow path: tests, tools).
  double distance(const Vec3& pointWS) const;
  int material(const Vec3& pointWS) const;
  /// Gradient by central differences in double precision (step h, default 1e-6 relative).
  Vec3 gradient(const Vec3& pointWS, double h = 0.0) const;
  /// Gradients at n points (double precision central differences; step as for gradient()), ws reused.
  void gradients(const Vec3* pointsWS, size_t n, Vec3* gradientOut, Workspace& ws, double step = 0.0) const;
  /// Analytic gradients (forward-mode differentiation through every instruction: value
  /// registers carry d and its gradient, point registers their Jacobian), with the distances.
  /// At kinks (min/max switches, abs at 0) the gradient of the branch taken is returned.
  /// With `material`, also the material index at each point (as eval() gives it).
  void analyticGradients(const Vec3* pointsWS, size_t n, double* distanceOut, Vec3* gradientOut, Workspace& ws,
                         int32_t* material = nullptr) const;
  Vec3 analyticGradient(const Vec3& pointWS) const;

  Workspace workspace() const;

  /// Conservative world-space box containing the surface and the interior (may be infinite).
  const Aabb& bounds() const { return bounds_; }
  /// Global Lipschitz bound L: |f(a) - f(b)| <= L |a - b|. L = 1 means f never overestimates
  /// the distance to the surface when it is a distance bound.
  double lipschitz() const { return lipschitz_; }
  /// True when every node is an exact signed distance (no smooth blends, no subtracted
  /// overlaps that break exactness are tracked: this is the conservative "bound" answer).
  bool exact() const { return exact_; }
  size_t nodeCount() const { return nodeCount_; }
  const std::vector<Instr>& code() const { return code_; }
  const std::vector<double>& params() const { return *params_; }
  int pointRegisters() const { return pointRegs_; }
  int valueRegisters() const { return valueRegs_; }

  /// The functions of the custom nodes (sdf/custom.h), indexed by the first parameter of each
  /// Custom instruction. A program holding one evaluates in wide batches (up to kWideBatch
  /// points per call of the function) with the generic kernels, and has the global bound only.
  const std::vector<std::shared_ptr<const sdf::CustomFunction>>& customFunctions() const { return *customs_; }
  bool hasCustom() const { return !customs_->empty(); }
  /// Points per call of a custom function when the caller gives that many at once.
  static constexpr size_t kWideBatch = 16384;

  /// A copy of this program running `code` instead (same parameters, registers, materials
  /// and evaluation counter). For region-pruned programs (eval/prune.h).
  Program withCode(std::vector<Instr> code) const {
    Program p;
    p.code_ = std::move(code);
    p.params_ = params_;
    p.pointRegs_ = pointRegs_;
    p.valueRegs_ = valueRegs_;
    p.bounds_ = bounds_;
    p.lipschitz_ = lipschitz_;
    p.exact_ = exact_;
    p.nodeCount_ = nodeCount_;
    p.materials_ = materials_;
    p.counter_ = counter_;
    p.customs_ = customs_;
    return p;
  }

  /// Total number of point evaluations made through this program (all threads).
  uint64_t evaluationCount() const;
  void resetEvaluationCount() const;

 private:
  friend class Compiler;
  friend Program compile(const sdf::Node& root);
  friend Program compile(const sdf::Scene& scene);
  std::vector<Instr> code_;
  std::shared_ptr<std::vector<double>> params_ = std::make_shared<std::vector<double>>();  // shared by pruned copies
  int pointRegs_ = 1;
  int valueRegs_ = 1;
  Aabb bounds_;
  double lipschitz_ = 1.0;
  bool exact_ = true;
  size_t nodeCount_ = 0;
  std::vector<Material> materials_{Material{"default"}};
  std::shared_ptr<Counter> counter_;
  std::shared_ptr<std::vector<std::shared_ptr<const sdf::CustomFunction>>> customs_ =
      std::make_shared<std::vector<std::shared_ptr<const sdf::CustomFunction>>>();
};

/// Instruction-set variants of the batch kernels: the float and double ones behind Program::eval
/// (with or without material indices) and the Dual ones behind Program::analyticGradients. They
/// compute bitwise the same results (no FMA or contraction, no approximate reciprocals, no
/// reassociation), so the choice only changes speed. Auto (the default) takes AVX2 when the CPU
/// has it. Only the blended-material path (evalMaterials, materialSample) has one (generic) variant.
enum class KernelIsa : uint8_t { Auto, Generic, Avx2 };
/// Process-wide kernel choice, for tests and benchmarks. Returns false (and changes nothing)
/// when the requested variant cannot run on this CPU.
bool setKernelIsa(KernelIsa isa);
/// The variant Program::eval runs now: Generic or Avx2.
KernelIsa kernelIsa();

/// Compiles a node tree. Material indices refer to the owning scene's materials; a
/// primitive takes the material of its nearest ancestor-or-self that names one (0 if none).
Program compile(const sdf::Node& root);
/// Compiles the scene's tree and keeps its material table for evalMaterials().
Program compile(const sdf::Scene& scene);

}  // namespace sdfkit::eval
