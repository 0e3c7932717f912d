// Scene file reader: JSON -> plain-data Nodes, with errors that name the JSON path. Node members
// are read from the node table (each parameter struct's fields(), sdf/node.h): one reader per
// (member type, check) below, no case per node type.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "sdf/scene.h"

namespace sdfkit::sdf {
namespace {

using Json = nlohmann::ordered_json;

/// Appends v as dump() writes it, stopping once `out` holds more than 40 characters (so a
/// huge or 200,000-deep value costs nothing and cannot overflow the stack).
void dumpBrief(const Json& v, std::string& out) {
  if (out.size() > 40) return;
  if (v.is_array() || v.is_object()) {
    out += v.is_array() ? '[' : '{';
    bool first = true;
    for (auto it = v.begin(); it != v.end() && out.size() <= 40; ++it) {
      if (!first) out += ',';
      first = false;
      if (v.is_object()) out += Json(it.key()).dump() + ":";
      dumpBrief(it.value(), out);
    }
    out += v.is_array() ? ']' : '}';
  } else {
    out += v.dump();
  }
}

std::string describe(const Json& v) {
  std::string s;
  dumpBrief(v, s);
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return s;
}

/// Bytes of the input quoted in a message, with control and non-ASCII bytes as \xNN (a binary
/// file must not print raw bytes on the terminal), at most 240 of them (messages stay one short line).
std::string printable(const std::string& text) {
  std::string out;
  for (unsigned char c : text) {
    if (out.size() >= 240) {
      out += "...";
      break;
    }
    if (c >= 0x20 && c < 0x7f) {
      out += char(c);
    } else {
      char hex[5];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    }
  }
  return out;
}

/// "byte N (line L, column C)" of a 1-based byte index into the text.
std::string bytePlace(const std::string& text, size_t byte) {
  size_t line = 1, col = 1;
  for (size_t i = 0; i + 1 < byte && i < text.size(); ++i) {
    if (text[i] == '\n') { ++line; col = 1; } else { ++col; }
  }
  return "byte " + std::to_string(byte) + " (line " + std::to_string(line) + ", column " + std::to_string(col) + ")";
}

class Parser {
 public:
  Parser(std::string source, Resolvers resolvers) : source_(std::move(source)), resolvers_(std::move(resolvers)) {}

  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw Error(ErrorKind::InvalidInput, source_ + ": " + (path.empty() ? "/" : shown(path, 200)) + ": " + what);
  }

  /// A member name or path from the input as a message quotes it: control characters escaped
  /// (\n, \t, \u0001, ...: the message stays one line), at most maxBytes (then "...").
  static std::string shown(const std::string& text, size_t maxBytes = 64) {
    std::string out;
    for (size_t i = 0; i < text.size(); ++i) {
      if (out.size() >= maxBytes) return out + "...";
      const unsigned char c = static_cast<unsigned char>(text[i]);
      if (c == '\n') out += "\\n";
      else if (c == '\r') out += "\\r";
      else if (c == '\t') out += "\\t";
      else if (c < 0x20 || c == 0x7f) {
        char buf[8];
        std::snprintf(buf, sizeof buf, "\\u%04x", unsigned(c));
        out += buf;
      } else {
        out.push_back(char(c));
      }
    }
    return out;
  }

  Scene parseDocument(const Json& doc) {
    Scene scene;
    scene.sourceName = source_;
    if (!doc.is_object()) fail("", "expected an object (a scene or an SDF node), got " + describe(doc));
    if (doc.contains("sdf")) {
      checkKeys(doc, "", {"sdf", "materials", "bounds", "camera", "name", "description"});
      if (doc.contains("materials")) parseMaterials(doc.at("materials"), "/materials", scene);
      if (doc.contains("bounds")) scene.bounds = parseBounds(doc.at("bounds"), "/bounds");
      if (doc.contains("camera")) scene.camera = parseCamera(doc.at("camera"), "/camera");
      scene.root = parseNode(doc.at("sdf"), "/sdf", scene);
    } else if (doc.contains("type")) {
      scene.root = parseNode(doc, "", scene);
    } else {
      fail("", "expected a scene object with an \"sdf\" member, or an SDF node with a \"type\"");
    }
    scene.warnings = warnings_;
    return scene;
  }

