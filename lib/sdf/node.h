#pragma once
// The SDF model: plain-data nodes. Nothing here evaluates anything; eval/ compiles a tree of
// Nodes into a flat program. Parameter names and formulas follow Inigo Quilez's distance-function
// reference (iquilezles.org/articles/distfunctions); docs/scene-format.md documents every node.
//
// Each node type is one small struct of its own parameters, with the documented defaults as
// member initialisers; a Node holds one of them (NodeParams, a std::variant whose alternative
// index is the NodeType) plus its children and material. The structs are the node table: each
// names its scene-file type (kName), its kind, a documentation line (kDoc), and lists its
// parameters in fields(): JSON name, member, validation check and, for parameters that exist
// only in some forms, whether the form has it. The JSON reader, the JSON writer and equality are
// driven by that list (sdf/scene_json.cpp, sdf/scene_write.cpp), so a parameter is declared once.
//
// Adding a node type: its struct here (in NodeType order, added to NodeParams), its cross-field
// rules (if any) in node.cpp, its lowering overload in eval/compile.cpp, a builder function (sdf/builder.h),
// and its docs line in docs/scene-format.md.
#include <glm/gtc/quaternion.hpp>

#include <optional>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include "core/math.h"
#include "sdf/custom.h"

namespace sdfkit::sdf {

enum class NodeType {
  // primitives (leaves), defined at the origin
  Sphere,
  Box,
  RoundBox,
  Torus,
  Capsule,
  Cylinder,
  Plane,
  Gyroid,
  SchwarzP,
  BoxFrame,
  CappedTorus,
  Link,
  InfiniteCylinder,
  RoundedCylinder,
  Cone,
  RoundCone,
  HexPrism,
  TriPrism,
  Pyramid,
  Octahedron,
  Rhombus,
  Ellipsoid,
  Mandelbulb,
  Menger,
  Circle,   ///< 2D
  Rect,     ///< 2D
  Polygon,  ///< 2D
  Custom,   ///< a function given by code (sdf/custom.h)
  MeshFile, ///< a triangle mesh read from a file (docs/mesh-nodes.md)
  GridFile, ///< a level set read from a .vdb file
  // combinators (children)
  Union,
  Intersection,
  Difference,  ///< first minus the rest
  Xor,
  SmoothUnion,
  SmoothIntersection,
  SmoothDifference,
  ChamferUnion,
  ChamferIntersection,
  ChamferDifference,
  // transforms and modifiers (one child)
  Translate,
  Rotate,
  Scale,
  Mirror,
  Repeat,
  PolarRepeat,
  Elongate,
  Twist,
  Bend,
  Round,
  Onion,
  Extrude,
  Revolve,
  Displace,
  Warp,
};

enum class NodeKind {
  Primitive,    ///< a 3D leaf at the origin
  Primitive2D,  ///< a leaf in the xy plane (for extrude and revolve)
  Combinator,   ///< "children": one or more
  Transform,    ///< "child": exactly one
};

enum class BlendKind { Polynomial, Exponential };
enum class Displacement { Sine, Noise };

/// Validation of one parameter (the checks column of the node table). The JSON reader applies
/// them with the messages of docs/scene-format.md ("<path>: expected a positive number, got -1").
namespace check {
struct Finite {};             ///< a finite number
struct Positive {};           ///< a number > 0
struct NonNegative {};        ///< a number >= 0
struct Range {                ///< a number in [lo, hi]
  double lo, hi;
};
struct IntRange {             ///< an integer in [lo, hi]
  int lo, hi;
};
struct Flag {};               ///< true or false
struct Vector {};             ///< three finite numbers [x, y, z]
struct PositiveVector {};     ///< three numbers > 0
struct NonNegativeVector {};  ///< three numbers >= 0
struct PositiveVector2 {};    ///< two numbers > 0 [x, y]
struct Choice {               ///< one of `names`, stored as the enum value of that index
  const char* const* names;
  int count;
};
struct Points2 {};     ///< required: 3 to 256 points [x, y], consecutive points distinct
struct CellLimit {};   ///< absent (infinite) or three integers >= 0
struct AxisSet {};     ///< a string of distinct axes from "x", "y", "z"; stored as a bit mask x=1, y=2, z=4
struct Quaternion {};  ///< four numbers [x, y, z, w]
struct FunctionName {};  ///< required: a non-empty string naming a custom function (sdf/custom.h)
struct FilePath {};      ///< required: a non-empty string, a file path (relative to the scene file's folder)
}  // namespace check

inline constexpr const char* kBlendNames[] = {"polynomial", "exponential"};
inline constexpr const char* kDisplacementNames[] = {"sine", "noise"};

// ---- primitives ----

struct Sphere {
  static constexpr const char* kName = "sphere";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "length(p) - radius (exact)";
  double radius = 1.0;
  template <class Self, class V> static void fields(Self& n, V& v) { v("radius", n.radius, check::Positive{}); }
};

struct Box {
  static constexpr const char* kName = "box";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "axis-aligned box of half extents (exact)";
  Vec3 halfExtents{0.5};
  template <class Self, class V> static void fields(Self& n, V& v) { v("half_extents", n.halfExtents, check::PositiveVector{}); }
};

struct RoundBox {
  static constexpr const char* kName = "round_box";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "box of outer half extents, edges rounded by radius <= the smallest half extent (exact)";
  Vec3 halfExtents{0.5};
  double radius = 0.1;
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("half_extents", n.halfExtents, check::PositiveVector{});
    v("radius", n.radius, check::NonNegative{});
  }
};

