// The signed distance to a triangle mesh: CGAL's AABB tree finds the closest triangle, the
// closest point and its feature (face, edge, vertex) come from Ericson's region test, the sign
// from the feature's angle-weighted pseudonormal or from the generalised winding number
// (a bounding-volume hierarchy with dipole moments: Barill et al. 2018, "Fast winding numbers
// for soups and clouds").
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <limits>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include "core/parallel.h"
#include "core/error.h"
#include "fields/fields.h"
#include "mesh/self_intersections.h"

namespace sdfkit::fields {

namespace {
using K = CGAL::Simple_cartesian<double>;
using Triangle = K::Triangle_3;
using TriIter = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<K, TriIter>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;

constexpr double kPi = 3.14159265358979323846;

uint64_t edgeKey(uint32_t a, uint32_t b) { return a < b ? (uint64_t(a) << 32) | b : (uint64_t(b) << 32) | a; }

/// Closest point of triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5) and its
/// feature: 0..2 vertex a, b, c; 3..5 edge ab, bc, ca; 6 the face.
Vec3 closestOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, int& feature) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) { feature = 0; return a; }
  const Vec3 bp = p - b;
  const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) { feature = 1; return b; }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) { feature = 3; return a + ab * (d1 / (d1 - d3)); }
  const Vec3 cp = p - c;
  const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) { feature = 2; return c; }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) { feature = 5; return a + ac * (d2 / (d2 - d6)); }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    feature = 4;
    return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  }
  feature = 6;
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

/// Solid angle of triangle abc seen from p, divided by 4 pi (Van Oosterom & Strackee 1983).
double solidAngleOver4Pi(const Vec3& p, const Vec3& a0, const Vec3& b0, const Vec3& c0) {
  const Vec3 a = a0 - p, b = b0 - p, c = c0 - p;
  const double la = glm::length(a), lb = glm::length(b), lc = glm::length(c);
  const double det = glm::dot(a, glm::cross(b, c));
  const double den = la * lb * lc + glm::dot(a, b) * lc + glm::dot(b, c) * la + glm::dot(c, a) * lb;
  return std::atan2(det, den) / (2.0 * kPi);
}

struct BvhNode {
  Vec3 lo{0.0}, hi{0.0};
  Vec3 centre{0.0};       ///< area-weighted centroid of the node's triangles
  Vec3 areaNormal{0.0};   ///< sum of the triangles' area vectors (half the cross products)
  double radius = 0.0;    ///< of the ball about centre holding every vertex of the node
  /// Second-order moment: sum over the triangles of area * n (centroid - centre)^T (row: n's axis).
  double moment[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  uint32_t first = 0, count = 0;  ///< leaf: triangles order[first, first + count)
  uint32_t left = 0, right = 0;   ///< inner node: children (count == 0)
};
}  // namespace

struct MeshSdf::Impl {
  std::vector<Vec3> positions;              ///< welded, double precision
  std::vector<std::array<uint32_t, 3>> tris;  ///< triangles of non-zero area
  std::vector<Triangle> cgalTris;           ///< the same, for the tree
  std::vector<Vec3> faceNormals;            ///< unit
  std::vector<Vec3> vertexNormals;          ///< angle-weighted pseudonormals (not normalised)
  std::unordered_map<uint64_t, Vec3> edgeNormals;  ///< sum of the adjacent faces' normals
  Tree tree;
  std::vector<BvhNode> bvh;
  std::vector<uint32_t> order;              ///< triangle indices in BVH leaf order
  sdf::MeshSign sign = sdf::MeshSign::Auto;
  MeshDiagnosis diagnosis;
  Aabb bounds;