 private:
  std::string source_;
  Resolvers resolvers_;
  mutable std::vector<std::string> warnings_;  ///< Scene::warnings, in the order the nodes were read

  void checkKeys(const Json& obj, const std::string& path, std::vector<const char*> allowed) const {
    for (auto it = obj.begin(); it != obj.end(); ++it) {
      bool ok = false;
      for (const char* a : allowed) ok = ok || it.key() == a;
      if (!ok) {
        std::string near = nearestName(it.key(), allowed.data(), static_cast<int>(allowed.size()));
        std::string msg = "unknown member \"" + shown(it.key()) + "\"";
        if (!near.empty()) msg += "; did you mean \"" + near + "\"?";
        else {
          msg += "; expected one of";
          for (size_t i = 0; i < allowed.size(); ++i) msg += std::string(i ? ", " : " ") + allowed[i];
        }
        fail(path + "/" + it.key(), msg);
      }
    }
  }

  double number(const Json& obj, const char* key, const std::string& path, double def) const {
    if (!obj.contains(key)) return def;
    const Json& v = obj.at(key);
    if (!v.is_number()) fail(path + "/" + key, "expected a number, got " + describe(v));
    double x = v.get<double>();
    if (!std::isfinite(x)) fail(path + "/" + key, "expected a finite number");
    return x;
  }

  double positive(const Json& obj, const char* key, const std::string& path, double def) const {
    double x = number(obj, key, path, def);
    if (!(x > 0.0)) fail(path + "/" + key, "expected a positive number, got " + describe(obj.at(key)));
    return x;
  }