struct Torus {
  static constexpr const char* kName = "torus";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "torus in the xz plane (exact)";
  double majorRadius = 1.0;
  double minorRadius = 0.25;
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("major_radius", n.majorRadius, check::Positive{});
    v("minor_radius", n.minorRadius, check::Positive{});
  }
};

struct Capsule {
  static constexpr const char* kName = "capsule";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "distance to the segment ab minus radius (exact)";
  Vec3 a{0.0, -0.5, 0.0};
  Vec3 b{0.0, 0.5, 0.0};
  double radius = 0.25;
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("a", n.a, check::Vector{});
    v("b", n.b, check::Vector{});
    v("radius", n.radius, check::Positive{});
  }
};

struct Cylinder {
  static constexpr const char* kName = "cylinder";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "capped cylinder, axis y (exact)";
  double radius = 0.5;
  double halfHeight = 0.5;
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("radius", n.radius, check::Positive{});
    v("half_height", n.halfHeight, check::Positive{});
  }
};

struct Plane {
  static constexpr const char* kName = "plane";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "dot(p, n) + offset with n the normalised normal (exact, unbounded)";
  Vec3 normal{0.0, 1.0, 0.0};  ///< as given (non-zero); see unitNormal()
  double offset = 0.0;
  /// The normal divided by its length: the one the distance uses.
  Vec3 unitNormal() const { return normal / glm::length(normal); }
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("normal", n.normal, check::Vector{});
    v("offset", n.offset, check::Finite{});
  }
};

/// Triply periodic sheets: |g| / (sqrt(3) k) - thickness, k = 2 pi / period.
struct TriplyPeriodic {
  double period = 1.0;      ///< world size of one cell
  double thickness = 0.05;  ///< half thickness of the sheet
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("period", n.period, check::Positive{});
    v("thickness", n.thickness, check::Positive{});
  }
};
struct Gyroid : TriplyPeriodic {
  static constexpr const char* kName = "gyroid";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "thickened gyroid sheet (bound, unbounded)";
};
struct SchwarzP : TriplyPeriodic {
  static constexpr const char* kName = "schwarz_p";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "thickened Schwarz P sheet (bound, unbounded)";
};

struct BoxFrame {
  static constexpr const char* kName = "box_frame";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "the 12 edges of a box as bars of half width thickness (exact)";
  Vec3 halfExtents{0.5};
  double thickness = 0.05;
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("half_extents", n.halfExtents, check::PositiveVector{});
    v("thickness", n.thickness, check::Positive{});
  }
};

