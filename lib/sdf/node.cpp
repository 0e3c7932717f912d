#include "sdf/node.h"

#include <cstdio>

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

namespace sdfkit::sdf {
namespace {

constexpr size_t kTypeCount = std::variant_size_v<NodeParams>;

template <size_t... I>
constexpr std::array<const char*, kTypeCount> names(std::index_sequence<I...>) {
  return {std::variant_alternative_t<I, NodeParams>::kName...};
}
template <size_t... I>
constexpr std::array<const char*, kTypeCount> docs(std::index_sequence<I...>) {
  return {std::variant_alternative_t<I, NodeParams>::kDoc...};
}
template <size_t... I>
constexpr std::array<NodeKind, kTypeCount> kinds(std::index_sequence<I...>) {
  return {std::variant_alternative_t<I, NodeParams>::kKind...};
}

constexpr auto kNames = names(std::make_index_sequence<kTypeCount>());
constexpr auto kDocs = docs(std::make_index_sequence<kTypeCount>());
constexpr auto kKinds = kinds(std::make_index_sequence<kTypeCount>());

/// Collects every parameter of a node (active or not) with a function comparing it to the
/// parameter at the same place of another node of the same type.
struct FieldList {
  using Equal = bool (*)(const void*, const void*);
  std::vector<std::pair<const void*, Equal>> fields;
  template <class T, class Check>
  void operator()(const char*, const T& value, Check, bool = true) {
    fields.emplace_back(&value, [](const void* a, const void* b) {
      return *static_cast<const T*>(a) == *static_cast<const T*>(b);
    });
  }
};

template <class T>
bool sameParams(const T& a, const T& b) {
  FieldList fa, fb;
  T::fields(a, fa);
  T::fields(b, fb);
  for (size_t i = 0; i < fa.fields.size(); ++i)
    if (!fa.fields[i].second(fa.fields[i].first, fb.fields[i].first)) return false;
  return true;
}

// Rules between parameters (crossCheck). Types without rules take the template.
template <class T>
std::optional<Problem> rules(const T&) {
  return std::nullopt;
}

double smallest(const Vec3& v) { return std::min({v.x, v.y, v.z}); }

std::optional<Problem> rules(const RoundBox& n) {
  if (n.radius > smallest(n.halfExtents)) return Problem{"radius", "expected a radius no larger than the smallest half extent"};
  return std::nullopt;
}

std::optional<Problem> rules(const BoxFrame& n) {
  if (n.thickness > smallest(n.halfExtents))
    return Problem{"thickness", "expected a thickness no larger than the smallest half extent"};
  return std::nullopt;
}

std::optional<Problem> rules(const RoundedCylinder& n) {
  if (n.rounding > std::min(n.radius, n.halfHeight))
    return Problem{"rounding", "expected a rounding no larger than the radius and the half height"};
  return std::nullopt;
}

std::optional<Problem> rules(const Cone& n) {
  if (!(std::max(n.radius1, n.radius2) > 0.0)) return Problem{"radius1", "expected radius1 or radius2 to be positive"};
  return std::nullopt;
}

std::optional<Problem> rules(const RoundCone& n) {
  if (!(std::abs(n.radius1 - n.radius2) < n.height)) return Problem{"height", "expected a height larger than |radius1 - radius2|"};
  return std::nullopt;
}

std::optional<Problem> rules(const Plane& n) {
  if (!(glm::length(n.normal) > 1e-12)) return Problem{"normal", "expected a non-zero normal vector"};
  return std::nullopt;
}

std::optional<Problem> rules(const Polygon& n) {
  if (n.vertices.size() < 3 || n.vertices.size() > 256) return Problem{"vertices", "expected an array of 3 to 256 [x, y] points"};
  for (size_t i = 1; i < n.vertices.size(); ++i)
    if (n.vertices[i] == n.vertices[i - 1])
      return Problem{"vertices/" + std::to_string(i), "expected a point different from the previous one"};
  bool flat = true;  // every vertex on the line through the first two: no area to fill
  for (size_t i = 2; i < n.vertices.size() && flat; ++i) {
    const auto a = n.vertices[1] - n.vertices[0], b = n.vertices[i] - n.vertices[0];
    flat = a.x * b.y - a.y * b.x == 0.0;
  }
  if (flat) return Problem{"vertices", "expected a polygon of non-zero area; its vertices lie on one line"};
  return std::nullopt;
}

std::optional<Problem> rules(const Custom& n) {
  for (int a = 0; a < 3; ++a)
    if (!(n.min[a] < n.max[a])) return Problem{"max", "expected a box: every component of \"max\" larger than that of \"min\""};
  return std::nullopt;
}

std::optional<Problem> rules(const Rotate& n) {
  switch (n.form) {
    case Rotate::Form::AxisDegrees:
      if (!(glm::length(n.axis) > 1e-12)) return Problem{"axis", "expected a non-zero axis vector"};
      break;
    case Rotate::Form::Quaternion:
      if (!(glm::length(n.quaternion) > 1e-12)) return Problem{"quaternion", "expected a non-zero quaternion"};
      break;
    case Rotate::Form::Euler: break;
  }
  return std::nullopt;
}

// Factors outside this range make the transform's inverse overflow or lose all precision (and
// OpenVDB refuses them when sampling); a scene that needs more should scale its units instead.
constexpr double kMinScale = 1e-6, kMaxScale = 1e6;

std::optional<Problem> rules(const Scale& n) {
  const Vec3 f = n.factors();
  for (int a = 0; a < 3; ++a)
    if (!(f[a] >= kMinScale && f[a] <= kMaxScale)) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "expected a scale factor in [1e-06, 1e+06], got %g", f[a]);
      return Problem{n.perAxis ? "factor/" + std::to_string(a) : std::string("factor"), buf};
    }
  return std::nullopt;
}

