#include "mesh/postprocess.h"

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModHausdorffT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include <cstdlib>
#include <cstring>
#include <unordered_map>

#include "core/error.h"
#include "core/process.h"
#include "mesh/vdb_mesher.h"

namespace sdfkit::mesh {

namespace {

struct Traits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
  VertexAttributes(OpenMesh::Attributes::Status);
  FaceAttributes(OpenMesh::Attributes::Status | OpenMesh::Attributes::Normal);
  EdgeAttributes(OpenMesh::Attributes::Status);
  HalfedgeAttributes(OpenMesh::Attributes::PrevHalfedge);
};
using OMesh = OpenMesh::TriMesh_ArrayKernelT<Traits>;

struct Converted {
  OMesh om;
  OpenMesh::FPropHandleT<int32_t> material;
  size_t rejected = 0;
};

void toOpenMesh(const Mesh& m, Converted& c) {
  c.om.add_property(c.material);
  std::vector<OMesh::VertexHandle> vh(m.positions.size());
  for (size_t i = 0; i < m.positions.size(); ++i)
    vh[i] = c.om.add_vertex(OMesh::Point(m.positions[i].x, m.positions[i].y, m.positions[i].z));
  for (size_t t = 0; t < m.triangleCount(); ++t) {
    const uint32_t* v = &m.indices[t * 3];
    auto fh = c.om.add_face(vh[v[0]], vh[v[1]], vh[v[2]]);
    if (!fh.is_valid()) {
      ++c.rejected;
      continue;
    }
    c.om.property(c.material, fh) = m.triangleMaterial.size() == m.triangleCount() ? m.triangleMaterial[t] : 0;
  }
}

void fromOpenMesh(Converted& c, Mesh& m) {
  c.om.garbage_collection();
  m.positions.clear();
  m.indices.clear();
  m.triangleMaterial.clear();
  m.positions.reserve(c.om.n_vertices());
  for (auto v : c.om.vertices()) {
    auto p = c.om.point(v);
    m.positions.emplace_back(float(p[0]), float(p[1]), float(p[2]));
  }
  for (auto f : c.om.faces()) {
    for (auto v : c.om.fv_range(f)) m.indices.push_back(uint32_t(v.idx()));
    m.triangleMaterial.push_back(c.om.property(c.material, f));
  }
}

}  // namespace