struct CappedTorus {
  static constexpr const char* kName = "capped_torus";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "arc of a torus in the xy plane around +y, half aperture angle in degrees (exact)";
  double majorRadius = 1.0;
  double minorRadius = 0.25;
  double angleDegrees = 90.0;
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("major_radius", n.majorRadius, check::Positive{});
    v("minor_radius", n.minorRadius, check::Positive{});
    v("angle", n.angleDegrees, check::Range{0.0, 180.0});
  }
};

struct Link {
  static constexpr const char* kName = "link";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "chain link: a torus in the xy plane stretched by half_length along y (exact)";
  double halfLength = 0.3;
  double majorRadius = 0.4;
  double minorRadius = 0.1;
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("half_length", n.halfLength, check::NonNegative{});
    v("major_radius", n.majorRadius, check::Positive{});
    v("minor_radius", n.minorRadius, check::Positive{});
  }
};

struct InfiniteCylinder {
  static constexpr const char* kName = "infinite_cylinder";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "length(p.xz) - radius, axis y (exact, unbounded in y)";
  double radius = 0.5;
  template <class Self, class V> static void fields(Self& n, V& v) { v("radius", n.radius, check::Positive{}); }
};

struct RoundedCylinder {
  static constexpr const char* kName = "rounded_cylinder";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "cylinder of outer radius and half height, edges rounded by rounding (exact)";
  double radius = 0.5;
  double rounding = 0.1;
  double halfHeight = 0.5;
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("radius", n.radius, check::Positive{});
    v("rounding", n.rounding, check::NonNegative{});
    v("half_height", n.halfHeight, check::Positive{});
  }
};

struct Cone {
  static constexpr const char* kName = "cone";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "capped cone, axis y, radius1 at the bottom, radius2 at the top (exact)";
  double halfHeight = 0.5;
  double radius1 = 0.5;  ///< bottom (y = -half_height)
  double radius2 = 0.0;  ///< top; 0 is a pointed cone
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("half_height", n.halfHeight, check::Positive{});
    v("radius1", n.radius1, check::NonNegative{});
    v("radius2", n.radius2, check::NonNegative{});
  }
};

struct RoundCone {
  static constexpr const char* kName = "round_cone";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "spheres of radius1 at the origin and radius2 at y = height and their tangent cone (exact)";
  double radius1 = 0.5;
  double radius2 = 0.2;
  double height = 1.0;
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("radius1", n.radius1, check::Positive{});
    v("radius2", n.radius2, check::Positive{});
    v("height", n.height, check::Positive{});
  }
};

/// Prisms along z.
struct Prism {
  double radius = 0.5;
  double halfHeight = 0.5;
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("radius", n.radius, check::Positive{});
    v("half_height", n.halfHeight, check::Positive{});
  }
};
struct HexPrism : Prism {
  static constexpr const char* kName = "hex_prism";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "hexagonal prism along z, radius = apothem (exact)";
};
struct TriPrism : Prism {
  static constexpr const char* kName = "tri_prism";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "triangular prism along z (bound)";
};

struct Pyramid {
  static constexpr const char* kName = "pyramid";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "unit square base at y = 0, apex at y = height (exact)";
  double height = 1.0;
  template <class Self, class V> static void fields(Self& n, V& v) { v("height", n.height, check::Positive{}); }
};

struct Octahedron {
  static constexpr const char* kName = "octahedron";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "regular octahedron of vertex distance radius (exact)";
  double radius = 1.0;
  template <class Self, class V> static void fields(Self& n, V& v) { v("radius", n.radius, check::Positive{}); }
};

struct Rhombus {
  static constexpr const char* kName = "rhombus";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "rounded rhombus, half diagonals la (x) and lb (z), thickness 2 half_height (exact)";
  double la = 0.6;
  double lb = 0.3;
  double halfHeight = 0.1;
  double rounding = 0.05;
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("la", n.la, check::Positive{});
    v("lb", n.lb, check::Positive{});
    v("half_height", n.halfHeight, check::Positive{});
    v("rounding", n.rounding, check::NonNegative{});
  }
};

