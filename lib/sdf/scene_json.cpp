// Scene file parser: JSON -> plain-data Nodes, with errors that name the JSON path.
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "sdf/scene.h"

namespace sdfkit::sdf {
namespace {

using Json = nlohmann::ordered_json;

std::string describe(const Json& v) {
  std::string s = v.dump();
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return s;
}

class Parser {
 public:
  explicit Parser(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw Error(ErrorKind::InvalidInput, source_ + ": " + (path.empty() ? "/" : path) + ": " + what);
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
    return scene;
  }

 private:
  std::string source_;

  void checkKeys(const Json& obj, const std::string& path, std::vector<const char*> allowed) const {
    for (auto it = obj.begin(); it != obj.end(); ++it) {
      bool ok = false;
      for (const char* a : allowed) ok = ok || it.key() == a;
      if (!ok) {
        std::string near = nearestName(it.key(), allowed.data(), static_cast<int>(allowed.size()));
        std::string msg = "unknown member \"" + it.key() + "\"";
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

  double nonNegative(const Json& obj, const char* key, const std::string& path, double def) const {
    double x = number(obj, key, path, def);
    if (!(x >= 0.0)) fail(path + "/" + key, "expected a number >= 0, got " + describe(obj.at(key)));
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

  Vec3 positiveVec3(const Json& obj, const char* key, const std::string& path, Vec3 def) const {
    Vec3 v = vec3(obj, key, path, def);
    for (int i = 0; i < 3; ++i)
      if (!(v[i] > 0.0)) fail(path + "/" + key + "/" + std::to_string(i), "expected a positive number, got " + describe(obj.at(key)[i]));
    return v;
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

  Node parseNode(const Json& j, const std::string& path, const Scene& scene) {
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
    Node n;
    n.type = static_cast<NodeType>(found);
    n.jsonPath = path;
    if (j.contains("material")) n.material = materialIndex(j.at("material"), path + "/material", scene);

    switch (n.type) {
      case NodeType::Sphere:
        checkKeys(j, path, {"type", "material", "radius"});
        n.radius = positive(j, "radius", path, 1.0);
        break;
      case NodeType::Box:
        checkKeys(j, path, {"type", "material", "half_extents"});
        n.halfExtents = positiveVec3(j, "half_extents", path, Vec3(0.5));
        break;
      case NodeType::RoundBox:
        checkKeys(j, path, {"type", "material", "half_extents", "radius"});
        n.halfExtents = positiveVec3(j, "half_extents", path, Vec3(0.5));
        n.radius = nonNegative(j, "radius", path, 0.1);
        if (n.radius > std::min({n.halfExtents.x, n.halfExtents.y, n.halfExtents.z}))
          fail(path + "/radius", "expected a radius no larger than the smallest half extent");
        break;
      case NodeType::Torus:
        checkKeys(j, path, {"type", "material", "major_radius", "minor_radius"});
        n.majorRadius = positive(j, "major_radius", path, 1.0);
        n.minorRadius = positive(j, "minor_radius", path, 0.25);
        break;
      case NodeType::Capsule:
        checkKeys(j, path, {"type", "material", "a", "b", "radius"});
        n.a = vec3(j, "a", path, n.a);
        n.b = vec3(j, "b", path, n.b);
        n.radius = positive(j, "radius", path, 0.25);
        break;
      case NodeType::Cylinder:
        checkKeys(j, path, {"type", "material", "radius", "half_height"});
        n.radius = positive(j, "radius", path, 0.5);
        n.halfHeight = positive(j, "half_height", path, 0.5);
        break;
      case NodeType::Plane: {
        checkKeys(j, path, {"type", "material", "normal", "offset"});
        Vec3 nv = vec3(j, "normal", path, n.normal);
        double len = glm::length(nv);
        if (!(len > 1e-12)) fail(path + "/normal", "expected a non-zero normal vector");
        n.normal = nv / len;
        n.planeOffset = number(j, "offset", path, 0.0);
        break;
      }
      case NodeType::Gyroid:
      case NodeType::SchwarzP:
        checkKeys(j, path, {"type", "material", "period", "thickness"});
        n.period = positive(j, "period", path, 1.0);
        n.thickness = positive(j, "thickness", path, 0.05);
        break;
      case NodeType::Union:
      case NodeType::Intersection:
      case NodeType::Difference:
      case NodeType::SmoothUnion:
      case NodeType::SmoothIntersection:
      case NodeType::SmoothDifference: {
        bool smooth = n.type == NodeType::SmoothUnion || n.type == NodeType::SmoothIntersection ||
                      n.type == NodeType::SmoothDifference;
        if (smooth) {
          checkKeys(j, path, {"type", "material", "children", "k"});
          n.k = positive(j, "k", path, 0.1);
        } else {
          checkKeys(j, path, {"type", "material", "children"});
        }
        if (!j.contains("children")) fail(path, "missing member \"children\" (an array of SDF nodes)");
        const Json& ch = j.at("children");
        if (!ch.is_array() || ch.empty())
          fail(path + "/children", "expected a non-empty array of SDF nodes, got " + describe(ch));
        for (size_t i = 0; i < ch.size(); ++i)
          n.children.push_back(parseNode(ch[i], path + "/children/" + std::to_string(i), scene));
        break;
      }
      case NodeType::Translate:
        checkKeys(j, path, {"type", "material", "child", "offset"});
        n.offset = vec3(j, "offset", path, Vec3(0.0));
        break;
      case NodeType::Rotate: {
        checkKeys(j, path, {"type", "material", "child", "axis", "degrees", "quaternion"});
        if (j.contains("quaternion")) {
          if (j.contains("axis") || j.contains("degrees"))
            fail(path + "/quaternion", "expected either \"quaternion\" or \"axis\" and \"degrees\", not both");
          const Json& q = j.at("quaternion");
          if (!q.is_array() || q.size() != 4)
            fail(path + "/quaternion", "expected an array of 4 numbers [x, y, z, w], got " + describe(q));
          double c[4];
          for (int i = 0; i < 4; ++i) {
            if (!q[i].is_number()) fail(path + "/quaternion/" + std::to_string(i), "expected a number, got " + describe(q[i]));
            c[i] = q[i].get<double>();
          }
          glm::dquat r(c[3], c[0], c[1], c[2]);
          double len = glm::length(r);
          if (!(len > 1e-12)) fail(path + "/quaternion", "expected a non-zero quaternion");
          n.rotation = r / len;
        } else {
          Vec3 axis = vec3(j, "axis", path, Vec3(0.0, 1.0, 0.0));
          double len = glm::length(axis);
          if (!(len > 1e-12)) fail(path + "/axis", "expected a non-zero axis vector");
          double degrees = number(j, "degrees", path, 0.0);
          n.rotation = glm::angleAxis(glm::radians(degrees), axis / len);
        }
        break;
      }
      case NodeType::Scale:
        checkKeys(j, path, {"type", "material", "child", "factor"});
        n.factor = positive(j, "factor", path, 1.0);
        break;
      case NodeType::Mirror: {
        checkKeys(j, path, {"type", "material", "child", "axes"});
        n.mirrorAxes = 1;
        if (j.contains("axes")) {
          const Json& a = j.at("axes");
          if (!a.is_string() || a.get<std::string>().empty())
            fail(path + "/axes", "expected a string of axes such as \"x\", \"xy\" or \"xyz\", got " + describe(a));
          n.mirrorAxes = 0;
          for (char c : a.get<std::string>()) {
            unsigned bit = c == 'x' ? 1u : c == 'y' ? 2u : c == 'z' ? 4u : 0u;
            if (!bit || (n.mirrorAxes & bit))
              fail(path + "/axes", "expected a string of distinct axes from \"x\", \"y\", \"z\", got " + describe(a));
            n.mirrorAxes |= bit;
          }
        }
        break;
      }
    }
    if (isTransform(n.type)) {
      if (!j.contains("child")) fail(path, "missing member \"child\" (an SDF node)");
      n.children.push_back(parseNode(j.at("child"), path + "/child", scene));
    }
    return n;
  }
};

}  // namespace

Scene parseScene(const std::string& text, const std::string& sourceName) {
  Json doc;
  try {
    doc = Json::parse(text);
  } catch (const Json::parse_error& e) {
    // e.byte is the 1-based index of the byte where parsing failed.
    size_t byte = e.byte;
    size_t line = 1, col = 1;
    for (size_t i = 0; i + 1 < byte && i < text.size(); ++i) {
      if (text[i] == '\n') { ++line; col = 1; } else { ++col; }
    }
    std::string what = e.what();
    // nlohmann prefixes "[json.exception.parse_error.101] parse error at line 1, column 2: "
    size_t colon = what.find(": ");
    std::string detail = colon == std::string::npos ? what : what.substr(colon + 2);
    throw Error(ErrorKind::InvalidInput, sourceName + ": byte " + std::to_string(byte) + " (line " +
                                             std::to_string(line) + ", column " + std::to_string(col) +
                                             "): invalid JSON: " + detail);
  }
  return Parser(sourceName).parseDocument(doc);
}

Scene loadSceneFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorKind::Io, path + ": cannot open scene file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parseScene(ss.str(), path);
}

}  // namespace sdfkit::sdf
