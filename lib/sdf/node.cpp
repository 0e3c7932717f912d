#include "sdf/node.h"

namespace sdfkit::sdf {

static const char* const kTypeNames[] = {
    "sphere", "box", "round_box", "torus", "capsule", "cylinder", "plane", "gyroid", "schwarz_p",
    "union", "intersection", "difference", "smooth_union", "smooth_intersection", "smooth_difference",
    "translate", "rotate", "scale", "mirror"};

const char* typeName(NodeType type) { return kTypeNames[static_cast<int>(type)]; }

const char* const* allTypeNames(int* count) {
  *count = static_cast<int>(sizeof(kTypeNames) / sizeof(kTypeNames[0]));
  return kTypeNames;
}

bool isPrimitive(NodeType t) { return static_cast<int>(t) <= static_cast<int>(NodeType::SchwarzP); }
bool isCombinator(NodeType t) {
  return static_cast<int>(t) >= static_cast<int>(NodeType::Union) &&
         static_cast<int>(t) <= static_cast<int>(NodeType::SmoothDifference);
}
bool isTransform(NodeType t) { return static_cast<int>(t) >= static_cast<int>(NodeType::Translate); }

size_t countNodes(const Node& node) {
  size_t n = 1;
  for (const Node& c : node.children) n += countNodes(c);
  return n;
}

}  // namespace sdfkit::sdf