struct Ellipsoid {
  static constexpr const char* kName = "ellipsoid";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "(length(p / radii) - 1) min(radii) (bound)";
  Vec3 radii{1.0, 0.6, 0.4};
  template <class Self, class V> static void fields(Self& n, V& v) { v("radii", n.radii, check::PositiveVector{}); }
};

struct Mandelbulb {
  static constexpr const char* kName = "mandelbulb";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "Mandelbulb distance estimator (bound outside)";
  double power = 8.0;
  int iterations = 8;
  double bailout = 2.0;
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("power", n.power, check::Range{2.0, 16.0});
    v("iterations", n.iterations, check::IntRange{1, 64});
    v("bailout", n.bailout, check::Range{1.5, 1e6});
  }
};

struct Menger {
  static constexpr const char* kName = "menger";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc = "Menger sponge: a box of half_size minus iterations levels of crosses (bound)";
  int iterations = 3;
  double halfSize = 1.0;
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("iterations", n.iterations, check::IntRange{0, 8});
    v("half_size", n.halfSize, check::Positive{});
  }
};

struct Circle {
  static constexpr const char* kName = "circle";
  static constexpr NodeKind kKind = NodeKind::Primitive2D;
  static constexpr const char* kDoc = "2D: length(p.xy) - radius (exact)";
  double radius = 0.5;
  template <class Self, class V> static void fields(Self& n, V& v) { v("radius", n.radius, check::Positive{}); }
};

struct Rect {
  static constexpr const char* kName = "rect";
  static constexpr NodeKind kKind = NodeKind::Primitive2D;
  static constexpr const char* kDoc = "2D box of half extents [x, y] (exact)";
  glm::dvec2 halfExtents{0.5, 0.5};
  template <class Self, class V> static void fields(Self& n, V& v) { v("half_extents", n.halfExtents, check::PositiveVector2{}); }
};

struct Polygon {
  static constexpr const char* kName = "polygon";
  static constexpr NodeKind kKind = NodeKind::Primitive2D;
  static constexpr const char* kDoc = "2D polygon of 3 to 256 vertices, closed automatically (exact)";
  std::vector<glm::dvec2> vertices;
  template <class Self, class V> static void fields(Self& n, V& v) { v("vertices", n.vertices, check::Points2{}); }
};

/// A function given by code (sdf/custom.h): the reader resolves `function` to an implementation.
/// Not an exact distance in general; the declared box and Lipschitz bound are trusted.
struct Custom {
  static constexpr const char* kName = "custom";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc =
      "a function given by code, e.g. Python's sdfkit.custom (bound; its box and Lipschitz constant are trusted)";
  std::string function;
  Vec3 min{-1.0};
  Vec3 max{1.0};
  double lipschitz = 1.0;
  std::shared_ptr<const CustomFunction> impl;  ///< set by the reader's resolver; not compared
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("function", n.function, check::FunctionName{});
    v("min", n.min, check::Vector{});
    v("max", n.max, check::Vector{});
    v("lipschitz", n.lipschitz, check::Positive{});
  }
};

/// How a mesh node decides inside from outside (docs/mesh-nodes.md).
enum class MeshSign {
  Auto,          ///< pseudonormals for closed, 2-manifold, oriented, intersection-free meshes, else winding
  Pseudonormal,  ///< angle-weighted pseudonormal at the closest point (exact for closed manifold meshes)
  Winding,       ///< generalised winding number >= 1/2 (robust to holes, non-manifold parts, self-intersections)
};
inline constexpr const char* kMeshSignNames[] = {"auto", "pseudonormal", "winding"};

