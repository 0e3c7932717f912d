#pragma once
// The C++ builder for SDF trees, readable like the notes' GLSL:
//
//   using namespace sdfkit::sdf;
//   Shape s = (sphere(1.0) & box({0.75, 0.75, 0.75})) - cylinder(0.5, 2.0).rotate({1, 0, 0}, 90);
//   Scene scene = makeScene(s.material(Material{"red", {1, 0, 0}}));
//
// Every catalogue node of docs/scene-format.md is a function whose default arguments are the
// node table's defaults (sdf/node.h, e.g. `radius = Sphere{}.radius`); every transform and modifier is a method of Shape; combinators are the
// operators | (union), & (intersection), - (difference), ^ (xor) and the functions below for
// n-ary, smooth and chamfer variants. A Shape is a value: every call returns a new Shape and
// leaves its operands unchanged (copying a Shape copies its tree). Thread safety: like any
// value type (concurrent const use is safe).
//
// The builder lives in namespace sdfkit::sdf beside the model it builds. makeScene validates the
// result with the rules and messages of the JSON reader: a built scene is always one a scene
// file can hold, and its errors name the node's JSON path in writeScene's output.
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
  Shape repeat(const Vec3& spacing = Repeat{}.spacing, const std::optional<glm::ivec3>& limit = std::nullopt,
               bool mirrored = false) const;
  Shape polarRepeat(int count = PolarRepeat{}.count) const;
  Shape elongate(const Vec3& elongation) const;
  /// `k` radians per unit of y.
  Shape twist(double k = Twist{}.k) const;
  /// `k` radians per unit of x.
  Shape bend(double k = Bend{}.k) const;
  Shape round(double radius = Round{}.radius) const;
  Shape onion(double thickness = Onion{}.thickness) const;
  /// This 2D shape (xy plane) extruded along z.
  Shape extrude(double halfHeight = Extrude{}.halfHeight) const;
  /// This 2D shape (xy plane) revolved around the y axis.
  Shape revolve(double offset = Revolve{}.offset) const;
  /// Sine displacement f + A sin(w x) sin(w y) sin(w z).
  Shape displace(double amplitude = Displace{}.amplitude, double frequency = Displace{}.frequency) const;
  /// Noise displacement f + A fbm(w p).
  Shape displaceNoise(double amplitude = Displace{}.amplitude, double frequency = Displace{}.frequency,
                      int octaves = Displace{}.octaves, double lacunarity = Displace{}.lacunarity,
                      double gain = Displace{}.gain, int seed = Displace{}.seed) const;
  /// Domain warp: the child at p + A fbm3(w p).
  Shape warp(double amplitude = Warp{}.amplitude, double frequency = Warp{}.frequency, int octaves = Warp{}.octaves,
             double lacunarity = Warp{}.lacunarity, double gain = Warp{}.gain, int seed = Warp{}.seed) const;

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
Shape sphere(double radius = Sphere{}.radius);
Shape box(const Vec3& halfExtents = Box{}.halfExtents);
Shape roundBox(const Vec3& halfExtents = RoundBox{}.halfExtents, double radius = RoundBox{}.radius);
Shape torus(double majorRadius = Torus{}.majorRadius, double minorRadius = Torus{}.minorRadius);
Shape capsule(const Vec3& a = Capsule{}.a, const Vec3& b = Capsule{}.b, double radius = Capsule{}.radius);
Shape cylinder(double radius = Cylinder{}.radius, double halfHeight = Cylinder{}.halfHeight);
Shape plane(const Vec3& normal = Plane{}.normal, double offset = Plane{}.offset);
Shape boxFrame(const Vec3& halfExtents = BoxFrame{}.halfExtents, double thickness = BoxFrame{}.thickness);
Shape cappedTorus(double majorRadius = CappedTorus{}.majorRadius, double minorRadius = CappedTorus{}.minorRadius,
                  double angleDegrees = CappedTorus{}.angleDegrees);
Shape link(double halfLength = Link{}.halfLength, double majorRadius = Link{}.majorRadius,
           double minorRadius = Link{}.minorRadius);
Shape infiniteCylinder(double radius = InfiniteCylinder{}.radius);
Shape roundedCylinder(double radius = RoundedCylinder{}.radius, double rounding = RoundedCylinder{}.rounding,
                      double halfHeight = RoundedCylinder{}.halfHeight);
Shape cone(double halfHeight = Cone{}.halfHeight, double radius1 = Cone{}.radius1, double radius2 = Cone{}.radius2);
Shape roundCone(double radius1 = RoundCone{}.radius1, double radius2 = RoundCone{}.radius2,
                double height = RoundCone{}.height);