std::optional<Problem> rules(const Mirror& n) {
  if (n.axes == 0 || n.axes > 7) return Problem{"axes", "expected a string of distinct axes from \"x\", \"y\", \"z\""};
  return std::nullopt;
}

}  // namespace

glm::dquat Rotate::rotation() const {
  switch (form) {
    case Form::AxisDegrees: return glm::angleAxis(glm::radians(degrees), axis / glm::length(axis));
    case Form::Quaternion: return quaternion / glm::length(quaternion);
    case Form::Euler: {
      Vec3 e = glm::radians(euler);
      return glm::angleAxis(e.z, Vec3(0, 0, 1)) * glm::angleAxis(e.y, Vec3(0, 1, 0)) * glm::angleAxis(e.x, Vec3(1, 0, 0));
    }
  }
  return glm::dquat(1.0, 0.0, 0.0, 0.0);
}

bool operator==(const Node& a, const Node& b) {
  if (a.params.index() != b.params.index() || a.material != b.material || a.children != b.children) return false;
  return std::visit(
      [&](const auto& pa) {
        using T = std::decay_t<decltype(pa)>;
        return sameParams(pa, std::get<T>(b.params));
      },
      a.params);
}

std::optional<Problem> crossCheck(const NodeParams& params) {
  return std::visit([](const auto& p) { return rules(p); }, params);
}

const char* typeName(NodeType type) { return kNames[static_cast<size_t>(type)]; }
const char* typeDoc(NodeType type) { return kDocs[static_cast<size_t>(type)]; }
NodeKind kindOf(NodeType type) { return kKinds[static_cast<size_t>(type)]; }

const char* const* allTypeNames(int* count) {
  *count = static_cast<int>(kTypeCount);
  return kNames.data();
}

bool isPrimitive(NodeType t) { return kindOf(t) == NodeKind::Primitive || kindOf(t) == NodeKind::Primitive2D; }
bool is2D(NodeType t) { return kindOf(t) == NodeKind::Primitive2D; }
bool isCombinator(NodeType t) { return kindOf(t) == NodeKind::Combinator; }
bool isTransform(NodeType t) { return kindOf(t) == NodeKind::Transform; }

size_t countNodes(const Node& node) {
  size_t n = 1;
  for (const Node& c : node.children) n += countNodes(c);
  return n;
}

}  // namespace sdfkit::sdf