/// A triangle mesh read from a file: the exact signed distance to its triangles, or (voxel_size >
/// 0) the level set sampled from it. The reader's file resolver reads the file (sdf/scene.h).
struct MeshFile {
  static constexpr const char* kName = "mesh";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc =
      "a triangle mesh file (.off .obj .ply .stl .glb .gltf): exact distance to its triangles, or its level set "
      "(voxel_size > 0)";
  std::string path;
  MeshSign sign = MeshSign::Auto;
  double voxelSize = 0.0;  ///< 0: exact distances (AABB tree); > 0: a level set of this voxel size
  double halfWidth = 3.0;  ///< the level set's narrow band, voxels
  std::shared_ptr<const FileField> resolved;  ///< set by the reader's file resolver; not compared
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("path", n.path, check::FilePath{});
    v("sign", n.sign, check::Choice{kMeshSignNames, 3});
    v("voxel_size", n.voxelSize, check::NonNegative{});
    v("half_width", n.halfWidth, check::Range{1.0, 64.0});
  }
};

/// A narrow-band level set read from a .vdb file: trilinear inside its band, a conservative
/// lower bound of the distance outside it.
struct GridFile {
  static constexpr const char* kName = "grid";
  static constexpr NodeKind kKind = NodeKind::Primitive;
  static constexpr const char* kDoc =
      "a level set file (.vdb): interpolated in its band, a lower bound of the distance outside";
  std::string path;
  std::shared_ptr<const FileField> resolved;  ///< set by the reader's file resolver; not compared
  template <class Self, class V> static void fields(Self& n, V& v) { v("path", n.path, check::FilePath{}); }
};

// ---- combinators ----

struct Plain {
  template <class Self, class V> static void fields(Self&, V&) {}
};
struct Union : Plain {
  static constexpr const char* kName = "union";
  static constexpr NodeKind kKind = NodeKind::Combinator;
  static constexpr const char* kDoc = "min(a, b, ...)";
};
struct Intersection : Plain {
  static constexpr const char* kName = "intersection";
  static constexpr NodeKind kKind = NodeKind::Combinator;
  static constexpr const char* kDoc = "max(a, b, ...)";
};
struct Difference : Plain {
  static constexpr const char* kName = "difference";
  static constexpr NodeKind kKind = NodeKind::Combinator;
  static constexpr const char* kDoc = "max(a, -b, -c, ...): the first child minus the rest";
};
struct Xor : Plain {
  static constexpr const char* kName = "xor";
  static constexpr NodeKind kKind = NodeKind::Combinator;
  static constexpr const char* kDoc = "max(min(a, b), -max(a, b))";
};

/// Smooth blends of radius k (world units).
struct SmoothBlend {
  double k = 0.1;
  BlendKind blend = BlendKind::Polynomial;
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("k", n.k, check::Positive{});
    v("blend", n.blend, check::Choice{kBlendNames, 2});
  }
};
struct SmoothUnion : SmoothBlend {
  static constexpr const char* kName = "smooth_union";
  static constexpr NodeKind kKind = NodeKind::Combinator;
  static constexpr const char* kDoc = "smin(a, b, ...), polynomial or exponential";
};
struct SmoothIntersection : SmoothBlend {
  static constexpr const char* kName = "smooth_intersection";
  static constexpr NodeKind kKind = NodeKind::Combinator;
  static constexpr const char* kDoc = "-smin(-a, -b, ...)";
};
struct SmoothDifference : SmoothBlend {
  static constexpr const char* kName = "smooth_difference";
  static constexpr NodeKind kKind = NodeKind::Combinator;
  static constexpr const char* kDoc = "-smin(-a, b, ...)";
};

/// 45-degree chamfers of size radius.
struct Chamfer {
  double radius = 0.1;
  template <class Self, class V> static void fields(Self& n, V& v) { v("radius", n.radius, check::Positive{}); }
};
struct ChamferUnion : Chamfer {
  static constexpr const char* kName = "chamfer_union";
  static constexpr NodeKind kKind = NodeKind::Combinator;
  static constexpr const char* kDoc = "min(min(a, b), (a + b - r) sqrt(1/2))";
};
struct ChamferIntersection : Chamfer {
  static constexpr const char* kName = "chamfer_intersection";
  static constexpr NodeKind kKind = NodeKind::Combinator;
  static constexpr const char* kDoc = "max(max(a, b), (a + b + r) sqrt(1/2))";
};
struct ChamferDifference : Chamfer {
  static constexpr const char* kName = "chamfer_difference";
  static constexpr NodeKind kKind = NodeKind::Combinator;
  static constexpr const char* kDoc = "chamfer_intersection of a and -b";
};

