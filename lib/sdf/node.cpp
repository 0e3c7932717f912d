#include "sdf/node.h"

namespace sdfkit::sdf {

static const char* const kTypeNames[] = {
    "sphere", "box", "round_box", "torus", "capsule", "cylinder", "plane", "gyroid", "schwarz_p",
    "box_frame", "capped_torus", "link", "infinite_cylinder", "rounded_cylinder", "cone", "round_cone",
    "hex_prism", "tri_prism", "pyramid", "octahedron", "rhombus", "ellipsoid", "mandelbulb", "menger",
    "circle", "rect", "polygon",
    "union", "intersection", "difference", "xor", "smooth_union", "smooth_intersection", "smooth_difference",
    "chamfer_union", "chamfer_intersection", "chamfer_difference",
    "translate", "rotate", "scale", "mirror", "repeat", "polar_repeat", "elongate", "twist", "bend", "round",
    "onion", "extrude", "revolve", "displace", "warp"};
static_assert(sizeof(kTypeNames) / sizeof(kTypeNames[0]) == static_cast<size_t>(NodeType::Warp) + 1,
              "one name per node type");

const char* typeName(NodeType type) { return kTypeNames[static_cast<int>(type)]; }

const char* const* allTypeNames(int* count) {
  *count = static_cast<int>(sizeof(kTypeNames) / sizeof(kTypeNames[0]));
  return kTypeNames;
}

bool isPrimitive(NodeType t) { return static_cast<int>(t) <= static_cast<int>(NodeType::Polygon); }
bool is2D(NodeType t) { return t == NodeType::Circle || t == NodeType::Rect || t == NodeType::Polygon; }
bool isCombinator(NodeType t) {
  return static_cast<int>(t) >= static_cast<int>(NodeType::Union) &&
         static_cast<int>(t) <= static_cast<int>(NodeType::ChamferDifference);
}
bool isTransform(NodeType t) { return static_cast<int>(t) >= static_cast<int>(NodeType::Translate); }

size_t countNodes(const Node& node) {
  size_t n = 1;
  for (const Node& c : node.children) n += countNodes(c);
  return n;
}

}  // namespace sdfkit::sdf
