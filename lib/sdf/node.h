#pragma once
// The SDF model: plain-data nodes. Nothing here evaluates anything; eval/ compiles a
// tree of Nodes into a flat program. Parameter names and formulas follow Inigo Quilez's
// distance-function reference (iquilezles.org/articles/distfunctions).
#include <glm/gtc/quaternion.hpp>

#include <string>
#include <vector>

#include "core/math.h"

namespace sdfkit::sdf {

enum class NodeType {
  // primitives (leaves), defined at the origin
  Sphere,    ///< radius
  Box,       ///< half_extents
  RoundBox,  ///< half_extents (outer), radius (edge rounding)
  Torus,     ///< major_radius, minor_radius; in the xz plane
  Capsule,   ///< a, b, radius
  Cylinder,  ///< radius, half_height; capped, axis y
  Plane,     ///< normal (unit), offset: f = dot(p, n) + offset
  Gyroid,    ///< period, thickness: thickened gyroid sheet (triply periodic, unbounded)
  SchwarzP,  ///< period, thickness: thickened Schwarz P sheet (triply periodic, unbounded)
  BoxFrame,          ///< half_extents, thickness
  CappedTorus,       ///< major_radius, minor_radius, angle (half aperture, degrees); xy plane
  Link,              ///< half_length, major_radius, minor_radius
  InfiniteCylinder,  ///< radius; axis y
  RoundedCylinder,   ///< radius, rounding, half_height
  Cone,              ///< half_height, radius_bottom (radius1), radius_top (radius2); capped, axis y
  RoundCone,         ///< radius1 (bottom sphere at origin), radius2 (top sphere at y = height), height
  HexPrism,          ///< radius (apothem), half_height; axis z
  TriPrism,          ///< radius (size), half_height; axis z
  Pyramid,           ///< height; unit square base at y = 0
  Octahedron,        ///< radius
  Rhombus,           ///< la, lb (half diagonals along x, z), half_height (y), rounding
  Ellipsoid,         ///< radii
  Mandelbulb,        ///< power, iterations, bailout
  Menger,            ///< iterations, half_size
  Circle,            ///< 2D, radius: in the xy plane (an infinite prism along z when used in 3D)
  Rect,              ///< 2D, half_extents (x, y)
  Polygon,           ///< 2D, vertices [[x, y], ...]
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
  Translate,  ///< offset
  Rotate,     ///< rotation (from axis+degrees, Euler angles or quaternion)
  Scale,      ///< factor (uniform) or scale3 (non-uniform)
  Mirror,     ///< mirrorAxes bit mask: x=1, y=2, z=4; p.axis = |p.axis|
  Repeat,         ///< spacing, limit (optional), mirrored
  PolarRepeat,    ///< count: around the y axis
  Elongate,       ///< elongation (half lengths)
  Twist,          ///< k: radians per unit along y
  Bend,           ///< k: radians per unit along x
  Round,          ///< radius: dilate
  Onion,          ///< thickness: shell
  Extrude,        ///< half_height: 2D child in xy, extruded along z
  Revolve,        ///< offset_radius: 2D child in xy revolved around y
  Displace,       ///< displacement (sine|noise), amplitude, frequency, octaves, lacunarity, gain, seed
  Warp,           ///< amplitude, frequency, octaves, lacunarity, gain, seed: child(p + A fbm3(w p))
};

/// Type name as written in scene files ("sphere", "smooth_union", ...).
const char* typeName(NodeType type);
/// All type names, for suggestions.
const char* const* allTypeNames(int* count);
bool isPrimitive(NodeType type);
bool is2D(NodeType type);
bool isCombinator(NodeType type);
bool isTransform(NodeType type);

enum class BlendKind { Polynomial, Exponential };
enum class Displacement { Sine, Noise };

/// One node of an SDF tree. Plain data: which fields matter depends on `type`
/// (see docs/scene-format.md); the rest keep their defaults.
struct Node {
  NodeType type = NodeType::Sphere;

  double radius = 1.0;        // sphere, round_box, capsule, cylinder, ...
  double radius2 = 0.5;       // cone (top), round_cone (top)
  double majorRadius = 1.0;   // torus, capped_torus, link
  double minorRadius = 0.25;  // torus, capped_torus, link
  double halfHeight = 0.5;    // cylinder, cone, prisms, rhombus, extrude; round_cone: height
  double angleDegrees = 90.0;  // capped_torus half aperture
  double rounding = 0.1;       // rounded_cylinder, rhombus
  Vec3 halfExtents{0.5};      // box, round_box, box_frame; rect (x, y); ellipsoid radii; rhombus (la, lb)
  Vec3 a{0.0, -0.5, 0.0};     // capsule
  Vec3 b{0.0, 0.5, 0.0};      // capsule
  Vec3 normal{0.0, 1.0, 0.0};  // plane (normalised when parsed)
  double planeOffset = 0.0;    // plane
  double period = 1.0;         // gyroid, schwarz_p: world size of one cell
  double thickness = 0.05;     // gyroid, schwarz_p: half thickness of the sheet; box_frame; onion
  std::vector<glm::dvec2> vertices;  // polygon
  double power = 8.0;          // mandelbulb
  int iterations = 8;          // mandelbulb, menger
  double bailout = 2.0;        // mandelbulb
  double k = 0.1;              // smooth_* blend radius, chamfer size; twist, bend rate
  BlendKind blend = BlendKind::Polynomial;
  Vec3 offset{0.0};            // translate
  glm::dquat rotation{1.0, 0.0, 0.0, 0.0};  // rotate (w, x, y, z), unit
  double factor = 1.0;                      // scale (uniform)
  Vec3 scale3{1.0};                         // scale (non-uniform; all equal to factor when uniform)
  unsigned mirrorAxes = 1;                  // mirror
  Vec3 spacing{1.0};                        // repeat
  Vec3 limit{-1.0};                         // repeat: cells each side per axis, < 0 = unlimited
  bool mirrored = false;                    // repeat
  int count = 6;                            // polar_repeat
  Vec3 elongation{0.0};                     // elongate
  Displacement displacement = Displacement::Sine;  // displace
  double amplitude = 0.1;                   // displace, warp
  double frequency = 5.0;                   // displace, warp
  int octaves = 1;                          // displace (noise), warp
  double lacunarity = 2.0;                  // fbm
  double gain = 0.5;                        // fbm
  int seed = 0;                             // noise

  std::vector<Node> children;  ///< combinators: >= 1; transforms: exactly 1
  int material = -1;           ///< index into Scene::materials, or -1 to inherit
  std::string jsonPath;        ///< where the node was read from, for messages
};

/// Number of nodes in the tree.
size_t countNodes(const Node& node);

}  // namespace sdfkit::sdf