// ---- transforms and modifiers ----

struct Translate {
  static constexpr const char* kName = "translate";
  static constexpr NodeKind kKind = NodeKind::Transform;
  static constexpr const char* kDoc = "f(p - offset)";
  Vec3 offset{0.0};
  template <class Self, class V> static void fields(Self& n, V& v) { v("offset", n.offset, check::Vector{}); }
};

/// A rotation as it was given: an axis and an angle, a quaternion, or Euler angles.
struct Rotate {
  static constexpr const char* kName = "rotate";
  static constexpr NodeKind kKind = NodeKind::Transform;
  static constexpr const char* kDoc = "rotates the child (axis and degrees, quaternion [x, y, z, w], or euler [x, y, z] degrees)";
  enum class Form { AxisDegrees, Quaternion, Euler };
  Form form = Form::AxisDegrees;
  Vec3 axis{0.0, 1.0, 0.0};                 ///< AxisDegrees: non-zero, normalised when used
  double degrees = 0.0;                     ///< AxisDegrees: right-hand rule
  glm::dquat quaternion{1.0, 0.0, 0.0, 0.0};  ///< Quaternion (w, x, y, z): non-zero, normalised when used
  Vec3 euler{0.0};                          ///< Euler: degrees about x, then y, then z (R = Rz Ry Rx)
  /// The unit quaternion of this rotation.
  glm::dquat rotation() const;
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("axis", n.axis, check::Vector{}, n.form == Form::AxisDegrees);
    v("degrees", n.degrees, check::Finite{}, n.form == Form::AxisDegrees);
    v("quaternion", n.quaternion, check::Quaternion{}, n.form == Form::Quaternion);
    v("euler", n.euler, check::Vector{}, n.form == Form::Euler);
  }
};

/// Uniform factor * f(p / factor), or per axis f(p / s) min(s).
struct Scale {
  static constexpr const char* kName = "scale";
  static constexpr NodeKind kKind = NodeKind::Transform;
  static constexpr const char* kDoc = "uniform (factor) or per-axis (factor [sx, sy, sz]) scale";
  double factor = 1.0;             ///< uniform factor, when perAxis is empty
  std::optional<Vec3> perAxis;     ///< per-axis factors (written "factor": [sx, sy, sz])
  /// The factor on each axis.
  Vec3 factors() const { return perAxis ? *perAxis : Vec3(factor); }
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("factor", n.factor, check::Positive{}, !n.perAxis.has_value());
    v("factor", n.perAxis, check::PositiveVector{}, n.perAxis.has_value());
  }
};

struct Mirror {
  static constexpr const char* kName = "mirror";
  static constexpr NodeKind kKind = NodeKind::Transform;
  static constexpr const char* kDoc = "p.axis = |p.axis| for each axis in the string";
  unsigned axes = 1;  ///< bit mask: x = 1, y = 2, z = 4
  template <class Self, class V> static void fields(Self& n, V& v) { v("axes", n.axes, check::AxisSet{}); }
};

struct Repeat {
  static constexpr const char* kName = "repeat";
  static constexpr NodeKind kKind = NodeKind::Transform;
  static constexpr const char* kDoc = "domain repetition p - s round(p / s), optionally limited or mirrored";
  Vec3 spacing{1.0};
  std::optional<glm::ivec3> limit;  ///< cells each side per axis (0: not repeated); empty: infinite
  bool mirrored = false;
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("spacing", n.spacing, check::PositiveVector{});
    v("limit", n.limit, check::CellLimit{});
    v("mirrored", n.mirrored, check::Flag{});
  }
};

struct PolarRepeat {
  static constexpr const char* kName = "polar_repeat";
  static constexpr NodeKind kKind = NodeKind::Transform;
  static constexpr const char* kDoc = "count copies around the y axis (dihedral fold)";
  int count = 6;
  template <class Self, class V> static void fields(Self& n, V& v) { v("count", n.count, check::IntRange{1, 1024}); }
};

