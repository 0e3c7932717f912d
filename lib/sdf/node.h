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
  // combinators (children)
  Union,
  Intersection,
  Difference,  ///< first minus the rest
  SmoothUnion,
  SmoothIntersection,
  SmoothDifference,
  // transforms and modifiers (one child)
  Translate,  ///< offset
  Rotate,     ///< rotation (from axis+degrees or quaternion)
  Scale,      ///< factor (uniform)
  Mirror,     ///< mirrorAxes bit mask: x=1, y=2, z=4; p.axis = |p.axis|
};

/// Type name as written in scene files ("sphere", "smooth_union", ...).
const char* typeName(NodeType type);
/// All type names, for suggestions.
const char* const* allTypeNames(int* count);
bool isPrimitive(NodeType type);
bool isCombinator(NodeType type);
bool isTransform(NodeType type);

/// One node of an SDF tree. Plain data: which fields matter depends on `type`
/// (see docs/scene-format.md); the rest keep their defaults.
struct Node {
  NodeType type = NodeType::Sphere;

  double radius = 1.0;        // sphere, round_box, capsule, cylinder
  double majorRadius = 1.0;   // torus
  double minorRadius = 0.25;  // torus
  double halfHeight = 0.5;    // cylinder
  Vec3 halfExtents{0.5};      // box, round_box
  Vec3 a{0.0, -0.5, 0.0};     // capsule
  Vec3 b{0.0, 0.5, 0.0};      // capsule
  Vec3 normal{0.0, 1.0, 0.0};  // plane (normalised when parsed)
  double planeOffset = 0.0;    // plane
  double period = 1.0;         // gyroid, schwarz_p: world size of one cell
  double thickness = 0.05;     // gyroid, schwarz_p: half thickness of the sheet
  double k = 0.1;              // smooth_* blend radius
  Vec3 offset{0.0};            // translate
  glm::dquat rotation{1.0, 0.0, 0.0, 0.0};  // rotate (w, x, y, z), unit
  double factor = 1.0;                      // scale
  unsigned mirrorAxes = 1;                  // mirror

  std::vector<Node> children;  ///< combinators: >= 1; transforms: exactly 1
  int material = -1;           ///< index into Scene::materials, or -1 to inherit
  std::string jsonPath;        ///< where the node was read from, for messages
};

/// Number of nodes in the tree.
size_t countNodes(const Node& node);

}  // namespace sdfkit::sdf
