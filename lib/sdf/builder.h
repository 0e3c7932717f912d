#pragma once
// The C++ builder for SDF trees, readable like the notes' GLSL:
//
//   using namespace sdfkit::sdf;
//   Shape s = (sphere(1.0) & box({0.75, 0.75, 0.75})) - cylinder(0.5, 2.0).rotate({1, 0, 0}, 90);
//   Scene scene = makeScene(s.material(Material{"red", {1, 0, 0}}));
//
// Every catalogue node of docs/scene-format.md is a function with the documented defaults as
// default arguments; every transform and modifier is a method of Shape; combinators are the
// operators | (union), & (intersection), - (difference), ^ (xor) and the functions below for
// n-ary, smooth and chamfer variants. A Shape is a value: every call returns a new Shape and
// leaves its operands unchanged (copying a Shape copies its tree). Thread safety: like any
// value type (concurrent const use is safe).
//
// The builder lives in namespace sdfkit::sdf beside the model it builds.
#include <glm/gtc/quaternion.hpp>

#include <optional>
#include <string>
#include <vector>

#include "core/material.h"
#include "core/math.h"
#include "sdf/node.h"
#include "sdf/scene.h"

namespace sdfkit::sdf {

struct SceneOptions;

/// A node tree under construction, with the materials its nodes name.
class Shape {
 public:
  /// Wraps a tree whose nodes name no material (material = -1 everywhere).
  explicit Shape(Node node);

  /// The tree. Material indices are local to this Shape (see materialNames()); makeScene
  /// maps them to the scene's material table.
  const Node& node() const { return node_; }
  /// Names of the materials the tree refers to, indexed by Node::material.
  std::vector<std::string> materialNames() const;

  // Transforms (the child is this shape).
  Shape translate(const Vec3& offset) const;
  /// Rotation about `axis` (right-hand rule) by `degrees`.
  Shape rotate(const Vec3& axis, double degrees) const;
  /// Rotation by a quaternion (normalised).
  Shape rotate(const glm::dquat& quaternion) const;
  /// Euler angles in degrees, about x, then y, then z (R = Rz Ry Rx).
  Shape rotateEuler(const Vec3& degrees) const;
  Shape scale(double factor) const;
  /// Non-uniform scale: f(p / s) min(s), a bound.
  Shape scale(const Vec3& factors) const;
  /// p.axis = |p.axis| for each axis in `axes` ("x", "xy", "xyz", ...).
  Shape mirror(const std::string& axes = "x") const;
  /// Domain repetition; `limit` = cells each side per axis (absent: infinite; 0: not repeated on
  /// that axis); `mirrored` reflects every other cell.
  Shape repeat(const Vec3& spacing = Vec3(1.0), const std::optional<glm::ivec3>& limit = std::nullopt,
               bool mirrored = false) const;
  Shape polarRepeat(int count = 6) const;
  Shape elongate(const Vec3& elongation) const;
  /// `k` radians per unit of y.
  Shape twist(double k = 1.0) const;
  /// `k` radians per unit of x.
  Shape bend(double k = 1.0) const;
  Shape round(double radius = 0.1) const;
  Shape onion(double thickness = 0.05) const;
  /// This 2D shape (xy plane) extruded along z.
  Shape extrude(double halfHeight = 0.5) const;
  /// This 2D shape (xy plane) revolved around the y axis.
  Shape revolve(double offset = 0.0) const;
  /// Sine displacement f + A sin(w x) sin(w y) sin(w z).
  Shape displace(double amplitude = 0.1, double frequency = 5.0) const;
  /// Noise displacement f + A fbm(w p).
  Shape displaceNoise(double amplitude = 0.1, double frequency = 5.0, int octaves = 1, double lacunarity = 2.0,
                      double gain = 0.5, int seed = 0) const;
  /// Domain warp: the child at p + A fbm3(w p).
  Shape warp(double amplitude = 0.1, double frequency = 2.0, int octaves = 1, double lacunarity = 2.0,
             double gain = 0.5, int seed = 0) const;

  /// Names a material for this node (and every primitive below that names none). A material
  /// named only by name must be given to makeScene (SceneOptions::materials).
  Shape material(const std::string& name) const;
  /// Names and defines a material. Two definitions of one name must agree.
  Shape material(const Material& material) const;

  /// Builds `head` (its parameters set, its children ignored) over `children`, which keep
  /// their materials.
  static Shape combine(Node head, const std::vector<Shape>& children);
  /// This shape with `child` appended to its root's children (for n-ary combinators).
  Shape appended(const Shape& child) const;

 private:
  struct MaterialRef {
    std::string name;
    std::optional<Material> definition;
  };
  Shape wrap(Node node) const;  // node with this shape as its only child
  int materialSlot(const std::string& name, const std::optional<Material>& definition);
  void adopt(Node node, const std::vector<MaterialRef>& materials);  // appends node as a child
  friend Scene makeScene(const Shape& shape, const SceneOptions& options);