  Vec3 vec3Value(const Json& v, const std::string& path) const {
    if (!v.is_array() || v.size() != 3)
      fail(path, "expected an array of 3 numbers [x, y, z], got " + describe(v));
    Vec3 r;
    for (int i = 0; i < 3; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>()))
        fail(path + "/" + std::to_string(i), "expected a finite number, got " + describe(v[i]));
      r[i] = v[i].get<double>();
    }
    return r;
  }

  Vec3 vec3(const Json& obj, const char* key, const std::string& path, Vec3 def) const {
    if (!obj.contains(key)) return def;
    return vec3Value(obj.at(key), path + "/" + key);
  }







  void parseMaterials(const Json& mats, const std::string& path, Scene& scene) const {
    if (!mats.is_object()) fail(path, "expected an object {NAME: {base_color, metallic, roughness}}, got " + describe(mats));
    for (auto it = mats.begin(); it != mats.end(); ++it) {
      std::string mpath = path + "/" + it.key();
      const Json& m = it.value();
      if (!m.is_object()) fail(mpath, "expected an object {base_color, metallic, roughness}, got " + describe(m));
      checkKeys(m, mpath, {"base_color", "metallic", "roughness"});
      Material mat;
      mat.name = it.key();
      mat.baseColor = vec3(m, "base_color", mpath, mat.baseColor);
      for (int i = 0; i < 3; ++i)
        if (mat.baseColor[i] < 0.0 || mat.baseColor[i] > 1.0)
          fail(mpath + "/base_color/" + std::to_string(i), "expected a number in [0, 1]");
      mat.metallic = number(m, "metallic", mpath, mat.metallic);
      mat.roughness = number(m, "roughness", mpath, mat.roughness);
      if (mat.metallic < 0.0 || mat.metallic > 1.0) fail(mpath + "/metallic", "expected a number in [0, 1]");
      if (mat.roughness < 0.0 || mat.roughness > 1.0) fail(mpath + "/roughness", "expected a number in [0, 1]");
      scene.materials.push_back(mat);
    }
  }

  Aabb parseBounds(const Json& b, const std::string& path) const {
    if (!b.is_object()) fail(path, "expected an object {\"min\": [x,y,z], \"max\": [x,y,z]}, got " + describe(b));
    checkKeys(b, path, {"min", "max"});
    if (!b.contains("min")) fail(path, "missing member \"min\"");
    if (!b.contains("max")) fail(path, "missing member \"max\"");
    Aabb box{vec3(b, "min", path, Vec3(0)), vec3(b, "max", path, Vec3(0))};
    for (int i = 0; i < 3; ++i)
      if (!(box.max[i] > box.min[i])) fail(path + "/max/" + std::to_string(i), "expected max > min on every axis");
    return box;
  }

  Camera parseCamera(const Json& c, const std::string& path) const {
    if (!c.is_object()) fail(path, "expected an object {eye, target, up, fov}, got " + describe(c));
    checkKeys(c, path, {"eye", "target", "up", "fov"});
    Camera cam;
    cam.eye = vec3(c, "eye", path, cam.eye);
    cam.target = vec3(c, "target", path, cam.target);
    cam.up = vec3(c, "up", path, cam.up);
    cam.fovDegrees = positive(c, "fov", path, cam.fovDegrees);
    if (cam.fovDegrees >= 180.0) fail(path + "/fov", "expected a field of view below 180 degrees");
    if (glm::length(cam.eye - cam.target) == 0.0) fail(path + "/target", "expected a target different from the eye");
    return cam;
  }

  int materialIndex(const Json& v, const std::string& path, const Scene& scene) const {
    if (!v.is_string()) fail(path, "expected a material name (string), got " + describe(v));
    std::string name = v.get<std::string>();
    std::vector<const char*> names;
    for (size_t i = 1; i < scene.materials.size(); ++i) {
      if (scene.materials[i].name == name) return static_cast<int>(i);
      names.push_back(scene.materials[i].name.c_str());
    }
    std::string msg = "unknown material \"" + name + "\"";
    std::string near = nearestName(name, names.data(), static_cast<int>(names.size()));
    if (!near.empty()) msg += "; did you mean \"" + near + "\"?";
    else if (names.empty()) msg += "; the scene defines no materials (add them under /materials)";
    fail(path, msg);
  }

  // A node's own members: its type, material and parameters (everything but its children).
  // Not inlined into parseNode, so that the recursion's frame holds only the node and the child
  // loop: the readParams of every node type, inlined, made parseNode's frame 4.8 kB under
  // ASan+UBSan, and 1,000 levels of it overflowed the 8 MB stack (SceneErrors.DeepNesting...).
  [[gnu::noinline]] Node parseOwnMembers(const Json& j, const std::string& path, const Scene& scene) {
    if (!j.is_object()) fail(path, "expected an SDF node object with a \"type\", got " + describe(j));
    if (!j.contains("type")) fail(path, "missing member \"type\"");
    const Json& t = j.at("type");
    if (!t.is_string()) fail(path + "/type", "expected a node type name (string), got " + describe(t));
    std::string tn = t.get<std::string>();
    int count = 0;
    const char* const* names = allTypeNames(&count);
    int found = -1;
    for (int i = 0; i < count; ++i)
      if (tn == names[i]) found = i;
    if (found < 0) {
      std::string near = nearestName(tn, names, count);
      std::string msg = "unknown node type \"" + tn + "\"";
      if (!near.empty()) msg += "; did you mean \"" + near + "\"?";
      fail(path + "/type", msg);
    }
    Node n(defaultParams(static_cast<size_t>(found)));
    n.jsonPath = path;
    if (j.contains("material")) n.material = materialIndex(j.at("material"), path + "/material", scene);
    std::visit([&](auto& p) { readParams(p, j, path); }, n.params);
    if (std::optional<Problem> problem = crossCheck(n.params)) fail(path + "/" + problem->member, problem->expected);
    if (auto* custom = std::get_if<Custom>(&n.params)) resolve(*custom, path);
    if (auto* file = std::get_if<MeshFile>(&n.params)) file->resolved = resolveFile(n.params, file->path, path);
    if (auto* file = std::get_if<GridFile>(&n.params)) file->resolved = resolveFile(n.params, file->path, path);
    return n;
  }

  [[gnu::noinline]] [[noreturn]] void failTooDeep(const std::string& path) {
    fail(path.substr(0, path.find('/', 1) == std::string::npos ? path.size() : path.find('/', 1)),
         "the tree nests deeper than " + std::to_string(kMaxTreeDepth) +
             " levels (sdfkit's limit); flatten long chains of transforms or unions");
  }

  Node parseNode(const Json& j, const std::string& path, const Scene& scene, int depth = 0) {
    // Every pass over the tree (this reader, the compiler, the writer) recurses once per level.
    if (depth > kMaxTreeDepth) failTooDeep(path);
    Node n = parseOwnMembers(j, path, scene);
    if (isCombinator(n.type())) {
      if (!j.contains("children")) fail(path, "missing member \"children\" (an array of SDF nodes)");
      const Json& ch = j.at("children");
      if (!ch.is_array() || ch.empty())
        fail(path + "/children", "expected a non-empty array of SDF nodes, got " + describe(ch));
      for (size_t i = 0; i < ch.size(); ++i)
        n.children.push_back(parseNode(ch[i], path + "/children/" + std::to_string(i), scene, depth + 1));
    } else if (isTransform(n.type())) {
      if (!j.contains("child")) fail(path, "missing member \"child\" (an SDF node)");
      n.children.push_back(parseNode(j.at("child"), path + "/child", scene, depth + 1));
      if (n.type() == NodeType::Extrude || n.type() == NodeType::Revolve) checkPlanarChild(n);
    }
    return n;
  }

  // Extrude's and revolve's child is a shape in the xy plane; a 3D primitive below them means a
  // mistake. (Out of parseNode's frame, like parseOwnMembers.)
  [[gnu::noinline]] void checkPlanarChild(const Node& n) const {
    std::vector<const Node*> stack{&n.children[0]};
    while (!stack.empty()) {
      const Node* c = stack.back();
      stack.pop_back();
      if (isPrimitive(c->type()) && !is2D(c->type()))
        fail(c->jsonPath, std::string("expected a 2D shape (circle, rect, polygon, or CSG and transforms of them) "
                                      "under ") + typeName(n.type()) + ", got a 3D " + typeName(c->type()));
      for (const Node& g : c->children) stack.push_back(&g);
    }
  }

  // ---- table-driven parameters: T::fields lists them (sdf/node.h) ----

  /// The members a node of type T may have, in the order of the messages.
  template <class T>
  static std::vector<const char*> memberNames() {
    std::vector<const char*> keys{"type", "material"};
    if (T::kKind == NodeKind::Combinator) keys.push_back("children");
    if (T::kKind == NodeKind::Transform) keys.push_back("child");
    T probe;
    auto add = [&](const char* key, const auto&, auto, bool = true) {
      for (const char* k : keys)
        if (std::string(k) == key) return;
      keys.push_back(key);
    };
    T::fields(probe, add);
    return keys;
  }

  template <class T>
  void readParams(T& p, const Json& j, const std::string& path) const {
    checkKeys(j, path, memberNames<T>());
    prepare(p, j, path);
    // Members of forms the node is not in (e.g. displace's octaves for "kind": "sine") are
    // validated like the others, then reported.
    std::vector<std::string> activeKeys;
    auto collect = [&](const char* key, const auto&, auto, bool active = true) {
      if (active) activeKeys.push_back(key);
    };
    T::fields(p, collect);
    const char* stray = nullptr;
    auto readMember = [&](const char* key, auto& value, auto chk, bool active = true) {
      const Json* v = j.contains(key) ? &j.at(key) : nullptr;
      if (!active && v && std::find(activeKeys.begin(), activeKeys.end(), key) != activeKeys.end()) return;
      read(v, value, chk, path, key);
      if (!active && v && !stray) stray = key;
    };
    T::fields(p, readMember);
    if (stray) {
      Problem problem = strayMember(p, stray);
      fail(path + "/" + problem.member, problem.expected);
    }
  }

  // Form selection before the members are read.
  template <class T>
  void prepare(T&, const Json&, const std::string&) const {}

  void prepare(Rotate& r, const Json& j, const std::string& path) const {
    if (j.contains("euler")) {
      if (j.contains("axis") || j.contains("degrees") || j.contains("quaternion"))
        fail(path + "/euler", "expected one of \"euler\", \"quaternion\" or \"axis\" and \"degrees\"");
      r.form = Rotate::Form::Euler;
    } else if (j.contains("quaternion")) {
      if (j.contains("axis") || j.contains("degrees"))
        fail(path + "/quaternion", "expected either \"quaternion\" or \"axis\" and \"degrees\", not both");
      r.form = Rotate::Form::Quaternion;
    } else {
      r.form = Rotate::Form::AxisDegrees;
    }
  }

  void prepare(Scale& s, const Json& j, const std::string&) const {
    if (j.contains("factor") && j.at("factor").is_array()) s.perAxis = Vec3(1.0);
  }

  template <class T>
  static Problem strayMember(const T&, const char* key) {
    return Problem{key, "unexpected member"};
  }
  static Problem strayMember(const Displace&, const char*) {
    return Problem{"kind", "octaves, lacunarity, gain and seed need \"kind\": \"noise\""};
  }

  // One reader per (member type, check). `v` is null when the member is absent: the default stays.
  void read(const Json* v, double& x, check::Finite, const std::string& path, const char* key) const {
    if (v) x = finiteNumber(*v, path + "/" + key);
  }
  void read(const Json* v, double& x, check::Positive, const std::string& path, const char* key) const {
    if (!v) return;
    x = finiteNumber(*v, path + "/" + key);
    if (!(x > 0.0)) fail(path + "/" + key, "expected a positive number, got " + describe(*v));
  }
  void read(const Json* v, double& x, check::NonNegative, const std::string& path, const char* key) const {
    if (!v) return;
    x = finiteNumber(*v, path + "/" + key);
    if (!(x >= 0.0)) fail(path + "/" + key, "expected a number >= 0, got " + describe(*v));
  }
  void read(const Json* v, double& x, check::Range r, const std::string& path, const char* key) const {
    if (!v) return;
    x = finiteNumber(*v, path + "/" + key);
    if (!(x >= r.lo && x <= r.hi))
      fail(path + "/" + key, "expected a number in [" + describe(Json(r.lo)) + ", " + describe(Json(r.hi)) + "], got " + describe(*v));
  }
  void read(const Json* v, int& x, check::IntRange r, const std::string& path, const char* key) const {
    if (!v) return;
    if (!v->is_number_integer() || v->get<long long>() < r.lo || v->get<long long>() > r.hi)
      fail(path + "/" + key, "expected an integer in [" + std::to_string(r.lo) + ", " + std::to_string(r.hi) + "], got " + describe(*v));
    x = v->get<int>();
  }
  void read(const Json* v, bool& x, check::Flag, const std::string& path, const char* key) const {
    if (!v) return;
    if (!v->is_boolean()) fail(path + "/" + key, "expected true or false, got " + describe(*v));
    x = v->get<bool>();
  }
  void read(const Json* v, Vec3& x, check::Vector, const std::string& path, const char* key) const {
    if (v) x = vec3Value(*v, path + "/" + key);
  }
  void read(const Json* v, Vec3& x, check::PositiveVector, const std::string& path, const char* key) const {
    if (!v) return;
    x = vec3Value(*v, path + "/" + key);
    for (int i = 0; i < 3; ++i)
      if (!(x[i] > 0.0)) fail(path + "/" + key + "/" + std::to_string(i), "expected a positive number, got " + describe((*v)[i]));
  }
  void read(const Json* v, std::optional<Vec3>& x, check::PositiveVector c, const std::string& path, const char* key) const {
    if (!v) return;
    Vec3 r(1.0);
    read(v, r, c, path, key);
    x = r;
  }
  void read(const Json* v, Vec3& x, check::NonNegativeVector, const std::string& path, const char* key) const {
    if (!v) return;
    x = vec3Value(*v, path + "/" + key);
    for (int i = 0; i < 3; ++i)
      if (x[i] < 0) fail(path + "/" + key + "/" + std::to_string(i), "expected a number >= 0");
  }
  void read(const Json* v, glm::dvec2& x, check::PositiveVector2, const std::string& path, const char* key) const {
    if (!v) return;
    if (!v->is_array() || v->size() != 2)
      fail(path + "/" + key, "expected an array of 2 positive numbers [x, y], got " + describe(*v));
    for (int i = 0; i < 2; ++i) {
      const Json& c = (*v)[i];
      if (!c.is_number() || !(c.get<double>() > 0.0) || !std::isfinite(c.get<double>()))
        fail(path + "/" + key + "/" + std::to_string(i), "expected a positive number, got " + describe(c));
      x[i] = c.get<double>();
    }
  }
  template <class E>
  void read(const Json* v, E& x, check::Choice c, const std::string& path, const char* key) const {
    if (!v) return;
    for (int i = 0; i < c.count; ++i)
      if (*v == c.names[i]) {
        x = static_cast<E>(i);
        return;
      }
    std::string list;
    for (int i = 0; i < c.count; ++i)
      list += std::string(i == 0 ? "" : i + 1 == c.count ? " or " : ", ") + "\"" + c.names[i] + "\"";
    fail(path + "/" + key, "expected " + list + ", got " + describe(*v));
  }
  void read(const Json* v, std::vector<glm::dvec2>& x, check::Points2, const std::string& path, const char* key) const {
    if (!v) fail(path, "missing member \"" + std::string(key) + "\" (an array of [x, y] points)");
    if (!v->is_array() || v->size() < 3 || v->size() > 256)
      fail(path + "/" + key, "expected an array of 3 to 256 [x, y] points, got " + describe(*v));
    x.clear();
    for (size_t i = 0; i < v->size(); ++i) {
      const Json& p = (*v)[i];
      if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number() ||
          !std::isfinite(p[0].get<double>()) || !std::isfinite(p[1].get<double>()))
        fail(path + "/" + key + "/" + std::to_string(i), "expected a point [x, y] of finite numbers, got " + describe(p));
      x.emplace_back(p[0].get<double>(), p[1].get<double>());
    }
  }
  void read(const Json* v, std::optional<glm::ivec3>& x, check::CellLimit, const std::string& path, const char* key) const {
    if (!v) return;
    if (!v->is_array() || v->size() != 3)
      fail(path + "/" + key, "expected an array of 3 integers >= 0 (cells each side), got " + describe(*v));
    glm::ivec3 r(0);
    for (int i = 0; i < 3; ++i) {
      const Json& c = (*v)[i];
      if (!c.is_number_integer() || c.get<long long>() < 0 || c.get<long long>() > 100000)
        fail(path + "/" + key + "/" + std::to_string(i), "expected an integer >= 0, got " + describe(c));
      r[i] = static_cast<int>(c.get<long long>());
    }
    x = r;
  }
  void read(const Json* v, unsigned& x, check::AxisSet, const std::string& path, const char* key) const {
    if (!v) return;
    if (!v->is_string() || v->get<std::string>().empty())
      fail(path + "/" + key, "expected a string of axes such as \"x\", \"xy\" or \"xyz\", got " + describe(*v));
    x = 0;
    for (char c : v->get<std::string>()) {
      unsigned bit = c == 'x' ? 1u : c == 'y' ? 2u : c == 'z' ? 4u : 0u;
      if (!bit || (x & bit))
        fail(path + "/" + key, "expected a string of distinct axes from \"x\", \"y\", \"z\", got " + describe(*v));
      x |= bit;
    }
  }
  void read(const Json* v, glm::dquat& x, check::Quaternion, const std::string& path, const char* key) const {
    if (!v) return;
    if (!v->is_array() || v->size() != 4)
      fail(path + "/" + key, "expected an array of 4 numbers [x, y, z, w], got " + describe(*v));
    double c[4];
    for (int i = 0; i < 4; ++i) {
      if (!(*v)[i].is_number()) fail(path + "/" + key + "/" + std::to_string(i), "expected a number, got " + describe((*v)[i]));
      c[i] = (*v)[i].get<double>();
    }
    x = glm::dquat(c[3], c[0], c[1], c[2]);
  }

  void read(const Json* v, std::string& x, check::FunctionName, const std::string& path, const char* key) const {
    if (!v) fail(path, std::string("missing member \"") + key + "\" (the name of a custom function)");
    if (!v->is_string() || v->get<std::string>().empty())
      fail(path + "/" + key, "expected the name of a custom function (a non-empty string), got " + describe(*v));
    x = v->get<std::string>();
  }

  void read(const Json* v, std::string& x, check::FilePath, const std::string& path, const char* key) const {
    if (!v) fail(path, std::string("missing member \"") + key + "\" (a file path)");
    if (!v->is_string() || v->get<std::string>().empty())
      fail(path + "/" + key, "expected a file path (a non-empty string), got " + describe(*v));
    x = v->get<std::string>();
  }

  /// A mesh or grid node's file, through the file resolver; its errors get the JSON path.
  std::shared_ptr<const FileField> resolveFile(const NodeParams& params, const std::string& file,
                                               const std::string& path) const {
    if (!resolvers_.files)
      fail(path + "/path", std::string("a ") + typeName(static_cast<NodeType>(params.index())) +
                               " node needs a file reader: load the scene through sdfkit's pipeline (sdfkit::loadScene)");
    std::filesystem::path p(file);
    if (p.is_relative() && !resolvers_.baseDirectory.empty()) p = std::filesystem::path(resolvers_.baseDirectory) / p;
    std::shared_ptr<const FileField> field;
    try {
      field = resolvers_.files(params, p.lexically_normal().string());
    } catch (const Error& e) {
      // An error about one of a mesh node's own parameters (voxel_size, half_width: the level set
      // it is sampled into) points at that member.
      const bool ownParameter = std::holds_alternative<MeshFile>(params) &&
                                (e.option() == "voxel_size" || e.option() == "half_width");
      if (ownParameter)  // what() is "<option>: <what>" (core/error.h)
        fail(path + "/" + e.option(), std::string(e.what()).substr(e.option().size() + 2) + " (" + file + ")");
      fail(path + "/path", e.what());
    }
    if (!field || !field->function) fail(path + "/path", "the file gave no field");
    for (const std::string& w : field->warnings) warnings_.push_back(source_ + ": " + path + ": " + w);
    return field;
  }

  /// A custom node's function: only the program that defined it can supply it.
  void resolve(Custom& c, const std::string& path) const {
    const CustomResolver& resolver_ = resolvers_.custom;
    if (resolver_) c.impl = resolver_(c.function);
    if (c.impl) return;
    if (!resolver_)
      fail(path + "/function", "custom function \"" + c.function +
                                   "\" is not available: custom nodes hold code (Python's sdfkit.custom) and can "
                                   "only be evaluated by the program that defined them");
    fail(path + "/function", "unknown custom function \"" + c.function + "\"");
  }

  double finiteNumber(const Json& v, const std::string& path) const {
    if (!v.is_number()) fail(path, "expected a number, got " + describe(v));
    double x = v.get<double>();
    if (!std::isfinite(x)) fail(path, "expected a finite number");
    return x;
  }

  template <size_t... I>
  static NodeParams defaultParams(size_t index, std::index_sequence<I...>) {
    NodeParams p;
    ((index == I ? (p.template emplace<I>(), 0) : 0), ...);
    return p;
  }
  static NodeParams defaultParams(size_t index) {
    return defaultParams(index, std::make_index_sequence<std::variant_size_v<NodeParams>>());
  }
};

}  // namespace

