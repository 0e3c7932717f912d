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

  int integer(const Json& obj, const char* key, const std::string& path, int def, int lo, int hi) const {
    if (!obj.contains(key)) return def;
    const Json& v = obj.at(key);
    if (!v.is_number_integer() || v.get<long long>() < lo || v.get<long long>() > hi)
      fail(path + "/" + key, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + describe(v));
    return v.get<int>();
  }

  bool boolean(const Json& obj, const char* key, const std::string& path, bool def) const {
    if (!obj.contains(key)) return def;
    const Json& v = obj.at(key);
    if (!v.is_boolean()) fail(path + "/" + key, "expected true or false, got " + describe(v));
    return v.get<bool>();
  }

  double range(const Json& obj, const char* key, const std::string& path, double def, double lo, double hi) const {
    double x = number(obj, key, path, def);
    if (!(x >= lo && x <= hi))
      fail(path + "/" + key, "expected a number in [" + describe(Json(lo)) + ", " + describe(Json(hi)) + "], got " + describe(obj.at(key)));
    return x;
  }

  Vec3 vec2As3(const Json& obj, const char* key, const std::string& path, Vec3 def) const {
    if (!obj.contains(key)) return def;
    const Json& v = obj.at(key);
    if (!v.is_array() || v.size() != 2) fail(path + "/" + key, "expected an array of 2 positive numbers [x, y], got " + describe(v));
    Vec3 r = def;
    for (int i = 0; i < 2; ++i) {
      if (!v[i].is_number() || !(v[i].get<double>() > 0.0) || !std::isfinite(v[i].get<double>()))
        fail(path + "/" + key + "/" + std::to_string(i), "expected a positive number, got " + describe(v[i]));
      r[i] = v[i].get<double>();
    }
    return r;
  }

  void parseFbm(const Json& j, const std::string& path, Node& n) const {
    n.amplitude = nonNegative(j, "amplitude", path, n.amplitude);
    n.frequency = positive(j, "frequency", path, n.frequency);
    n.octaves = integer(j, "octaves", path, n.octaves, 1, 12);
    n.lacunarity = range(j, "lacunarity", path, n.lacunarity, 1.0, 4.0);
    n.gain = range(j, "gain", path, n.gain, 0.0, 1.0);
    n.seed = integer(j, "seed", path, 0, 0, 1000000);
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
      case NodeType::BoxFrame:
        checkKeys(j, path, {"type", "material", "half_extents", "thickness"});
        n.halfExtents = positiveVec3(j, "half_extents", path, Vec3(0.5));
        n.thickness = positive(j, "thickness", path, 0.05);
        if (n.thickness > std::min({n.halfExtents.x, n.halfExtents.y, n.halfExtents.z}))
          fail(path + "/thickness", "expected a thickness no larger than the smallest half extent");
        break;
      case NodeType::CappedTorus:
        checkKeys(j, path, {"type", "material", "major_radius", "minor_radius", "angle"});
        n.majorRadius = positive(j, "major_radius", path, 1.0);
        n.minorRadius = positive(j, "minor_radius", path, 0.25);
        n.angleDegrees = range(j, "angle", path, 90.0, 0.0, 180.0);
        break;
      case NodeType::Link:
        checkKeys(j, path, {"type", "material", "half_length", "major_radius", "minor_radius"});
        n.halfHeight = nonNegative(j, "half_length", path, 0.3);
        n.majorRadius = positive(j, "major_radius", path, 0.4);
        n.minorRadius = positive(j, "minor_radius", path, 0.1);
        break;
      case NodeType::InfiniteCylinder:
        checkKeys(j, path, {"type", "material", "radius"});
        n.radius = positive(j, "radius", path, 0.5);
        break;
      case NodeType::RoundedCylinder:
        checkKeys(j, path, {"type", "material", "radius", "rounding", "half_height"});
        n.radius = positive(j, "radius", path, 0.5);
        n.halfHeight = positive(j, "half_height", path, 0.5);
        n.rounding = nonNegative(j, "rounding", path, 0.1);
        if (n.rounding > std::min(n.radius, n.halfHeight))
          fail(path + "/rounding", "expected a rounding no larger than the radius and the half height");
        break;
      case NodeType::Cone:
        checkKeys(j, path, {"type", "material", "half_height", "radius1", "radius2"});
        n.halfHeight = positive(j, "half_height", path, 0.5);
        n.radius = nonNegative(j, "radius1", path, 0.5);
        n.radius2 = nonNegative(j, "radius2", path, 0.0);
        if (!(std::max(n.radius, n.radius2) > 0.0)) fail(path + "/radius1", "expected radius1 or radius2 to be positive");
        break;
      case NodeType::RoundCone:
        checkKeys(j, path, {"type", "material", "radius1", "radius2", "height"});
        n.radius = positive(j, "radius1", path, 0.5);
        n.radius2 = positive(j, "radius2", path, 0.2);
        n.halfHeight = positive(j, "height", path, 1.0);
        if (!(std::abs(n.radius - n.radius2) < n.halfHeight))
          fail(path + "/height", "expected a height larger than |radius1 - radius2|");
        break;
      case NodeType::HexPrism:
      case NodeType::TriPrism:
        checkKeys(j, path, {"type", "material", "radius", "half_height"});
        n.radius = positive(j, "radius", path, 0.5);
        n.halfHeight = positive(j, "half_height", path, 0.5);
        break;
      case NodeType::Pyramid:
        checkKeys(j, path, {"type", "material", "height"});
        n.halfHeight = positive(j, "height", path, 1.0);
        break;
      case NodeType::Octahedron:
        checkKeys(j, path, {"type", "material", "radius"});
        n.radius = positive(j, "radius", path, 1.0);
        break;
      case NodeType::Rhombus:
        checkKeys(j, path, {"type", "material", "la", "lb", "half_height", "rounding"});
        n.halfExtents.x = positive(j, "la", path, 0.6);
        n.halfExtents.y = positive(j, "lb", path, 0.3);
        n.halfHeight = positive(j, "half_height", path, 0.1);
        n.rounding = nonNegative(j, "rounding", path, 0.05);
        break;
      case NodeType::Ellipsoid:
        checkKeys(j, path, {"type", "material", "radii"});
        n.halfExtents = positiveVec3(j, "radii", path, Vec3(1.0, 0.6, 0.4));
        break;
      case NodeType::Mandelbulb:
        checkKeys(j, path, {"type", "material", "power", "iterations", "bailout"});
        n.power = range(j, "power", path, 8.0, 2.0, 16.0);
        n.iterations = integer(j, "iterations", path, 8, 1, 64);
        n.bailout = range(j, "bailout", path, 2.0, 1.5, 1e6);
        break;
      case NodeType::Menger:
        checkKeys(j, path, {"type", "material", "iterations", "half_size"});
        n.iterations = integer(j, "iterations", path, 3, 0, 8);
        n.radius = positive(j, "half_size", path, 1.0);
        break;
      case NodeType::Circle:
        checkKeys(j, path, {"type", "material", "radius"});
        n.radius = positive(j, "radius", path, 0.5);
        break;
      case NodeType::Rect:
        checkKeys(j, path, {"type", "material", "half_extents"});
        n.halfExtents = vec2As3(j, "half_extents", path, Vec3(0.5, 0.5, 0.0));
        break;
      case NodeType::Polygon: {
        checkKeys(j, path, {"type", "material", "vertices"});
        if (!j.contains("vertices")) fail(path, "missing member \"vertices\" (an array of [x, y] points)");
        const Json& v = j.at("vertices");
        if (!v.is_array() || v.size() < 3 || v.size() > 256)
          fail(path + "/vertices", "expected an array of 3 to 256 [x, y] points, got " + describe(v));
        for (size_t i = 0; i < v.size(); ++i) {
          std::string vp = path + "/vertices/" + std::to_string(i);
          if (!v[i].is_array() || v[i].size() != 2 || !v[i][0].is_number() || !v[i][1].is_number() ||
              !std::isfinite(v[i][0].get<double>()) || !std::isfinite(v[i][1].get<double>()))
            fail(vp, "expected a point [x, y] of finite numbers, got " + describe(v[i]));
          n.vertices.emplace_back(v[i][0].get<double>(), v[i][1].get<double>());
          if (i > 0 && n.vertices[i] == n.vertices[i - 1]) fail(vp, "expected a point different from the previous one");
        }
        break;
      }
      case NodeType::Union:
      case NodeType::Intersection:
      case NodeType::Difference:
      case NodeType::Xor:
      case NodeType::ChamferUnion:
      case NodeType::ChamferIntersection:
      case NodeType::ChamferDifference:
      case NodeType::SmoothUnion:
      case NodeType::SmoothIntersection:
      case NodeType::SmoothDifference: {
        bool smooth = n.type == NodeType::SmoothUnion || n.type == NodeType::SmoothIntersection ||
                      n.type == NodeType::SmoothDifference;
        bool chamfer = n.type == NodeType::ChamferUnion || n.type == NodeType::ChamferIntersection ||
                       n.type == NodeType::ChamferDifference;
        if (smooth) {
          checkKeys(j, path, {"type", "material", "children", "k", "blend"});
          n.k = positive(j, "k", path, 0.1);
          if (j.contains("blend")) {
            const Json& b = j.at("blend");
            if (b == "polynomial") n.blend = BlendKind::Polynomial;
            else if (b == "exponential") n.blend = BlendKind::Exponential;
            else fail(path + "/blend", "expected \"polynomial\" or \"exponential\", got " + describe(b));
          }
        } else if (chamfer) {
          checkKeys(j, path, {"type", "material", "children", "radius"});
          n.k = positive(j, "radius", path, 0.1);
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
        checkKeys(j, path, {"type", "material", "child", "axis", "degrees", "quaternion", "euler"});
        if (j.contains("euler")) {
          if (j.contains("axis") || j.contains("degrees") || j.contains("quaternion"))
            fail(path + "/euler", "expected one of \"euler\", \"quaternion\" or \"axis\" and \"degrees\"");
          Vec3 e = glm::radians(vec3(j, "euler", path, Vec3(0.0)));
          // intrinsic x, then y, then z: R = Rz Ry Rx
          n.rotation = glm::angleAxis(e.z, Vec3(0, 0, 1)) * glm::angleAxis(e.y, Vec3(0, 1, 0)) * glm::angleAxis(e.x, Vec3(1, 0, 0));
        } else if (j.contains("quaternion")) {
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
        if (j.contains("factor") && j.at("factor").is_array()) {
          n.scale3 = positiveVec3(j, "factor", path, Vec3(1.0));
          n.factor = std::min({n.scale3.x, n.scale3.y, n.scale3.z});
        } else {
          n.factor = positive(j, "factor", path, 1.0);
          n.scale3 = Vec3(n.factor);
        }
        break;
      case NodeType::Repeat: {
        checkKeys(j, path, {"type", "material", "child", "spacing", "limit", "mirrored"});
        n.spacing = positiveVec3(j, "spacing", path, Vec3(1.0));
        if (j.contains("limit")) {
          const Json& l = j.at("limit");
          if (!l.is_array() || l.size() != 3) fail(path + "/limit", "expected an array of 3 integers >= 0 (cells each side), got " + describe(l));
          for (int i = 0; i < 3; ++i) {
            if (!l[i].is_number_integer() || l[i].get<long long>() < 0 || l[i].get<long long>() > 100000)
              fail(path + "/limit/" + std::to_string(i), "expected an integer >= 0, got " + describe(l[i]));
            n.limit[i] = double(l[i].get<long long>());
          }
        }
        n.mirrored = boolean(j, "mirrored", path, false);
        break;
      }
      case NodeType::PolarRepeat:
        checkKeys(j, path, {"type", "material", "child", "count"});
        n.count = integer(j, "count", path, 6, 1, 1024);
        break;
      case NodeType::Elongate:
        checkKeys(j, path, {"type", "material", "child", "elongation"});
        n.elongation = vec3(j, "elongation", path, Vec3(0.0));
        for (int i = 0; i < 3; ++i)
          if (n.elongation[i] < 0) fail(path + "/elongation/" + std::to_string(i), "expected a number >= 0");
        break;
      case NodeType::Twist:
      case NodeType::Bend:
        checkKeys(j, path, {"type", "material", "child", "k"});
        n.k = number(j, "k", path, 1.0);
        break;
      case NodeType::Round:
        checkKeys(j, path, {"type", "material", "child", "radius"});
        n.radius = nonNegative(j, "radius", path, 0.1);
        break;
      case NodeType::Onion:
        checkKeys(j, path, {"type", "material", "child", "thickness"});
        n.thickness = positive(j, "thickness", path, 0.05);
        break;
      case NodeType::Extrude:
        checkKeys(j, path, {"type", "material", "child", "half_height"});
        n.halfHeight = positive(j, "half_height", path, 0.5);
        break;
      case NodeType::Revolve:
        checkKeys(j, path, {"type", "material", "child", "offset"});
        n.radius = nonNegative(j, "offset", path, 0.0);
        break;
      case NodeType::Displace: {
        checkKeys(j, path, {"type", "material", "child", "kind", "amplitude", "frequency", "octaves", "lacunarity", "gain", "seed"});
        if (j.contains("kind")) {
          const Json& b = j.at("kind");
          if (b == "sine") n.displacement = Displacement::Sine;
          else if (b == "noise") n.displacement = Displacement::Noise;
          else fail(path + "/kind", "expected \"sine\" or \"noise\", got " + describe(b));
        }
        parseFbm(j, path, n);
        if (n.displacement == Displacement::Sine && (j.contains("octaves") || j.contains("lacunarity") || j.contains("gain") || j.contains("seed")))
          fail(path + "/kind", "octaves, lacunarity, gain and seed need \"kind\": \"noise\"");
        break;
      }
      case NodeType::Warp:
        checkKeys(j, path, {"type", "material", "child", "amplitude", "frequency", "octaves", "lacunarity", "gain", "seed"});
        n.amplitude = 0.1;
        n.frequency = 2.0;
        parseFbm(j, path, n);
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