  Node node_;
  std::vector<MaterialRef> materials_;
};

// Primitives, at the origin (docs/scene-format.md, "Primitives").
Shape sphere(double radius = 1.0);
Shape box(const Vec3& halfExtents = Vec3(0.5));
Shape roundBox(const Vec3& halfExtents = Vec3(0.5), double radius = 0.1);
Shape torus(double majorRadius = 1.0, double minorRadius = 0.25);
Shape capsule(const Vec3& a = Vec3(0.0, -0.5, 0.0), const Vec3& b = Vec3(0.0, 0.5, 0.0), double radius = 0.25);
Shape cylinder(double radius = 0.5, double halfHeight = 0.5);
Shape plane(const Vec3& normal = Vec3(0.0, 1.0, 0.0), double offset = 0.0);
Shape boxFrame(const Vec3& halfExtents = Vec3(0.5), double thickness = 0.05);
Shape cappedTorus(double majorRadius = 1.0, double minorRadius = 0.25, double angleDegrees = 90.0);
Shape link(double halfLength = 0.3, double majorRadius = 0.4, double minorRadius = 0.1);
Shape infiniteCylinder(double radius = 0.5);
Shape roundedCylinder(double radius = 0.5, double rounding = 0.1, double halfHeight = 0.5);
Shape cone(double halfHeight = 0.5, double radius1 = 0.5, double radius2 = 0.0);
Shape roundCone(double radius1 = 0.5, double radius2 = 0.2, double height = 1.0);
Shape hexPrism(double radius = 0.5, double halfHeight = 0.5);
Shape triPrism(double radius = 0.5, double halfHeight = 0.5);
Shape pyramid(double height = 1.0);
Shape octahedron(double radius = 1.0);
Shape rhombus(double la = 0.6, double lb = 0.3, double halfHeight = 0.1, double rounding = 0.05);
Shape ellipsoid(const Vec3& radii = Vec3(1.0, 0.6, 0.4));
Shape gyroid(double period = 1.0, double thickness = 0.05);
Shape schwarzP(double period = 1.0, double thickness = 0.05);
Shape mandelbulb(double power = 8.0, int iterations = 8, double bailout = 2.0);
Shape menger(int iterations = 3, double halfSize = 1.0);
/// 2D shapes (xy plane), meant for extrude and revolve.
Shape circle(double radius = 0.5);
Shape rect(const glm::dvec2& halfExtents = glm::dvec2(0.5));
Shape polygon(const std::vector<glm::dvec2>& vertices);

// Combinators. The operators flatten a left operand of the same type that names no material,
// so a | b | c is one union of three children (the same program as union(union(a, b), c)).
Shape operator|(const Shape& a, const Shape& b);  ///< union
Shape operator&(const Shape& a, const Shape& b);  ///< intersection
Shape operator-(const Shape& a, const Shape& b);  ///< difference: a minus b
Shape operator^(const Shape& a, const Shape& b);  ///< xor
Shape unionOf(const std::vector<Shape>& children);
Shape intersectionOf(const std::vector<Shape>& children);
/// The first child minus the rest.
Shape differenceOf(const std::vector<Shape>& children);
Shape xorOf(const std::vector<Shape>& children);
Shape smoothUnion(const Shape& a, const Shape& b, double k = 0.1, BlendKind blend = BlendKind::Polynomial);
Shape smoothIntersection(const Shape& a, const Shape& b, double k = 0.1, BlendKind blend = BlendKind::Polynomial);
Shape smoothDifference(const Shape& a, const Shape& b, double k = 0.1, BlendKind blend = BlendKind::Polynomial);
Shape smoothUnion(const std::vector<Shape>& children, double k = 0.1, BlendKind blend = BlendKind::Polynomial);
Shape smoothIntersection(const std::vector<Shape>& children, double k = 0.1, BlendKind blend = BlendKind::Polynomial);
Shape smoothDifference(const std::vector<Shape>& children, double k = 0.1, BlendKind blend = BlendKind::Polynomial);
Shape chamferUnion(const Shape& a, const Shape& b, double radius = 0.1);
Shape chamferIntersection(const Shape& a, const Shape& b, double radius = 0.1);
Shape chamferDifference(const Shape& a, const Shape& b, double radius = 0.1);
Shape chamferUnion(const std::vector<Shape>& children, double radius = 0.1);
Shape chamferIntersection(const std::vector<Shape>& children, double radius = 0.1);
Shape chamferDifference(const std::vector<Shape>& children, double radius = 0.1);

/// What a scene holds besides its tree.
struct SceneOptions {
  /// Materials in table order (after "default"); materials defined on the shape and not listed
  /// here follow in the order the tree first names them.
  std::vector<Material> materials;
  std::optional<Aabb> bounds;
  std::optional<Camera> camera;
  std::string sourceName = "builder";  ///< prefixes error messages
};

/// The scene of `shape`: material names resolved to the scene's table, JSON paths set to the
/// nodes' places in writeScene's output ("/sdf/children/0/..."). Throws sdfkit::Error
/// (InvalidInput) for a material named but never defined, or defined twice differently.
Scene makeScene(const Shape& shape, const SceneOptions& options = {});

}  // namespace sdfkit::sdf