struct Elongate {
  static constexpr const char* kName = "elongate";
  static constexpr NodeKind kKind = NodeKind::Transform;
  static constexpr const char* kDoc = "f(p - clamp(p, -h, h))";
  Vec3 elongation{0.0};
  template <class Self, class V> static void fields(Self& n, V& v) { v("elongation", n.elongation, check::NonNegativeVector{}); }
};

/// Space deformations of rate k radians per unit.
struct Deform {
  double k = 1.0;
  template <class Self, class V> static void fields(Self& n, V& v) { v("k", n.k, check::Finite{}); }
};
struct Twist : Deform {
  static constexpr const char* kName = "twist";
  static constexpr NodeKind kKind = NodeKind::Transform;
  static constexpr const char* kDoc = "the child at (Rot(k y) p.xz, p.y)";
};
struct Bend : Deform {
  static constexpr const char* kName = "bend";
  static constexpr NodeKind kKind = NodeKind::Transform;
  static constexpr const char* kDoc = "the child at (Rot(k x) p.xy, p.z)";
};

struct Round {
  static constexpr const char* kName = "round";
  static constexpr NodeKind kKind = NodeKind::Transform;
  static constexpr const char* kDoc = "f - radius";
  double radius = 0.1;
  template <class Self, class V> static void fields(Self& n, V& v) { v("radius", n.radius, check::NonNegative{}); }
};

struct Onion {
  static constexpr const char* kName = "onion";
  static constexpr NodeKind kKind = NodeKind::Transform;
  static constexpr const char* kDoc = "|f| - thickness";
  double thickness = 0.05;
  template <class Self, class V> static void fields(Self& n, V& v) { v("thickness", n.thickness, check::Positive{}); }
};

struct Extrude {
  static constexpr const char* kName = "extrude";
  static constexpr NodeKind kKind = NodeKind::Transform;
  static constexpr const char* kDoc = "the 2D child extruded along z by half_height";
  double halfHeight = 0.5;
  template <class Self, class V> static void fields(Self& n, V& v) { v("half_height", n.halfHeight, check::Positive{}); }
};

struct Revolve {
  static constexpr const char* kName = "revolve";
  static constexpr NodeKind kKind = NodeKind::Transform;
  static constexpr const char* kDoc = "the 2D child at (length(p.xz) - offset, p.y)";
  double offset = 0.0;
  template <class Self, class V> static void fields(Self& n, V& v) { v("offset", n.offset, check::NonNegative{}); }
};

struct Displace {
  static constexpr const char* kName = "displace";
  static constexpr NodeKind kKind = NodeKind::Transform;
  static constexpr const char* kDoc = "f + A sin(w x) sin(w y) sin(w z), or f + A fbm(w p)";
  Displacement kind = Displacement::Sine;
  double amplitude = 0.1;
  double frequency = 5.0;
  int octaves = 1;          ///< noise only
  double lacunarity = 2.0;  ///< noise only
  double gain = 0.5;        ///< noise only
  int seed = 0;             ///< noise only
  // (the reader sets kind first, so the later members see the kind that was read)
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("kind", n.kind, check::Choice{kDisplacementNames, 2});
    v("amplitude", n.amplitude, check::NonNegative{});
    v("frequency", n.frequency, check::Positive{});
    v("octaves", n.octaves, check::IntRange{1, 12}, n.kind == Displacement::Noise);
    v("lacunarity", n.lacunarity, check::Range{1.0, 4.0}, n.kind == Displacement::Noise);
    v("gain", n.gain, check::Range{0.0, 1.0}, n.kind == Displacement::Noise);
    v("seed", n.seed, check::IntRange{0, 1000000}, n.kind == Displacement::Noise);
  }
};