Shape hexPrism(double radius = HexPrism{}.radius, double halfHeight = HexPrism{}.halfHeight);
Shape triPrism(double radius = TriPrism{}.radius, double halfHeight = TriPrism{}.halfHeight);
Shape pyramid(double height = Pyramid{}.height);
Shape octahedron(double radius = Octahedron{}.radius);
Shape rhombus(double la = Rhombus{}.la, double lb = Rhombus{}.lb, double halfHeight = Rhombus{}.halfHeight,
              double rounding = Rhombus{}.rounding);
Shape ellipsoid(const Vec3& radii = Ellipsoid{}.radii);
Shape gyroid(double period = Gyroid{}.period, double thickness = Gyroid{}.thickness);
Shape schwarzP(double period = SchwarzP{}.period, double thickness = SchwarzP{}.thickness);
Shape mandelbulb(double power = Mandelbulb{}.power, int iterations = Mandelbulb{}.iterations,
                 double bailout = Mandelbulb{}.bailout);
Shape menger(int iterations = Menger{}.iterations, double halfSize = Menger{}.halfSize);
/// 2D shapes (xy plane), meant for extrude and revolve.
Shape circle(double radius = Circle{}.radius);
Shape rect(const glm::dvec2& halfExtents = Rect{}.halfExtents);
Shape polygon(const std::vector<glm::dvec2>& vertices);
/// A function given by code (sdf/custom.h), named `name` in scene files (names are unique per
/// scene: makeScene refuses two functions under one name), with the box holding its surface and
/// interior and its Lipschitz bound.
Shape custom(std::shared_ptr<const CustomFunction> function, const Aabb& bounds, double lipschitz = 1.0,
             std::string name = "custom");
/// A triangle mesh file (docs/mesh-nodes.md): exact distances, or its level set (voxelSize > 0).
/// makeScene reads the file through SceneOptions::files.
Shape meshFile(const std::string& path, MeshSign sign = MeshSign::Auto, double voxelSize = 0.0);
/// A level set file (.vdb); makeScene reads it through SceneOptions::files.
Shape gridFile(const std::string& path);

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
Shape smoothUnion(const Shape& a, const Shape& b, double k = SmoothBlend{}.k, BlendKind blend = SmoothBlend{}.blend);
Shape smoothIntersection(const Shape& a, const Shape& b, double k = SmoothBlend{}.k, BlendKind blend = SmoothBlend{}.blend);
Shape smoothDifference(const Shape& a, const Shape& b, double k = SmoothBlend{}.k, BlendKind blend = SmoothBlend{}.blend);
Shape smoothUnion(const std::vector<Shape>& children, double k = SmoothBlend{}.k, BlendKind blend = SmoothBlend{}.blend);
Shape smoothIntersection(const std::vector<Shape>& children, double k = SmoothBlend{}.k, BlendKind blend = SmoothBlend{}.blend);
Shape smoothDifference(const std::vector<Shape>& children, double k = SmoothBlend{}.k, BlendKind blend = SmoothBlend{}.blend);
Shape chamferUnion(const Shape& a, const Shape& b, double radius = Chamfer{}.radius);
Shape chamferIntersection(const Shape& a, const Shape& b, double radius = Chamfer{}.radius);
Shape chamferDifference(const Shape& a, const Shape& b, double radius = Chamfer{}.radius);
Shape chamferUnion(const std::vector<Shape>& children, double radius = Chamfer{}.radius);
Shape chamferIntersection(const std::vector<Shape>& children, double radius = Chamfer{}.radius);
Shape chamferDifference(const std::vector<Shape>& children, double radius = Chamfer{}.radius);

/// What a scene holds besides its tree.
struct SceneOptions {
  /// Materials in table order (after "default"); materials defined on the shape and not listed
  /// here follow in the order the tree first names them.
  std::vector<Material> materials;
  std::optional<Aabb> bounds;
  std::optional<Camera> camera;
  std::string sourceName = "builder";  ///< prefixes error messages
  /// Reads the files of mesh and grid nodes: sdfkit::fileResolver() (pipeline/pipeline.h);
  /// relative paths start from the working directory.
  FileResolver files;
};

/// The scene of `shape`: material names resolved to the scene's table, parameters validated and
/// JSON paths set by reading back writeScene's output (so the result equals the scene that file
/// holds). Throws sdfkit::Error(InvalidInput): "<sourceName>: <JSON path>: expected ..." for a bad
/// parameter, "builder: ..." for a material named but never defined, or defined twice differently.
Scene makeScene(const Shape& shape, const SceneOptions& options = {});

}  // namespace sdfkit::sdf
