// Distances to meshes through CGAL: an AABB tree over the triangles of a Surface_mesh for
// exact point-to-triangle distances, Side_of_triangle_mesh for the sign, and
// PMP::bounded_error_symmetric_Hausdorff_distance between two meshes.
#include <CGAL/Kernel/global_functions.h>  // CGAL 5.5 distance.h uses CGAL::midpoint(Point_3, Point_3) without including it
#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Polygon_mesh_processing/distance.h>
#include <CGAL/Side_of_triangle_mesh.h>

#include <cmath>
#include <memory>

#include "core/error.h"
#include "validate/cgal_mesh.h"
#include "validate/parallel.h"
#include "validate/validate.h"

namespace PMP = CGAL::Polygon_mesh_processing;

namespace sdfkit::validate {

namespace {
using Primitive = CGAL::AABB_face_graph_triangle_primitive<cgal::SurfaceMesh>;
using Traits = CGAL::AABB_traits<cgal::Kernel, Primitive>;
using Tree = CGAL::AABB_tree<Traits>;
using Side = CGAL::Side_of_triangle_mesh<cgal::SurfaceMesh, cgal::Kernel, CGAL::Default, Tree>;
}  // namespace

struct MeshDistance::Impl {
  cgal::BuiltMesh built;
  Tree tree;
  std::unique_ptr<Side> side;
  bool closed = false;
};

MeshDistance::MeshDistance(const mesh::Mesh& m) : impl_(std::make_unique<Impl>()) {
  const mesh::Topology own = mesh::analyzeTopology(m);
  impl_->built = cgal::toSurfaceMesh(m, &own);
  const cgal::SurfaceMesh& sm = impl_->built.mesh;
  if (sm.number_of_faces() == 0) throw Error(ErrorKind::InvalidInput, "the mesh has no triangles to measure");
  impl_->tree.insert(faces(sm).first, faces(sm).second, sm);
  impl_->tree.build();
  impl_->tree.accelerate_distance_queries();
  // Build the search structure now, so that concurrent queries only read.
  (void)impl_->tree.squared_distance(cgal::Point(0, 0, 0));
  impl_->closed = own.closed();
  if (impl_->closed) impl_->side = std::make_unique<Side>(impl_->tree);
}

MeshDistance::~MeshDistance() = default;

size_t MeshDistance::triangleCount() const { return impl_->built.mesh.number_of_faces(); }

bool MeshDistance::canSign() const { return impl_->closed; }

void MeshDistance::distances(const Vec3* p, size_t n, double* out) const {
  const Tree& tree = impl_->tree;
  parallelBlocks(n, 512, [&](size_t b, size_t e) {
    for (size_t i = b; i < e; ++i) out[i] = std::sqrt(CGAL::to_double(tree.squared_distance(cgal::Point(p[i].x, p[i].y, p[i].z))));
  });
}

void MeshDistance::signedDistances(const Vec3* p, size_t n, double* out) const {
  if (!impl_->side) throw Error(ErrorKind::Internal, "signedDistances: the mesh is not closed");
  const Tree& tree = impl_->tree;
  const Side& side = *impl_->side;
  parallelBlocks(n, 512, [&](size_t b, size_t e) {
    for (size_t i = b; i < e; ++i) {
      cgal::Point q(p[i].x, p[i].y, p[i].z);
      double d = std::sqrt(CGAL::to_double(tree.squared_distance(q)));
      CGAL::Bounded_side s = side(q);
      out[i] = s == CGAL::ON_BOUNDED_SIDE ? -d : (s == CGAL::ON_BOUNDARY ? 0.0 : d);
    }
  });
}

double boundedErrorHausdorff(const mesh::Mesh& a, const mesh::Mesh& b, double errorBoundWS) {
  const mesh::Topology ta = mesh::analyzeTopology(a), tb = mesh::analyzeTopology(b);
  cgal::BuiltMesh ma = cgal::toSurfaceMesh(a, &ta), mb = cgal::toSurfaceMesh(b, &tb);
  if (ma.mesh.number_of_faces() == 0 || mb.mesh.number_of_faces() == 0)
    throw Error(ErrorKind::InvalidInput, "the mesh has no triangles to measure");
  if (!(errorBoundWS >= 0.0)) throw Error(ErrorKind::InvalidInput, "the Hausdorff error bound must be >= 0");
  return PMP::bounded_error_symmetric_Hausdorff_distance<CGAL::Sequential_tag>(ma.mesh, mb.mesh, errorBoundWS);
}

}  // namespace sdfkit::validate