  uint32_t build(uint32_t first, uint32_t count) {
    BvhNode node;
    node.lo = Vec3(std::numeric_limits<double>::infinity());
    node.hi = -node.lo;
    double area = 0.0;
    Vec3 weighted(0.0);
    for (uint32_t i = first; i < first + count; ++i) {
      const auto& t = tris[order[i]];
      const Vec3 &a = positions[t[0]], &b = positions[t[1]], &c = positions[t[2]];
      const Vec3 av = 0.5 * glm::cross(b - a, c - a);
      const double ar = glm::length(av);
      node.areaNormal += av;
      area += ar;
      weighted += ar * (a + b + c) / 3.0;
      for (const Vec3* v : {&a, &b, &c}) node.lo = glm::min(node.lo, *v), node.hi = glm::max(node.hi, *v);
    }
    node.centre = area > 0 ? weighted / area : 0.5 * (node.lo + node.hi);
    for (uint32_t i = first; i < first + count; ++i) {
      const auto& t = tris[order[i]];
      for (uint32_t v : t) node.radius = std::max(node.radius, glm::length(positions[v] - node.centre));
      const Vec3 &a = positions[t[0]], &b = positions[t[1]], &c = positions[t[2]];
      const Vec3 av = 0.5 * glm::cross(b - a, c - a);
      const Vec3 off = (a + b + c) / 3.0 - node.centre;
      for (int j = 0; j < 3; ++j)
        for (int k = 0; k < 3; ++k) node.moment[j][k] += av[j] * off[k];
    }
    const uint32_t index = uint32_t(bvh.size());
    bvh.push_back(node);
    if (count <= 8) {
      bvh[index].first = first;
      bvh[index].count = count;
      return index;
    }
    const Vec3 ext = node.hi - node.lo;
    const int axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : (ext.y >= ext.z ? 1 : 2);
    const uint32_t mid = first + count / 2;
    auto centroid = [&](uint32_t t) {
      return positions[tris[t][0]][axis] + positions[tris[t][1]][axis] + positions[tris[t][2]][axis];
    };
    std::nth_element(order.begin() + first, order.begin() + mid, order.begin() + first + count,
                     [&](uint32_t a, uint32_t b) { return centroid(a) < centroid(b) || (centroid(a) == centroid(b) && a < b); });
    const uint32_t l = build(first, mid - first);
    const uint32_t r = build(mid, first + count - mid);
    bvh[index].left = l;
    bvh[index].right = r;
    return index;
  }

  double winding(const Vec3& p) const {
    constexpr double kBeta = 3.0;  // Barill et al.'s accuracy parameter (they use 2; 3 keeps the error under 0.01 on the test meshes, 2 gave 0.03)
    double w = 0.0;
    uint32_t stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const BvhNode& nd = bvh[stack[--top]];
      const Vec3 r = nd.centre - p;
      const double dist = glm::length(r);
      if (dist > kBeta * nd.radius) {
        // Taylor expansion of the dipole kernel d / (4 pi |d|^3) about the centre, d = centre - p:
        // order 1 (the area vector) and order 2 (the moment against the kernel's Jacobian).
        const double inv3 = 1.0 / (dist * dist * dist), inv5 = inv3 / (dist * dist);
        const double trace = nd.moment[0][0] + nd.moment[1][1] + nd.moment[2][2];
        double dMd = 0.0;
        for (int j = 0; j < 3; ++j)
          for (int k = 0; k < 3; ++k) dMd += r[j] * nd.moment[j][k] * r[k];
        w += (glm::dot(nd.areaNormal, r) * inv3 + trace * inv3 - 3.0 * dMd * inv5) / (4.0 * kPi);
      } else if (nd.count > 0) {
        for (uint32_t i = nd.first; i < nd.first + nd.count; ++i) {
          const auto& t = tris[order[i]];
          w += solidAngleOver4Pi(p, positions[t[0]], positions[t[1]], positions[t[2]]);
        }
      } else if (top + 2 <= 128) {
        stack[top++] = nd.left;
        stack[top++] = nd.right;
      }
    }
    return w;
  }

  double signedDistance(const Vec3& p, Vec3* gradient) const {
    const auto hit = tree.closest_point_and_primitive(K::Point_3(p.x, p.y, p.z));
    const size_t t = size_t(hit.second - cgalTris.begin());
    const auto& tri = tris[t];
    int feature = 6;
    const Vec3 q = closestOnTriangle(p, positions[tri[0]], positions[tri[1]], positions[tri[2]], feature);
    const Vec3 d = p - q;
    const double dist = glm::length(d);
    bool inside;
    if (sign == sdf::MeshSign::Winding) {
      inside = winding(p) >= 0.5;
    } else {
      Vec3 n;
      if (feature < 3) n = vertexNormals[tri[size_t(feature)]];
      else if (feature < 6) {
        const int e = feature - 3;
        auto it = edgeNormals.find(edgeKey(tri[size_t(e)], tri[size_t((e + 1) % 3)]));
        n = it == edgeNormals.end() ? faceNormals[t] : it->second;
      } else n = faceNormals[t];
      inside = glm::dot(d, n) < 0.0;
    }
    if (gradient) *gradient = dist > 0.0 ? (inside ? -d : d) / dist : faceNormals[t];  // on the surface: outward
    return inside ? -dist : dist;
  }
};

