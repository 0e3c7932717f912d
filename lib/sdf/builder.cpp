#include "sdf/builder.h"

#include <functional>

#include "core/error.h"

namespace sdfkit::sdf {
namespace {

[[noreturn]] void fail(const std::string& what) { throw Error(ErrorKind::InvalidInput, "builder: " + what); }

Node leaf(NodeType type) {
  Node n;
  n.type = type;
  return n;
}

bool sameMaterial(const Material& a, const Material& b) {
  return a.name == b.name && a.baseColor == b.baseColor && a.metallic == b.metallic && a.roughness == b.roughness;
}

void forEachNode(Node& n, const std::function<void(Node&)>& f) {
  f(n);
  for (Node& c : n.children) forEachNode(c, f);
}

}  // namespace

Shape::Shape(Node node) : node_(std::move(node)) {
  forEachNode(node_, [](Node& n) { n.material = -1; });
}

std::vector<std::string> Shape::materialNames() const {
  std::vector<std::string> names;
  for (const MaterialRef& m : materials_) names.push_back(m.name);
  return names;
}

int Shape::materialSlot(const std::string& name, const std::optional<Material>& definition) {
  for (size_t i = 0; i < materials_.size(); ++i) {
    MaterialRef& m = materials_[i];
    if (m.name != name) continue;
    if (definition) {
      if (m.definition && !sameMaterial(*m.definition, *definition))
        fail("material \"" + name + "\" is defined twice with different parameters");
      m.definition = definition;
    }
    return static_cast<int>(i);
  }
  materials_.push_back({name, definition});
  return static_cast<int>(materials_.size() - 1);
}

void Shape::adopt(Node node, const std::vector<MaterialRef>& materials) {
  std::vector<int> slot;
  for (const MaterialRef& m : materials) slot.push_back(materialSlot(m.name, m.definition));
  forEachNode(node, [&](Node& n) {
    if (n.material >= 0) n.material = slot[static_cast<size_t>(n.material)];
  });
  node_.children.push_back(std::move(node));
}

Shape Shape::wrap(Node node) const {
  Shape s(Node{});
  s.node_ = std::move(node);
  s.node_.children.clear();
  s.adopt(node_, materials_);
  return s;
}

Shape Shape::combine(Node head, const std::vector<Shape>& children) {
  if (children.empty()) fail(std::string(typeName(head.type)) + " needs at least one child");
  head.children.clear();
  head.material = -1;
  Shape s(std::move(head));
  for (const Shape& c : children) s.adopt(c.node_, c.materials_);
  return s;
}

Shape Shape::appended(const Shape& child) const {
  Shape s = *this;
  s.adopt(child.node_, child.materials_);
  return s;
}

Shape Shape::material(const std::string& name) const {
  Shape s = *this;
  s.node_.material = s.materialSlot(name, std::nullopt);
  return s;
}

Shape Shape::material(const Material& m) const {
  Shape s = *this;
  s.node_.material = s.materialSlot(m.name, m);
  return s;
}

// ---- transforms ----

Shape Shape::translate(const Vec3& offset) const {
  Node n = leaf(NodeType::Translate);
  n.offset = offset;
  return wrap(n);
}

Shape Shape::rotate(const Vec3& axis, double degrees) const {
  double len = glm::length(axis);
  if (!(len > 1e-12)) fail("rotate: expected a non-zero axis vector");
  Node n = leaf(NodeType::Rotate);
  n.rotation = glm::angleAxis(glm::radians(degrees), axis / len);
  return wrap(n);
}

Shape Shape::rotate(const glm::dquat& q) const {
  double len = glm::length(q);
  if (!(len > 1e-12)) fail("rotate: expected a non-zero quaternion");
  Node n = leaf(NodeType::Rotate);
  n.rotation = q / len;
  return wrap(n);
}

Shape Shape::rotateEuler(const Vec3& degrees) const {
  Vec3 e = glm::radians(degrees);
  Node n = leaf(NodeType::Rotate);
  n.rotation = glm::angleAxis(e.z, Vec3(0, 0, 1)) * glm::angleAxis(e.y, Vec3(0, 1, 0)) * glm::angleAxis(e.x, Vec3(1, 0, 0));
  return wrap(n);
}

Shape Shape::scale(double factor) const {
  Node n = leaf(NodeType::Scale);
  n.factor = factor;
  n.scale3 = Vec3(factor);
  return wrap(n);
}

Shape Shape::scale(const Vec3& factors) const {
  Node n = leaf(NodeType::Scale);
  n.scale3 = factors;
  n.factor = std::min({factors.x, factors.y, factors.z});
  return wrap(n);
}

Shape Shape::mirror(const std::string& axes) const {
  Node n = leaf(NodeType::Mirror);
  n.mirrorAxes = 0;
  for (char c : axes) {
    unsigned bit = c == 'x' ? 1u : c == 'y' ? 2u : c == 'z' ? 4u : 0u;
    if (!bit || (n.mirrorAxes & bit)) fail("mirror: expected a string of distinct axes from \"x\", \"y\", \"z\", got \"" + axes + "\"");
    n.mirrorAxes |= bit;
  }
  if (n.mirrorAxes == 0) fail("mirror: expected at least one axis");
  return wrap(n);
}

Shape Shape::repeat(const Vec3& spacing, const std::optional<glm::ivec3>& limit, bool mirrored) const {
  Node n = leaf(NodeType::Repeat);
  n.spacing = spacing;
  if (limit) n.limit = Vec3(*limit);
  n.mirrored = mirrored;
  return wrap(n);
}

Shape Shape::polarRepeat(int count) const {
  Node n = leaf(NodeType::PolarRepeat);
  n.count = count;
  return wrap(n);
}

Shape Shape::elongate(const Vec3& elongation) const {
  Node n = leaf(NodeType::Elongate);
  n.elongation = elongation;
  return wrap(n);
}

Shape Shape::twist(double k) const {
  Node n = leaf(NodeType::Twist);
  n.k = k;
  return wrap(n);
}

Shape Shape::bend(double k) const {
  Node n = leaf(NodeType::Bend);
  n.k = k;
  return wrap(n);
}

Shape Shape::round(double radius) const {
  Node n = leaf(NodeType::Round);
  n.radius = radius;
  return wrap(n);
}

Shape Shape::onion(double thickness) const {
  Node n = leaf(NodeType::Onion);
  n.thickness = thickness;
  return wrap(n);
}

Shape Shape::extrude(double halfHeight) const {
  Node n = leaf(NodeType::Extrude);
  n.halfHeight = halfHeight;
  return wrap(n);
}

Shape Shape::revolve(double offset) const {
  Node n = leaf(NodeType::Revolve);
  n.radius = offset;
  return wrap(n);
}

Shape Shape::displace(double amplitude, double frequency) const {
  Node n = leaf(NodeType::Displace);
  n.displacement = Displacement::Sine;
  n.amplitude = amplitude;
  n.frequency = frequency;
  return wrap(n);
}

Shape Shape::displaceNoise(double amplitude, double frequency, int octaves, double lacunarity, double gain,
                           int seed) const {
  Node n = leaf(NodeType::Displace);
  n.displacement = Displacement::Noise;
  n.amplitude = amplitude;
  n.frequency = frequency;
  n.octaves = octaves;
  n.lacunarity = lacunarity;
  n.gain = gain;
  n.seed = seed;
  return wrap(n);
}

Shape Shape::warp(double amplitude, double frequency, int octaves, double lacunarity, double gain, int seed) const {
  Node n = leaf(NodeType::Warp);
  n.amplitude = amplitude;
  n.frequency = frequency;
  n.octaves = octaves;
  n.lacunarity = lacunarity;
  n.gain = gain;
  n.seed = seed;
  return wrap(n);
}

// ---- primitives ----

Shape sphere(double radius) {
  Node n = leaf(NodeType::Sphere);
  n.radius = radius;
  return Shape(n);
}

Shape box(const Vec3& halfExtents) {
  Node n = leaf(NodeType::Box);
  n.halfExtents = halfExtents;
  return Shape(n);
}

Shape roundBox(const Vec3& halfExtents, double radius) {
  Node n = leaf(NodeType::RoundBox);
  n.halfExtents = halfExtents;
  n.radius = radius;
  return Shape(n);
}

Shape torus(double majorRadius, double minorRadius) {
  Node n = leaf(NodeType::Torus);
  n.majorRadius = majorRadius;
  n.minorRadius = minorRadius;
  return Shape(n);
}

Shape capsule(const Vec3& a, const Vec3& b, double radius) {
  Node n = leaf(NodeType::Capsule);
  n.a = a;
  n.b = b;
  n.radius = radius;
  return Shape(n);
}

Shape cylinder(double radius, double halfHeight) {
  Node n = leaf(NodeType::Cylinder);
  n.radius = radius;
  n.halfHeight = halfHeight;
  return Shape(n);
}

Shape plane(const Vec3& normal, double offset) {
  double len = glm::length(normal);
  if (!(len > 1e-12)) fail("plane: expected a non-zero normal vector");
  Node n = leaf(NodeType::Plane);
  n.normal = normal / len;
  n.planeOffset = offset;
  return Shape(n);
}

Shape boxFrame(const Vec3& halfExtents, double thickness) {
  Node n = leaf(NodeType::BoxFrame);
  n.halfExtents = halfExtents;
  n.thickness = thickness;
  return Shape(n);
}

Shape cappedTorus(double majorRadius, double minorRadius, double angleDegrees) {
  Node n = leaf(NodeType::CappedTorus);
  n.majorRadius = majorRadius;
  n.minorRadius = minorRadius;
  n.angleDegrees = angleDegrees;
  return Shape(n);
}

Shape link(double halfLength, double majorRadius, double minorRadius) {
  Node n = leaf(NodeType::Link);
  n.halfHeight = halfLength;
  n.majorRadius = majorRadius;
  n.minorRadius = minorRadius;
  return Shape(n);
}

Shape infiniteCylinder(double radius) {
  Node n = leaf(NodeType::InfiniteCylinder);
  n.radius = radius;
  return Shape(n);
}

Shape roundedCylinder(double radius, double rounding, double halfHeight) {
  Node n = leaf(NodeType::RoundedCylinder);
  n.radius = radius;
  n.rounding = rounding;
  n.halfHeight = halfHeight;
  return Shape(n);
}

Shape cone(double halfHeight, double radius1, double radius2) {
  Node n = leaf(NodeType::Cone);
  n.halfHeight = halfHeight;
  n.radius = radius1;
  n.radius2 = radius2;
  return Shape(n);
}

Shape roundCone(double radius1, double radius2, double height) {
  Node n = leaf(NodeType::RoundCone);
  n.radius = radius1;
  n.radius2 = radius2;
  n.halfHeight = height;
  return Shape(n);
}

Shape hexPrism(double radius, double halfHeight) {
  Node n = leaf(NodeType::HexPrism);
  n.radius = radius;
  n.halfHeight = halfHeight;
  return Shape(n);
}

Shape triPrism(double radius, double halfHeight) {
  Node n = leaf(NodeType::TriPrism);
  n.radius = radius;
  n.halfHeight = halfHeight;
  return Shape(n);
}

Shape pyramid(double height) {
  Node n = leaf(NodeType::Pyramid);
  n.halfHeight = height;
  return Shape(n);
}

Shape octahedron(double radius) {
  Node n = leaf(NodeType::Octahedron);
  n.radius = radius;
  return Shape(n);
}

Shape rhombus(double la, double lb, double halfHeight, double rounding) {
  Node n = leaf(NodeType::Rhombus);
  n.halfExtents.x = la;
  n.halfExtents.y = lb;
  n.halfHeight = halfHeight;
  n.rounding = rounding;
  return Shape(n);
}

Shape ellipsoid(const Vec3& radii) {
  Node n = leaf(NodeType::Ellipsoid);
  n.halfExtents = radii;
  return Shape(n);
}

Shape gyroid(double period, double thickness) {
  Node n = leaf(NodeType::Gyroid);
  n.period = period;
  n.thickness = thickness;
  return Shape(n);
}

Shape schwarzP(double period, double thickness) {
  Node n = leaf(NodeType::SchwarzP);
  n.period = period;
  n.thickness = thickness;
  return Shape(n);
}

Shape mandelbulb(double power, int iterations, double bailout) {
  Node n = leaf(NodeType::Mandelbulb);
  n.power = power;
  n.iterations = iterations;
  n.bailout = bailout;
  return Shape(n);
}

Shape menger(int iterations, double halfSize) {
  Node n = leaf(NodeType::Menger);
  n.iterations = iterations;
  n.radius = halfSize;
  return Shape(n);
}

Shape circle(double radius) {
  Node n = leaf(NodeType::Circle);
  n.radius = radius;
  return Shape(n);
}

Shape rect(const glm::dvec2& halfExtents) {
  Node n = leaf(NodeType::Rect);
  n.halfExtents = Vec3(halfExtents, 0.0);
  return Shape(n);
}

Shape polygon(const std::vector<glm::dvec2>& vertices) {
  Node n = leaf(NodeType::Polygon);
  n.vertices = vertices;
  return Shape(n);
}

// ---- combinators ----

namespace {

Shape binary(NodeType type, const Shape& a, const Shape& b) {
  if (a.node().type == type && a.node().material < 0) return a.appended(b);
  return Shape::combine(leaf(type), {a, b});
}

Shape blended(NodeType type, const std::vector<Shape>& children, double k, BlendKind blend) {
  Node n = leaf(type);
  n.k = k;
  n.blend = blend;
  return Shape::combine(n, children);
}

Shape chamfered(NodeType type, const std::vector<Shape>& children, double radius) {
  Node n = leaf(type);
  n.k = radius;
  return Shape::combine(n, children);
}

}  // namespace

Shape operator|(const Shape& a, const Shape& b) { return binary(NodeType::Union, a, b); }
Shape operator&(const Shape& a, const Shape& b) { return binary(NodeType::Intersection, a, b); }
Shape operator-(const Shape& a, const Shape& b) { return binary(NodeType::Difference, a, b); }
Shape operator^(const Shape& a, const Shape& b) { return binary(NodeType::Xor, a, b); }
Shape unionOf(const std::vector<Shape>& c) { return Shape::combine(leaf(NodeType::Union), c); }
Shape intersectionOf(const std::vector<Shape>& c) { return Shape::combine(leaf(NodeType::Intersection), c); }
Shape differenceOf(const std::vector<Shape>& c) { return Shape::combine(leaf(NodeType::Difference), c); }
Shape xorOf(const std::vector<Shape>& c) { return Shape::combine(leaf(NodeType::Xor), c); }

Shape smoothUnion(const Shape& a, const Shape& b, double k, BlendKind blend) { return blended(NodeType::SmoothUnion, {a, b}, k, blend); }
Shape smoothIntersection(const Shape& a, const Shape& b, double k, BlendKind blend) { return blended(NodeType::SmoothIntersection, {a, b}, k, blend); }
Shape smoothDifference(const Shape& a, const Shape& b, double k, BlendKind blend) { return blended(NodeType::SmoothDifference, {a, b}, k, blend); }
Shape smoothUnion(const std::vector<Shape>& c, double k, BlendKind blend) { return blended(NodeType::SmoothUnion, c, k, blend); }
Shape smoothIntersection(const std::vector<Shape>& c, double k, BlendKind blend) { return blended(NodeType::SmoothIntersection, c, k, blend); }
Shape smoothDifference(const std::vector<Shape>& c, double k, BlendKind blend) { return blended(NodeType::SmoothDifference, c, k, blend); }
Shape chamferUnion(const Shape& a, const Shape& b, double r) { return chamfered(NodeType::ChamferUnion, {a, b}, r); }
Shape chamferIntersection(const Shape& a, const Shape& b, double r) { return chamfered(NodeType::ChamferIntersection, {a, b}, r); }
Shape chamferDifference(const Shape& a, const Shape& b, double r) { return chamfered(NodeType::ChamferDifference, {a, b}, r); }
Shape chamferUnion(const std::vector<Shape>& c, double r) { return chamfered(NodeType::ChamferUnion, c, r); }
Shape chamferIntersection(const std::vector<Shape>& c, double r) { return chamfered(NodeType::ChamferIntersection, c, r); }
Shape chamferDifference(const std::vector<Shape>& c, double r) { return chamfered(NodeType::ChamferDifference, c, r); }

// ---- scenes ----

namespace {

void setPaths(Node& n, const std::string& path) {
  n.jsonPath = path;
  if (isTransform(n.type)) {
    setPaths(n.children[0], path + "/child");
  } else {
    for (size_t i = 0; i < n.children.size(); ++i) setPaths(n.children[i], path + "/children/" + std::to_string(i));
  }
}

}  // namespace

Scene makeScene(const Shape& shape, const SceneOptions& options) {
  Scene scene;
  scene.sourceName = options.sourceName;
  scene.bounds = options.bounds;
  scene.camera = options.camera;
  for (const Material& m : options.materials) {
    for (const Material& have : scene.materials)
      if (have.name == m.name) fail("material \"" + m.name + "\" is listed twice");
    scene.materials.push_back(m);
  }
  std::vector<int> index;  // shape's material slot -> scene table index
  for (const Shape::MaterialRef& ref : shape.materials_) {
    int found = -1;
    for (size_t i = 1; i < scene.materials.size(); ++i)
      if (scene.materials[i].name == ref.name) found = static_cast<int>(i);
    if (found >= 0 && ref.definition && !sameMaterial(scene.materials[found], *ref.definition))
      fail("material \"" + ref.name + "\" is defined twice with different parameters");
    if (found < 0) {
      if (!ref.definition) fail("material \"" + ref.name + "\" is named but not defined (give it in SceneOptions::materials)");
      scene.materials.push_back(*ref.definition);
      found = static_cast<int>(scene.materials.size() - 1);
    }
    index.push_back(found);
  }
  scene.root = shape.node_;
  forEachNode(scene.root, [&](Node& n) {
    if (n.material >= 0) n.material = index[static_cast<size_t>(n.material)];
  });
  setPaths(scene.root, "/sdf");
  return scene;
}

}  // namespace sdfkit::sdf