void weldAndClean(Mesh& mesh, bool weld, PostStats* statsOut) {
  Stopwatch clock;
  PostStats stats;
  stats.trianglesBefore = mesh.triangleCount();
  const bool normals = mesh.normals.size() == mesh.positions.size();
  if (weld) {
  // Weld bit-identical positions.
  std::unordered_map<uint64_t, std::vector<uint32_t>> buckets;
  std::vector<uint32_t> remap(mesh.positions.size());
  std::vector<Vec3f> kept;
  std::vector<Vec3f> keptNormals;
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    const Vec3f& p = mesh.positions[i];
    uint32_t bits[3];
    std::memcpy(bits, &p.x, 12);
    uint64_t key = (uint64_t(bits[0]) * 73856093ull) ^ (uint64_t(bits[1]) * 19349663ull) ^ (uint64_t(bits[2]) * 83492791ull);
    auto& b = buckets[key];
    uint32_t found = UINT32_MAX;
    for (uint32_t j : b)
      if (kept[j] == p) found = j;
    if (found == UINT32_MAX) {
      found = uint32_t(kept.size());
      kept.push_back(p);
      if (normals) keptNormals.push_back(mesh.normals[i]);
      b.push_back(found);
    } else {
      stats.weldedVertices++;
    }
    remap[i] = found;
  }
  mesh.positions.swap(kept);
  if (normals) mesh.normals.swap(keptNormals);
  std::vector<uint32_t> idx;
  std::vector<int32_t> mat;
  const bool mats = mesh.triangleMaterial.size() == mesh.triangleCount();
  for (size_t t = 0; t < mesh.triangleCount(); ++t) {
    uint32_t a = remap[mesh.indices[t * 3]], b = remap[mesh.indices[t * 3 + 1]], c = remap[mesh.indices[t * 3 + 2]];
    if (a == b || b == c || a == c) {
      stats.degenerateRemoved++;
      continue;
    }
    idx.insert(idx.end(), {a, b, c});
    mat.push_back(mats ? mesh.triangleMaterial[t] : 0);
  }
  mesh.indices.swap(idx);
  mesh.triangleMaterial.swap(mat);
  }
  // Zero-area triangles with distinct corners: collapse their shortest edge.
  bool anyZero = false;
  for (size_t t = 0; t < mesh.triangleCount() && !anyZero; ++t) {
    Vec3 p0(mesh.positions[mesh.indices[t * 3]]), p1(mesh.positions[mesh.indices[t * 3 + 1]]),
        p2(mesh.positions[mesh.indices[t * 3 + 2]]);
    anyZero = glm::length(glm::cross(p1 - p0, p2 - p0)) == 0.0;
  }
  if (anyZero) {
    Converted c;
    toOpenMesh(mesh, c);
    if (c.rejected == 0) {
      for (int pass = 0; pass < 4; ++pass) {
        size_t collapsed = 0;
        for (auto f : c.om.faces()) {
          if (c.om.status(f).deleted()) continue;
          OMesh::HalfedgeHandle best;
          double bestLen = 1e300, area2 = 0;
          auto fh = c.om.halfedge_handle(f);
          auto p0 = c.om.point(c.om.from_vertex_handle(fh));
          auto p1 = c.om.point(c.om.to_vertex_handle(fh));
          auto p2 = c.om.point(c.om.to_vertex_handle(c.om.next_halfedge_handle(fh)));
          area2 = ((p1 - p0) % (p2 - p0)).norm();
          if (area2 != 0.0) continue;
          for (auto h : c.om.fh_range(f)) {
            double len = c.om.calc_edge_length(h);
            if (len < bestLen && c.om.is_collapse_ok(h)) bestLen = len, best = h;
          }
          if (best.is_valid()) {
            c.om.collapse(best);
            ++collapsed;
          }
        }
        stats.degenerateRemoved += collapsed;
        if (!collapsed) break;
      }
      fromOpenMesh(c, mesh);
      if (normals) computeFaceWeightedNormals(mesh);
    }
  }
  sortByMaterial(mesh);
  stats.trianglesAfter = mesh.triangleCount();
  stats.seconds = clock.seconds();
  if (statsOut) *statsOut = stats;
}

void decimate(Mesh& mesh, const DecimateOptions& opt, const eval::Program* program, PostStats* statsOut) {
  Stopwatch clock;
  if (!(opt.maxError > 0.0) && opt.maxTriangles == 0)
    throw Error(ErrorKind::InvalidInput, "decimation needs --decimate ERR or --max-triangles N");
  PostStats stats;
  stats.trianglesBefore = mesh.triangleCount();
  Converted c;
  toOpenMesh(mesh, c);
  if (c.rejected)
    throw Error(ErrorKind::Internal, std::to_string(c.rejected) + " triangles are not 2-manifold; cannot decimate");
  c.om.update_face_normals();
  using Decimater = OpenMesh::Decimater::DecimaterT<OMesh>;
  Decimater dec(c.om);
  OpenMesh::Decimater::ModQuadricT<OMesh>::Handle quadric;
  OpenMesh::Decimater::ModNormalFlippingT<OMesh>::Handle flip;
  OpenMesh::Decimater::ModHausdorffT<OMesh>::Handle hausdorff;
  dec.add(quadric);
  // Quadric error (squared distance to the original planes) as priority; with an error bound
  // it also rejects early the collapses that the Hausdorff check would refuse anyway.
  if (opt.maxError > 0.0) dec.module(quadric).set_max_err(opt.maxError * opt.maxError, false);
  else dec.module(quadric).unset_max_err();
  dec.add(flip);
  dec.module(flip).set_max_normal_deviation(opt.maxNormalDeviationDeg);
  if (opt.maxError > 0.0) {
    dec.add(hausdorff);
    dec.module(hausdorff).set_tolerance(opt.maxError);
  }
  dec.initialize();
  if (opt.maxTriangles > 0) dec.decimate_to_faces(0, opt.maxTriangles);
  else dec.decimate();
  fromOpenMesh(c, mesh);
  if (program) {
    attachNormals(mesh, *program);
  } else {
    computeFaceWeightedNormals(mesh);
  }
  sortByMaterial(mesh);
  stats.trianglesAfter = mesh.triangleCount();
  stats.seconds = clock.seconds();
  if (statsOut) *statsOut = stats;
}

}  // namespace sdfkit::mesh
