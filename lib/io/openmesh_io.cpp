// OBJ, PLY, STL and OFF through OpenMesh's readers and writers.
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include "core/atomic_file.h"
#include "core/error.h"
#include "io/mesh_file.h"

namespace sdfkit::io {

namespace {
struct Traits : public OpenMesh::DefaultTraits {
  VertexAttributes(OpenMesh::Attributes::Normal);
};
using TriMesh = OpenMesh::TriMesh_ArrayKernelT<Traits>;
}  // namespace

void writeOpenMesh(const mesh::Mesh& mesh, const std::string& path, MeshFormat format, const WriteOptions& options) {
  TriMesh om;
  std::vector<TriMesh::VertexHandle> vh(mesh.positions.size());
  const bool normals = options.writeNormals && mesh.normals.size() == mesh.positions.size() &&
                       (format == MeshFormat::Obj || format == MeshFormat::Ply || format == MeshFormat::Off);
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    const Vec3f& p = mesh.positions[i];
    vh[i] = om.add_vertex(TriMesh::Point(p.x, p.y, p.z));
    if (normals) om.set_normal(vh[i], TriMesh::Normal(mesh.normals[i].x, mesh.normals[i].y, mesh.normals[i].z));
  }
  size_t rejected = 0;
  for (size_t t = 0; t < mesh.triangleCount(); ++t) {
    const uint32_t* v = &mesh.indices[t * 3];
    if (!om.add_face(vh[v[0]], vh[v[1]], vh[v[2]]).is_valid()) ++rejected;
  }
  if (rejected)
    throw Error(ErrorKind::Internal, path + ": " + std::to_string(rejected) +
                                         " triangles are not 2-manifold and cannot be written through OpenMesh");
  OpenMesh::IO::Options opt;
  if (normals) opt += OpenMesh::IO::Options::VertexNormal;
  if (options.binary && (format == MeshFormat::Ply || format == MeshFormat::Stl)) opt += OpenMesh::IO::Options::Binary;
  writeFileAtomically(path, [&](const std::string& tmp) {
    if (!OpenMesh::IO::write_mesh(om, tmp, opt, 9))
      throw Error(ErrorKind::Io, path + ": OpenMesh could not write the " + std::string(formatName(format)) + " file");
  });
}

mesh::Mesh readOpenMesh(const std::string& path) {
  TriMesh om;
  OpenMesh::IO::Options opt;
  if (!OpenMesh::IO::read_mesh(om, path, opt))
    throw Error(ErrorKind::InvalidInput, path + ": OpenMesh could not read this file as " +
                                             std::string(formatName(meshFormatFromPath(path))));
  mesh::Mesh out;
  out.materials.push_back(Material{"default"});
  out.positions.reserve(om.n_vertices());
  for (auto v : om.vertices()) {
    auto p = om.point(v);
    out.positions.emplace_back(p[0], p[1], p[2]);
  }
  for (auto f : om.faces()) {
    std::vector<uint32_t> poly;
    for (auto v : om.fv_range(f)) poly.push_back(uint32_t(v.idx()));
    for (size_t k = 1; k + 1 < poly.size(); ++k) out.indices.insert(out.indices.end(), {poly[0], poly[k], poly[k + 1]});
  }
  out.triangleMaterial.assign(out.triangleCount(), kDefaultMaterial);
  return out;
}

}  // namespace sdfkit::io
