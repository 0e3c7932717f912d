#pragma once
// Internal to lib/validate: the CGAL vocabulary (Epick kernel, Surface_mesh) and the
// conversion of our flat Mesh into a Surface_mesh. Included only by the two CGAL
// translation units (mesh_distance.cpp, topology.cpp).
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>

#include "mesh/mesh.h"

namespace sdfkit::validate::cgal {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;

struct BuiltMesh {
  SurfaceMesh mesh;
  /// True when the triangles form a polygon mesh as given (same vertices, same orientation);
  /// false when CGAL had to orient the soup and split non-manifold vertices first.
  bool asGiven = false;
  size_t droppedTriangles = 0;  ///< triangles with a repeated vertex index (no geometry of their own)
};

/// Converts the triangles (positions in double) into a Surface_mesh
/// (PMP::polygon_soup_to_polygon_mesh; PMP::orient_polygon_soup first when needed).
/// `known`, our own edge-based topology of the same mesh, lets a manifold, consistently
/// oriented mesh skip CGAL's (slow) soup check and go straight to Surface_mesh::add_face.
BuiltMesh toSurfaceMesh(const mesh::Mesh& mesh, const mesh::Topology* known = nullptr);

}  // namespace sdfkit::validate::cgal
