// Scene file writer: Scene -> JSON text that parseScene reads back to the same scene (the same
// nodes, bit for bit, so the same program). Node members come from the node table (each
// parameter struct's fields(), sdf/node.h): one writer per (member type, check), no case per node.
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "core/error.h"
#include "sdf/scene_write.h"

namespace sdfkit::sdf {
namespace {

using Json = nlohmann::ordered_json;

Json vec(const Vec3& v) { return Json::array({v.x, v.y, v.z}); }

// One writer per (member type, check).
Json value(double x, check::Finite) { return x; }
Json value(double x, check::Positive) { return x; }
Json value(double x, check::NonNegative) { return x; }
Json value(double x, check::Range) { return x; }
Json value(int x, check::IntRange) { return x; }
Json value(bool x, check::Flag) { return x; }
Json value(const Vec3& v, check::Vector) { return vec(v); }
Json value(const Vec3& v, check::PositiveVector) { return vec(v); }
Json value(const std::optional<Vec3>& v, check::PositiveVector) { return vec(*v); }
Json value(const Vec3& v, check::NonNegativeVector) { return vec(v); }
Json value(const glm::dvec2& v, check::PositiveVector2) { return Json::array({v.x, v.y}); }
template <class E>
Json value(E e, check::Choice c) {
  return c.names[static_cast<int>(e)];
}
Json value(const std::vector<glm::dvec2>& points, check::Points2) {
  Json a = Json::array();
  for (const glm::dvec2& p : points) a.push_back(Json::array({p.x, p.y}));
  return a;
}
Json value(const std::optional<glm::ivec3>& l, check::CellLimit) { return Json::array({l->x, l->y, l->z}); }
Json value(unsigned axes, check::AxisSet) {
  std::string s;
  for (int a = 0; a < 3; ++a)
    if (axes & (1u << a)) s += "xyz"[a];
  return s;
}
Json value(const glm::dquat& q, check::Quaternion) { return Json::array({q.x, q.y, q.z, q.w}); }
Json value(const std::string& name, check::FunctionName) { return name; }
Json value(const std::string& path, check::FilePath) { return path; }

template <class T>
bool present(const T&) {
  return true;
}
template <class T>
bool present(const std::optional<T>& v) {
  return v.has_value();
}

Json nodeJson(const Node& n, const std::vector<Material>& materials) {
  Json j;
  j["type"] = typeName(n.type());
  if (n.material >= 0) {
    if (n.material >= static_cast<int>(materials.size()) || n.material == kDefaultMaterial)
      throw Error(ErrorKind::InvalidInput, (n.jsonPath.empty() ? std::string("/") : n.jsonPath) +
                                               ": material index " + std::to_string(n.material) +
                                               " has no named entry in the material table");
    j["material"] = materials[static_cast<size_t>(n.material)].name;
  }
  std::visit(
      [&](const auto& p) {
        using T = std::decay_t<decltype(p)>;
        auto write = [&](const char* key, const auto& member, auto chk, bool active = true) {
          if (active && present(member)) j[key] = value(member, chk);
        };
        T::fields(p, write);
      },
      n.params);
  if (isCombinator(n.type())) {
    Json children = Json::array();
    for (const Node& c : n.children) children.push_back(nodeJson(c, materials));
    j["children"] = children;
  } else if (isTransform(n.type()) && !n.children.empty()) {
    j["child"] = nodeJson(n.children[0], materials);
  }
  return j;
}

/// Arrays of numbers (and of number pairs) and objects without nested objects on one line;
/// otherwise one member per line.
bool flat(const Json& j) {
  if (j.is_object()) {
    for (const auto& item : j.items())
      if (item.value().is_object() || (item.value().is_array() && !flat(item.value()))) return false;
    return true;
  }
  if (j.is_array()) {
    for (const Json& e : j)
      if (e.is_object() || (e.is_array() && !flat(e))) return false;
    return true;
  }
  return true;
}

void format(const Json& j, int indent, std::string& out) {
  if (flat(j) && !(j.is_object() && j.size() > 6)) {
    std::string s = j.dump();
    // readable spacing: {"a": 1, "b": [1, 2]} rather than {"a":1,"b":[1,2]}
    std::string spaced;
    bool inString = false;
    for (size_t i = 0; i < s.size(); ++i) {
      char c = s[i];
      spaced += c;
      if (c == '"' && (i == 0 || s[i - 1] != '\\')) inString = !inString;
      if (!inString && (c == ',' || c == ':')) spaced += ' ';
    }
    out += spaced;
    return;
  }
  std::string pad(static_cast<size_t>(indent + 2), ' ');
  bool object = j.is_object();
  out += object ? "{\n" : "[\n";
  size_t i = 0;
  for (const auto& item : j.items()) {
    out += pad;
    if (object) out += Json(item.key()).dump() + ": ";
    format(item.value(), indent + 2, out);
    out += ++i < j.size() ? ",\n" : "\n";
  }
  out += std::string(static_cast<size_t>(indent), ' ') + (object ? "}" : "]");
}

}  // namespace

std::string toJson(const Node& node, const std::vector<Material>& materials) {
  std::string out;
  format(nodeJson(node, materials), 0, out);
  return out + "\n";
}

std::string writeScene(const Scene& scene) {
  Json doc;
  if (scene.materials.size() > 1) {
    Json mats;
    for (size_t i = 1; i < scene.materials.size(); ++i) {
      const Material& m = scene.materials[i];
      mats[m.name] = {{"base_color", vec(m.baseColor)}, {"metallic", m.metallic}, {"roughness", m.roughness}};
    }
    doc["materials"] = mats;
  }
  if (scene.bounds) doc["bounds"] = {{"min", vec(scene.bounds->min)}, {"max", vec(scene.bounds->max)}};
  if (scene.camera) {
    const Camera& c = *scene.camera;
    doc["camera"] = {{"eye", vec(c.eye)}, {"target", vec(c.target)}, {"up", vec(c.up)}, {"fov", c.fovDegrees}};
  }
  doc["sdf"] = nodeJson(scene.root, scene.materials);
  std::string out;
  format(doc, 0, out);
  return out + "\n";
}

}  // namespace sdfkit::sdf
