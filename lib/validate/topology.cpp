// Topology through CGAL: Surface_mesh from the triangles, then Polygon_mesh_processing for
// components, self-intersections, orientation, volume and area.
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Polygon_mesh_processing/shape_predicates.h>
#include <CGAL/boost/graph/helpers.h>

#include <array>
#include <boost/function_output_iterator.hpp>
#include <limits>

#include "core/progress.h"
#include "validate/cgal_mesh.h"
#include "validate/validate.h"
#include "core/versions.h"

namespace PMP = CGAL::Polygon_mesh_processing;

namespace sdfkit::validate {

namespace cgal {

BuiltMesh toSurfaceMesh(const mesh::Mesh& m, const mesh::Topology* known) {
  BuiltMesh out;
  bool indexDegenerate = false;
  for (size_t t = 0; t < m.triangleCount() && !indexDegenerate; ++t) {
    const uint32_t* v = &m.indices[t * 3];
    indexDegenerate = v[0] == v[1] || v[1] == v[2] || v[0] == v[2];
  }
  if (known && known->manifold() && known->oriented() && !indexDegenerate) {
    // A manifold, consistently oriented soup is a polygon mesh: add its faces directly.
    out.mesh.reserve(m.positions.size(), 3 * m.triangleCount() / 2 + known->boundaryEdges, m.triangleCount());
    for (const Vec3f& p : m.positions) out.mesh.add_vertex(Point(double(p.x), double(p.y), double(p.z)));
    bool ok = true;
    for (size_t t = 0; t < m.triangleCount() && ok; ++t) {
      const uint32_t* v = &m.indices[t * 3];
      ok = out.mesh.add_face(SurfaceMesh::Vertex_index(v[0]), SurfaceMesh::Vertex_index(v[1]),
                             SurfaceMesh::Vertex_index(v[2])) != SurfaceMesh::null_face();
    }
    if (ok) {
      out.asGiven = true;
      return out;
    }
    out.mesh.clear();
  }
  std::vector<Point> points;
  points.reserve(m.positions.size());
  for (const Vec3f& p : m.positions) points.emplace_back(double(p.x), double(p.y), double(p.z));
  std::vector<std::array<std::size_t, 3>> polygons;
  polygons.reserve(m.triangleCount());
  for (size_t t = 0; t < m.triangleCount(); ++t) {
    const uint32_t* v = &m.indices[t * 3];
    if (v[0] == v[1] || v[1] == v[2] || v[0] == v[2]) {
      out.droppedTriangles++;
      continue;
    }
    polygons.push_back({v[0], v[1], v[2]});
  }
  if (PMP::is_polygon_soup_a_polygon_mesh(polygons)) {
    PMP::polygon_soup_to_polygon_mesh(points, polygons, out.mesh);
    out.asGiven = true;
    return out;
  }
  PMP::orient_polygon_soup(points, polygons);  // duplicates points at non-manifold vertices
  if (PMP::is_polygon_soup_a_polygon_mesh(polygons)) {
    PMP::polygon_soup_to_polygon_mesh(points, polygons, out.mesh);
    return out;
  }
  // Last resort: every triangle on its own vertices (same geometry, no connectivity).
  for (const auto& poly : polygons) {
    auto a = out.mesh.add_vertex(points[poly[0]]), b = out.mesh.add_vertex(points[poly[1]]),
         c = out.mesh.add_vertex(points[poly[2]]);
    out.mesh.add_face(a, b, c);
  }
  return out;
}

}  // namespace cgal

namespace {

/// Border cycles of a Surface_mesh: each border halfedge belongs to exactly one cycle.
size_t countBoundaryLoops(const cgal::SurfaceMesh& sm) {
  std::vector<uint8_t> seen(sm.number_of_halfedges(), 0);
  size_t loops = 0;
  for (auto h : sm.halfedges()) {
    if (!sm.is_border(h) || seen[h.idx()]) continue;
    ++loops;
    auto g = h;
    do {
      seen[g.idx()] = 1;
      g = sm.next(g);
    } while (g != h && !seen[g.idx()]);
  }
  return loops;
}

}  // namespace

TopologyReport analyzeTopology(const mesh::Mesh& m, const TopologyOptions& options) {
  TopologyReport r;
  const mesh::Topology own = mesh::analyzeTopology(m);
  std::vector<uint8_t> used(m.positions.size(), 0);
  for (uint32_t i : m.indices) used[i] = 1;
  for (uint8_t u : used) r.vertices += u;
  r.triangles = m.triangleCount();
  r.degenerateTriangles = own.degenerateTriangles;
  r.nonManifoldEdges = own.nonManifoldEdges;
  r.nonManifoldVertices = own.nonManifoldVertices;
  r.manifold = own.manifold();
  r.oriented = own.oriented();
  r.closed = own.closed();
  r.components = own.components;
  r.boundaryEdges = own.boundaryEdges;
  r.euler = own.euler;
  r.volume = own.signedVolume;
  r.area = own.area;
  if (m.triangleCount() == 0) return r;

  cgal::BuiltMesh built = cgal::toSurfaceMesh(m, &own);
  cgal::SurfaceMesh& sm = built.mesh;
  r.polygonMesh = built.asGiven && built.droppedTriangles == 0;
  if (r.polygonMesh) {
    // CGAL's counts on the mesh as given.
    size_t borderEdges = 0;
    for (auto e : sm.edges()) borderEdges += sm.is_border(e) ? 1 : 0;
    size_t vertices = 0;
    for (auto v : sm.vertices()) vertices += sm.is_isolated(v) ? 0 : 1;
    auto fccmap = sm.add_property_map<cgal::SurfaceMesh::Face_index, std::size_t>("f:sdfkit_cc").first;
    r.components = PMP::connected_components(sm, fccmap);
    r.boundaryEdges = borderEdges;
    r.closed = CGAL::is_closed(sm);
    r.euler = (long long)vertices - (long long)sm.number_of_edges() + (long long)sm.number_of_faces();
    r.boundaryLoops = countBoundaryLoops(sm);
    r.area = PMP::area(sm);
    if (r.closed) {
      r.volume = PMP::volume(sm);
      r.outwardOriented = PMP::is_outward_oriented(sm);
    }
    if (r.manifold && r.oriented) {
      long long twice = 2 * (long long)r.components - (long long)r.boundaryLoops - r.euler;
      if (twice >= 0 && twice % 2 == 0) r.genus = twice / 2;
    }
  }
  // Degenerate faces: exactly collinear corners (CGAL's exact predicate).
  size_t degenerate = 0;
  for (auto f : sm.faces()) degenerate += PMP::is_degenerate_triangle_face(f, sm) ? 1 : 0;
  r.degenerateTriangles = built.droppedTriangles + degenerate;
  progressAdvance(options.progressCounts);
  if (options.selfIntersections && sm.number_of_faces() > 0) {
    // CGAL's definition, over every face: what PMP::does_self_intersect() tells downstream
    // CGAL users. Faces next to a degenerate face touch along a segment and count.
    size_t count = 0;
    const size_t cap = std::max<size_t>(1, std::min<size_t>(options.maxSelfIntersections,
                                                             std::numeric_limits<unsigned int>::max()));
    auto counter = boost::make_function_output_iterator([&](const auto&) { ++count; });
    PMP::self_intersections(sm, counter, CGAL::parameters::maximum_number((unsigned int)cap));
    r.selfIntersections = count;
    r.selfIntersectionsCapped = count >= cap;
  }
  progressAdvance(options.progressSelfIntersections);
  return r;
}

#define SDFKIT_STRINGIZE2(x) #x
#define SDFKIT_STRINGIZE(x) SDFKIT_STRINGIZE2(x)
std::vector<LibraryVersion> libraryVersions() { return {{"CGAL", SDFKIT_STRINGIZE(CGAL_VERSION)}}; }

}  // namespace sdfkit::validate
