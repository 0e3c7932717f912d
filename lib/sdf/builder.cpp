#include "sdf/builder.h"

#include <functional>
#include <map>

#include "core/error.h"
#include "sdf/scene_write.h"

namespace sdfkit::sdf {
namespace {

[[noreturn]] void fail(const std::string& what) { throw Error(ErrorKind::InvalidInput, "builder: " + what); }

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
  if (children.empty()) fail(std::string(typeName(head.type())) + " needs at least one child");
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

Shape Shape::translate(const Vec3& offset) const { return wrap(Node(Translate{offset})); }

Shape Shape::rotate(const Vec3& axis, double degrees) const {
  Rotate r;
  r.form = Rotate::Form::AxisDegrees;
  r.axis = axis;
  r.degrees = degrees;
  return wrap(Node(r));
}

Shape Shape::rotate(const glm::dquat& q) const {
  Rotate r;
  r.form = Rotate::Form::Quaternion;
  r.quaternion = q;
  return wrap(Node(r));
}

Shape Shape::rotateEuler(const Vec3& degrees) const {
  Rotate r;
  r.form = Rotate::Form::Euler;
  r.euler = degrees;
  return wrap(Node(r));
}

Shape Shape::scale(double factor) const { return wrap(Node(Scale{factor, std::nullopt})); }
Shape Shape::scale(const Vec3& factors) const { return wrap(Node(Scale{1.0, factors})); }

Shape Shape::mirror(const std::string& axes) const {
  Mirror m;
  m.axes = 0;
  for (char c : axes) {
    unsigned bit = c == 'x' ? 1u : c == 'y' ? 2u : c == 'z' ? 4u : 0u;
    if (!bit || (m.axes & bit)) fail("mirror: expected a string of distinct axes from \"x\", \"y\", \"z\", got \"" + axes + "\"");
    m.axes |= bit;
  }
  if (m.axes == 0) fail("mirror: expected at least one axis");
  return wrap(Node(m));
}

Shape Shape::repeat(const Vec3& spacing, const std::optional<glm::ivec3>& limit, bool mirrored) const {
  return wrap(Node(Repeat{spacing, limit, mirrored}));
}

Shape Shape::polarRepeat(int count) const { return wrap(Node(PolarRepeat{count})); }
Shape Shape::elongate(const Vec3& elongation) const { return wrap(Node(Elongate{elongation})); }
Shape Shape::twist(double k) const { return wrap(Node(Twist{{k}})); }
Shape Shape::bend(double k) const { return wrap(Node(Bend{{k}})); }
Shape Shape::round(double radius) const { return wrap(Node(Round{radius})); }
Shape Shape::onion(double thickness) const { return wrap(Node(Onion{thickness})); }
Shape Shape::extrude(double halfHeight) const { return wrap(Node(Extrude{halfHeight})); }
Shape Shape::revolve(double offset) const { return wrap(Node(Revolve{offset})); }

Shape Shape::displace(double amplitude, double frequency) const {
  Displace d;
  d.kind = Displacement::Sine;
  d.amplitude = amplitude;
  d.frequency = frequency;
  return wrap(Node(d));
}

Shape Shape::displaceNoise(double amplitude, double frequency, int octaves, double lacunarity, double gain,
                           int seed) const {
  return wrap(Node(Displace{Displacement::Noise, amplitude, frequency, octaves, lacunarity, gain, seed}));
}

Shape Shape::warp(double amplitude, double frequency, int octaves, double lacunarity, double gain, int seed) const {
  return wrap(Node(Warp{amplitude, frequency, octaves, lacunarity, gain, seed}));
}

// ---- primitives ----

Shape sphere(double radius) { return Shape(Node(Sphere{radius})); }
Shape box(const Vec3& halfExtents) { return Shape(Node(Box{halfExtents})); }
Shape roundBox(const Vec3& halfExtents, double radius) { return Shape(Node(RoundBox{halfExtents, radius})); }
Shape torus(double majorRadius, double minorRadius) { return Shape(Node(Torus{majorRadius, minorRadius})); }
Shape capsule(const Vec3& a, const Vec3& b, double radius) { return Shape(Node(Capsule{a, b, radius})); }
Shape cylinder(double radius, double halfHeight) { return Shape(Node(Cylinder{radius, halfHeight})); }
Shape plane(const Vec3& normal, double offset) { return Shape(Node(Plane{normal, offset})); }
Shape boxFrame(const Vec3& halfExtents, double thickness) { return Shape(Node(BoxFrame{halfExtents, thickness})); }
Shape cappedTorus(double majorRadius, double minorRadius, double angleDegrees) {
  return Shape(Node(CappedTorus{majorRadius, minorRadius, angleDegrees}));
}
Shape link(double halfLength, double majorRadius, double minorRadius) {
  return Shape(Node(Link{halfLength, majorRadius, minorRadius}));
}
Shape infiniteCylinder(double radius) { return Shape(Node(InfiniteCylinder{radius})); }
Shape roundedCylinder(double radius, double rounding, double halfHeight) {
  return Shape(Node(RoundedCylinder{radius, rounding, halfHeight}));
}
Shape cone(double halfHeight, double radius1, double radius2) { return Shape(Node(Cone{halfHeight, radius1, radius2})); }
Shape roundCone(double radius1, double radius2, double height) { return Shape(Node(RoundCone{radius1, radius2, height})); }
Shape hexPrism(double radius, double halfHeight) { return Shape(Node(HexPrism{{radius, halfHeight}})); }
Shape triPrism(double radius, double halfHeight) { return Shape(Node(TriPrism{{radius, halfHeight}})); }
Shape pyramid(double height) { return Shape(Node(Pyramid{height})); }
Shape octahedron(double radius) { return Shape(Node(Octahedron{radius})); }
Shape rhombus(double la, double lb, double halfHeight, double rounding) {
  return Shape(Node(Rhombus{la, lb, halfHeight, rounding}));
}
Shape ellipsoid(const Vec3& radii) { return Shape(Node(Ellipsoid{radii})); }
Shape gyroid(double period, double thickness) { return Shape(Node(Gyroid{{period, thickness}})); }
Shape schwarzP(double period, double thickness) { return Shape(Node(SchwarzP{{period, thickness}})); }
Shape mandelbulb(double power, int iterations, double bailout) { return Shape(Node(Mandelbulb{power, iterations, bailout})); }
Shape menger(int iterations, double halfSize) { return Shape(Node(Menger{iterations, halfSize})); }
Shape circle(double radius) { return Shape(Node(Circle{radius})); }
Shape rect(const glm::dvec2& halfExtents) { return Shape(Node(Rect{halfExtents})); }
Shape polygon(const std::vector<glm::dvec2>& vertices) { return Shape(Node(Polygon{vertices})); }
Shape meshFile(const std::string& path, MeshSign sign, double voxelSize) {
  MeshFile m;
  m.path = path;
  m.sign = sign;
  m.voxelSize = voxelSize;
  return Shape(Node(m));
}

Shape gridFile(const std::string& path) {
  GridFile g;
  g.path = path;
  return Shape(Node(g));
}

Shape custom(std::shared_ptr<const CustomFunction> function, const Aabb& bounds, double lipschitz, std::string name) {
  Custom c;
  c.function = std::move(name);
  c.min = bounds.min;
  c.max = bounds.max;
  c.lipschitz = lipschitz;
  c.impl = std::move(function);
  return Shape(Node(std::move(c)));
}

// ---- combinators ----

namespace {

template <class T>
Shape binary(const Shape& a, const Shape& b) {
  if (std::holds_alternative<T>(a.node().params) && a.node().material < 0) return a.appended(b);
  return Shape::combine(Node(T{}), {a, b});
}

template <class T>
Shape blended(const std::vector<Shape>& children, double k, BlendKind blend) {
  return Shape::combine(Node(T{{k, blend}}), children);
}

template <class T>
Shape chamfered(const std::vector<Shape>& children, double radius) {
  return Shape::combine(Node(T{{radius}}), children);
}

}  // namespace

Shape operator|(const Shape& a, const Shape& b) { return binary<Union>(a, b); }
Shape operator&(const Shape& a, const Shape& b) { return binary<Intersection>(a, b); }
Shape operator-(const Shape& a, const Shape& b) { return binary<Difference>(a, b); }
Shape operator^(const Shape& a, const Shape& b) { return binary<Xor>(a, b); }
Shape unionOf(const std::vector<Shape>& c) { return Shape::combine(Node(Union{}), c); }
Shape intersectionOf(const std::vector<Shape>& c) { return Shape::combine(Node(Intersection{}), c); }
Shape differenceOf(const std::vector<Shape>& c) { return Shape::combine(Node(Difference{}), c); }
Shape xorOf(const std::vector<Shape>& c) { return Shape::combine(Node(Xor{}), c); }

Shape smoothUnion(const Shape& a, const Shape& b, double k, BlendKind blend) { return blended<SmoothUnion>({a, b}, k, blend); }
Shape smoothIntersection(const Shape& a, const Shape& b, double k, BlendKind blend) { return blended<SmoothIntersection>({a, b}, k, blend); }
Shape smoothDifference(const Shape& a, const Shape& b, double k, BlendKind blend) { return blended<SmoothDifference>({a, b}, k, blend); }
Shape smoothUnion(const std::vector<Shape>& c, double k, BlendKind blend) { return blended<SmoothUnion>(c, k, blend); }
Shape smoothIntersection(const std::vector<Shape>& c, double k, BlendKind blend) { return blended<SmoothIntersection>(c, k, blend); }
Shape smoothDifference(const std::vector<Shape>& c, double k, BlendKind blend) { return blended<SmoothDifference>(c, k, blend); }
Shape chamferUnion(const Shape& a, const Shape& b, double r) { return chamfered<ChamferUnion>({a, b}, r); }
Shape chamferIntersection(const Shape& a, const Shape& b, double r) { return chamfered<ChamferIntersection>({a, b}, r); }
Shape chamferDifference(const Shape& a, const Shape& b, double r) { return chamfered<ChamferDifference>({a, b}, r); }
Shape chamferUnion(const std::vector<Shape>& c, double r) { return chamfered<ChamferUnion>(c, r); }
Shape chamferIntersection(const std::vector<Shape>& c, double r) { return chamfered<ChamferIntersection>(c, r); }
Shape chamferDifference(const std::vector<Shape>& c, double r) { return chamfered<ChamferDifference>(c, r); }

// ---- scenes ----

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
    if (found >= 0 && ref.definition && !sameMaterial(scene.materials[static_cast<size_t>(found)], *ref.definition))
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
  // Custom functions travel by name through the text.
  std::map<std::string, std::shared_ptr<const CustomFunction>> functions;
  forEachNode(scene.root, [&](Node& n) {
    if (const Custom* c = n.tryAs<Custom>()) {
      auto [it, added] = functions.emplace(c->function, c->impl);
      if (!added && it->second != c->impl)
        fail("two custom functions are named \"" + c->function + "\" (give each its own name)");
    }
  });
  // One set of rules: the reader's. Reading back the written scene validates every parameter and
  // sets the JSON paths; the result equals `scene` (tests/sdf/scene_write_test.cpp).
  Resolvers resolvers;
  resolvers.custom = [&](const std::string& name) {
    auto it = functions.find(name);
    return it == functions.end() ? nullptr : it->second;
  };
  resolvers.files = options.files;
  return parseScene(writeScene(scene), options.sourceName, resolvers);
}

}  // namespace sdfkit::sdf