Scene parseScene(const std::string& text, const std::string& sourceName) {
  return parseScene(text, sourceName, CustomResolver{});
}

Scene parseScene(const std::string& text, const std::string& sourceName, const CustomResolver& resolver) {
  Resolvers r;
  r.custom = resolver;
  return parseScene(text, sourceName, r);
}

Scene parseScene(const std::string& text, const std::string& sourceName, const Resolvers& resolvers) {
  // What the bytes are when they are not JSON text at all: name the kind of file.
  if (text.compare(0, 8, std::string(" BDV\0\0\0\0", 8)) == 0)
    throw Error(ErrorKind::InvalidInput, sourceName + ": this is an OpenVDB level set, not a scene; a level set file "
                                                      "needs the extension .vdb");
  if (text.compare(0, 4, "glTF") == 0)
    throw Error(ErrorKind::InvalidInput, sourceName + ": this is a binary glTF mesh, not a scene; a mesh file needs "
                                                      "its extension (.glb)");
  Json doc;
  // Duplicate members: JSON readers disagree on which one wins, so a scene must not have them.
  std::vector<std::set<std::string>> keys;
  auto onEvent = [&](int, Json::parse_event_t event, Json& parsed) {
    if (event == Json::parse_event_t::object_start) keys.emplace_back();
    else if (event == Json::parse_event_t::object_end && !keys.empty()) keys.pop_back();
    else if (event == Json::parse_event_t::key && !keys.empty() && !keys.back().insert(parsed.get<std::string>()).second)
      throw Error(ErrorKind::InvalidInput, sourceName + ": the member \"" + printable(parsed.get<std::string>()) +
                                               "\" appears twice in one object; expected each member once");
    return true;
  };
  try {
    doc = Json::parse(text, onEvent);
  } catch (const Json::parse_error& e) {
    // e.byte is the 1-based index of the byte where parsing failed.
    std::string what = e.what();
    // nlohmann prefixes "[json.exception.parse_error.101] parse error at line 1, column 2: "
    size_t colon = what.find(": ");
    std::string detail = colon == std::string::npos ? what : what.substr(colon + 2);
    throw Error(ErrorKind::InvalidInput, sourceName + ": " + bytePlace(text, e.byte) + ": invalid JSON: " + printable(detail));
  } catch (const Json::out_of_range& e) {
    // 406 "number overflow parsing '1e400'": nlohmann gives no position; the literal's first
    // occurrence in the text is where it stands.
    std::string what = e.what();
    const size_t q1 = what.find('\''), q2 = what.rfind('\'');
    if (e.id == 406 && q1 != std::string::npos && q2 > q1) {
      const std::string literal = what.substr(q1 + 1, q2 - q1 - 1);
      const size_t at = text.find(literal);
      throw Error(ErrorKind::InvalidInput, sourceName + ": " + (at == std::string::npos ? std::string() : bytePlace(text, at + 1) + ": ") +
                                               "the number " + printable(literal) +
                                               " is out of range (the largest magnitude is about 1.8e308)");
    }
    size_t bracket = what.find("] ");
    throw Error(ErrorKind::InvalidInput,
                sourceName + ": invalid JSON: " + printable(bracket == std::string::npos ? what : what.substr(bracket + 2)));
  } catch (const Json::exception& e) {
    std::string what = e.what();
    size_t bracket = what.find("] ");
    throw Error(ErrorKind::InvalidInput,
                sourceName + ": invalid JSON: " + printable(bracket == std::string::npos ? what : what.substr(bracket + 2)));
  }
  return Parser(sourceName, resolvers).parseDocument(doc);
}

Scene loadSceneFile(const std::string& path) { return loadSceneFile(path, CustomResolver{}); }

Scene loadSceneFile(const std::string& path, const CustomResolver& resolver) {
  Resolvers r;
  r.custom = resolver;
  return loadSceneFile(path, r);
}

Scene loadSceneFile(const std::string& path, const Resolvers& resolvers) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw Error(ErrorKind::Io, path + ": no such file");
  if (std::filesystem::is_directory(path, ec)) throw Error(ErrorKind::Io, path + ": is a folder, not a scene file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorKind::Io, path + ": cannot open scene file");
  std::stringstream ss;
  ss << in.rdbuf();
  Resolvers r = resolvers;
  if (r.baseDirectory.empty()) r.baseDirectory = std::filesystem::path(path).parent_path().string();
  return parseScene(ss.str(), path, r);
}

}  // namespace sdfkit::sdf