bool MeshDiagnosis::watertight() const {
  return topology.closed() && topology.manifold() && topology.oriented() && selfIntersectionsChecked && selfIntersections == 0;
}

std::string MeshDiagnosis::problems() const {
  std::vector<std::string> p;
  auto add = [&](size_t n, const char* what) {
    if (n) p.push_back(std::to_string(n) + " " + what);
  };
  add(topology.boundaryEdges, topology.boundaryEdges == 1 ? "boundary edge (a hole)" : "boundary edges (holes)");
  add(topology.nonManifoldEdges, "non-manifold edges");
  add(topology.nonManifoldVertices, "non-manifold vertices");
  add(topology.misorientedEdges, "inconsistently oriented edges");
  add(selfIntersections, "self-intersecting triangle pairs");
  std::string s;
  for (size_t i = 0; i < p.size(); ++i) s += (i ? ", " : "") + p[i];
  return s;
}

namespace {
/// Bit-identical positions merged, triangles that repeat a vertex dropped.
mesh::Mesh welded(const mesh::Mesh& in, size_t* merged) {
  mesh::Mesh out;
  struct Hash {
    size_t operator()(const Vec3f& v) const {
      uint32_t b[3];
      std::memcpy(b, &v, sizeof b);
      return (size_t(b[0]) * 73856093u) ^ (size_t(b[1]) * 19349663u) ^ (size_t(b[2]) * 83492791u);
    }
  };
  std::unordered_map<Vec3f, uint32_t, Hash> index;
  std::vector<uint32_t> remap(in.positions.size());
  for (size_t i = 0; i < in.positions.size(); ++i) {
    Vec3f v = in.positions[i];
    if (v.x == 0.0f) v.x = 0.0f;  // -0 and +0 are one position
    if (v.y == 0.0f) v.y = 0.0f;
    if (v.z == 0.0f) v.z = 0.0f;
    auto [it, added] = index.emplace(v, uint32_t(out.positions.size()));
    if (added) out.positions.push_back(v);
    remap[i] = it->second;
  }
  if (merged) *merged = in.positions.size() - out.positions.size();
  for (size_t t = 0; t + 2 < in.indices.size(); t += 3) {
    const uint32_t a = remap[in.indices[t]], b = remap[in.indices[t + 1]], c = remap[in.indices[t + 2]];
    if (a == b || b == c || a == c) continue;
    out.indices.insert(out.indices.end(), {a, b, c});
  }
  return out;
}

MeshDiagnosis diagnoseWelded(const mesh::Mesh& w) {
  MeshDiagnosis d;
  d.topology = mesh::analyzeTopology(w);
  if (d.topology.closed() && d.topology.manifold() && d.topology.oriented()) {
    d.selfIntersections = mesh::selfIntersectingPairs(w).size();
    d.selfIntersectionsChecked = true;
  }
  return d;
}
}  // namespace

MeshDiagnosis diagnose(const mesh::Mesh& m) {
  size_t merged = 0;
  MeshDiagnosis d = diagnoseWelded(welded(m, &merged));
  d.weldedVertices = merged;
  return d;
}