struct Warp {
  static constexpr const char* kName = "warp";
  static constexpr NodeKind kKind = NodeKind::Transform;
  static constexpr const char* kDoc = "the child at p + A fbm3(w p)";
  double amplitude = 0.1;
  double frequency = 2.0;
  int octaves = 1;
  double lacunarity = 2.0;
  double gain = 0.5;
  int seed = 0;
  template <class Self, class V> static void fields(Self& n, V& v) {
    v("amplitude", n.amplitude, check::NonNegative{});
    v("frequency", n.frequency, check::Positive{});
    v("octaves", n.octaves, check::IntRange{1, 12});
    v("lacunarity", n.lacunarity, check::Range{1.0, 4.0});
    v("gain", n.gain, check::Range{0.0, 1.0});
    v("seed", n.seed, check::IntRange{0, 1000000});
  }
};

/// The parameters of one node; the alternative index is the NodeType.
using NodeParams = std::variant<Sphere, Box, RoundBox, Torus, Capsule, Cylinder, Plane, Gyroid, SchwarzP, BoxFrame,
                                CappedTorus, Link, InfiniteCylinder, RoundedCylinder, Cone, RoundCone, HexPrism,
                                TriPrism, Pyramid, Octahedron, Rhombus, Ellipsoid, Mandelbulb, Menger, Circle, Rect,
                                Polygon, Custom, MeshFile, GridFile, Union, Intersection, Difference, Xor, SmoothUnion, SmoothIntersection,
                                SmoothDifference, ChamferUnion, ChamferIntersection, ChamferDifference, Translate,
                                Rotate, Scale, Mirror, Repeat, PolarRepeat, Elongate, Twist, Bend, Round, Onion,
                                Extrude, Revolve, Displace, Warp>;
static_assert(std::variant_size_v<NodeParams> == static_cast<size_t>(NodeType::Warp) + 1, "one struct per node type");

/// One node of an SDF tree. Plain data.
struct Node {
  NodeParams params;
  std::vector<Node> children;  ///< combinators: >= 1; transforms: exactly 1; primitives: none
  int material = -1;           ///< index into Scene::materials, or -1 to inherit
  std::string jsonPath;        ///< where the node was read from, for messages

  Node() = default;
  Node(NodeParams p, std::vector<Node> c = {}) : params(std::move(p)), children(std::move(c)) {}

  NodeType type() const { return static_cast<NodeType>(params.index()); }
  /// The parameters as T: the node's own struct or a base it shares with other types
  /// (e.g. SmoothBlend for the three smooth combinators); null when they are not a T.
  template <class T>
  const T* tryAs() const {
    const T* out = nullptr;
    std::visit(
        [&](const auto& p) {
          if constexpr (std::is_base_of_v<T, std::decay_t<decltype(p)>>) out = &p;
        },
        params);
    return out;
  }
  /// As tryAs, but throws std::bad_variant_access when the parameters are not a T.
  template <class T>
  const T& as() const {
    if (const T* p = tryAs<T>()) return *p;
    throw std::bad_variant_access();
  }
};

/// Same type, parameters, material and children (jsonPath, the provenance, is not compared).
bool operator==(const Node& a, const Node& b);
inline bool operator!=(const Node& a, const Node& b) { return !(a == b); }

/// Type name as written in scene files ("sphere", "smooth_union", ...).
const char* typeName(NodeType type);
/// All type names, in NodeType order.
const char* const* allTypeNames(int* count);
/// One documentation line per type (the table's kDoc).
const char* typeDoc(NodeType type);
NodeKind kindOf(NodeType type);
bool isPrimitive(NodeType type);  ///< 3D and 2D leaves
bool is2D(NodeType type);
bool isCombinator(NodeType type);
bool isTransform(NodeType type);

/// A rule between parameters of one node that the per-parameter checks cannot state (e.g. a
/// round_box radius no larger than its smallest half extent): the offending member (a JSON
/// path relative to the node, e.g. "radius" or "vertices/3") and what was expected.
struct Problem {
  std::string member;
  std::string expected;
};
/// The first broken rule of `params`, if any. The reader reports it as
/// "<source>: <node path>/<member>: <expected>".
std::optional<Problem> crossCheck(const NodeParams& params);

/// Number of nodes in the tree.
size_t countNodes(const Node& node);

}  // namespace sdfkit::sdf