MeshSdf::MeshSdf(const mesh::Mesh& m, sdf::MeshSign sign) : impl_(std::make_unique<Impl>()) {
  Impl& im = *impl_;
  for (const Vec3f& v : m.positions)
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z))
      throw Error(ErrorKind::InvalidInput, "the mesh has a vertex that is not a finite point");
  if (m.triangleCount() == 0)
    throw Error(ErrorKind::InvalidInput, mesh::noTrianglesMessage(m) + "; expected a triangle mesh");
  size_t merged = 0;
  const mesh::Mesh w = welded(m, &merged);
  im.diagnosis = diagnoseWelded(w);
  im.diagnosis.weldedVertices = merged;
  im.sign = sign == sdf::MeshSign::Auto ? (im.diagnosis.watertight() ? sdf::MeshSign::Pseudonormal : sdf::MeshSign::Winding)
                                        : sign;
  im.positions.reserve(w.positions.size());
  for (const Vec3f& v : w.positions) im.positions.emplace_back(v);
  im.vertexNormals.assign(im.positions.size(), Vec3(0.0));
  im.bounds = Aabb{Vec3(std::numeric_limits<double>::infinity()), Vec3(-std::numeric_limits<double>::infinity())};
  for (size_t t = 0; t + 2 < w.indices.size(); t += 3) {
    const std::array<uint32_t, 3> tri{w.indices[t], w.indices[t + 1], w.indices[t + 2]};
    const Vec3 &a = im.positions[tri[0]], &b = im.positions[tri[1]], &c = im.positions[tri[2]];
    const Vec3 cr = glm::cross(b - a, c - a);
    const double len = glm::length(cr);
    if (!(len > 0.0)) continue;  // no area: its points lie on its neighbours' edges
    const Vec3 n = cr / len;
    im.tris.push_back(tri);
    im.faceNormals.push_back(n);
    for (int k = 0; k < 3; ++k) {
      const Vec3& p0 = im.positions[tri[size_t(k)]];
      const Vec3 e1 = im.positions[tri[size_t((k + 1) % 3)]] - p0, e2 = im.positions[tri[size_t((k + 2) % 3)]] - p0;
      const double l1 = glm::length(e1), l2 = glm::length(e2);
      const double angle = l1 > 0 && l2 > 0 ? std::acos(std::clamp(glm::dot(e1, e2) / (l1 * l2), -1.0, 1.0)) : 0.0;
      im.vertexNormals[tri[size_t(k)]] += angle * n;
      im.edgeNormals[edgeKey(tri[size_t(k)], tri[size_t((k + 1) % 3)])] += n;
      im.bounds.min = glm::min(im.bounds.min, p0);
      im.bounds.max = glm::max(im.bounds.max, p0);
    }
    im.cgalTris.emplace_back(K::Point_3(a.x, a.y, a.z), K::Point_3(b.x, b.y, b.z), K::Point_3(c.x, c.y, c.z));
  }
  if (im.tris.empty()) throw Error(ErrorKind::InvalidInput, "the mesh has no triangle of non-zero area");
  im.tree.insert(im.cgalTris.begin(), im.cgalTris.end());
  im.tree.build();
  im.tree.accelerate_distance_queries();
  (void)im.tree.squared_distance(K::Point_3(0, 0, 0));  // build the search structure now: queries only read
  im.order.resize(im.tris.size());
  std::iota(im.order.begin(), im.order.end(), 0u);
  im.bvh.reserve(2 * im.tris.size() / 4 + 1);
  im.build(0, uint32_t(im.tris.size()));
}

MeshSdf::~MeshSdf() = default;

sdf::MeshSign MeshSdf::sign() const { return impl_->sign; }
const MeshDiagnosis& MeshSdf::diagnosis() const { return impl_->diagnosis; }
Aabb MeshSdf::boundsWS() const { return impl_->bounds; }
size_t MeshSdf::triangleCount() const { return impl_->tris.size(); }

void MeshSdf::signedDistances(const Vec3* p, size_t n, double* d, Vec3* g) const {
  const Impl& im = *impl_;
  auto run = [&](size_t b, size_t e) {
    for (size_t i = b; i < e; ++i) d[i] = im.signedDistance(p[i], g ? g + i : nullptr);
  };
  if (n < 2048) run(0, n);
  else sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, n, 512), [&](const tbb::blocked_range<size_t>& r) { run(r.begin(), r.end()); });
}

void MeshSdf::windingNumbers(const Vec3* p, size_t n, double* out) const {
  const Impl& im = *impl_;
  auto run = [&](size_t b, size_t e) {
    for (size_t i = b; i < e; ++i) out[i] = im.winding(p[i]);
  };
  if (n < 2048) run(0, n);
  else sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, n, 512), [&](const tbb::blocked_range<size_t>& r) { run(r.begin(), r.end()); });
}

double MeshSdf::windingNumber(const Vec3& p) const { return impl_->winding(p); }

double MeshSdf::windingNumberExact(const Vec3& p) const {
  const Impl& im = *impl_;
  double w = 0.0;
  for (const auto& t : im.tris) w += solidAngleOver4Pi(p, im.positions[t[0]], im.positions[t[1]], im.positions[t[2]]);
  return w;
}

std::string signWarning(const MeshDiagnosis& d, sdf::MeshSign requested, sdf::MeshSign used) {
  if (d.watertight()) return {};
  const std::string what = d.problems();
  if (used == sdf::MeshSign::Winding)
    return "the mesh is not watertight (" + what + "): inside and outside follow its generalised winding number (w >= 1/2)" +
           (requested == sdf::MeshSign::Auto ? "" : ", as asked");
  return "the mesh is not watertight (" + what + "), yet \"sign\": \"pseudonormal\" was asked: signs may be wrong "
         "near the defects; \"sign\": \"winding\" is robust to them";
}

}  // namespace sdfkit::fields
