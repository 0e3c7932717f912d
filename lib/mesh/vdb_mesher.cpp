#include "core/parallel.h"
#include "mesh/vdb_mesher.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include "core/error.h"
#include "core/process.h"
#include "grid/vdb_access.h"

namespace sdfkit::mesh {

std::vector<Vec3f> faceWeightedNormals(const Mesh& mesh) {
  std::vector<Vec3> acc(mesh.positions.size(), Vec3(0.0));
  for (size_t t = 0; t < mesh.triangleCount(); ++t) {
    const uint32_t* v = &mesh.indices[t * 3];
    Vec3 p0(mesh.positions[v[0]]), p1(mesh.positions[v[1]]), p2(mesh.positions[v[2]]);
    Vec3 n = glm::cross(p1 - p0, p2 - p0);
    for (int k = 0; k < 3; ++k) acc[v[k]] += n;
  }
  std::vector<Vec3f> normals(acc.size());
  for (size_t i = 0; i < acc.size(); ++i) {
    double l = glm::length(acc[i]);
    normals[i] = l > 0 ? Vec3f(acc[i] / l) : Vec3f(0, 1, 0);
  }
  return normals;
}

void computeFaceWeightedNormals(Mesh& mesh) { mesh.normals = faceWeightedNormals(mesh); }

uint64_t attachNormals(Mesh& mesh, const eval::Program& program) {
  const uint64_t start = program.evaluationCount();
  tbb::enumerable_thread_specific<eval::Workspace> workspaces([&] { return program.workspace(); });
  const size_t nv = mesh.positions.size();
  mesh.normals.resize(nv);
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, nv, 1024), [&](const tbb::blocked_range<size_t>& r) {
    eval::Workspace& ws = workspaces.local();
    std::vector<Vec3> pts(r.size()), grads(r.size());
    for (size_t i = r.begin(); i < r.end(); ++i) pts[i - r.begin()] = Vec3(mesh.positions[i]);
    program.gradients(pts.data(), pts.size(), grads.data(), ws);
    for (size_t i = r.begin(); i < r.end(); ++i) {
      Vec3 g = grads[i - r.begin()];
      double l = glm::length(g);
      mesh.normals[i] = l > 1e-12 ? Vec3f(g / l) : Vec3f(0, 0, 0);
    }
  });
  // Vertices where the gradient vanishes (exact medial points): fall back to faces.
  bool anyZero = false;
  for (const Vec3f& n : mesh.normals) anyZero = anyZero || (n.x == 0 && n.y == 0 && n.z == 0);
  if (anyZero) {
    const std::vector<Vec3f> faces = faceWeightedNormals(mesh);
    for (size_t i = 0; i < nv; ++i)
      if (mesh.normals[i] == Vec3f(0, 0, 0)) mesh.normals[i] = faces[i];
  }
  return program.evaluationCount() - start;
}

uint64_t attachNormalsAndMaterials(Mesh& mesh, const eval::Program& program) {
  return attachNormals(mesh, program) + attachMaterials(mesh, program);
}

uint64_t attachMaterials(Mesh& mesh, const eval::Program& program) {
  const uint64_t start = program.evaluationCount();
  const size_t nt = mesh.triangleCount();
  mesh.triangleMaterial.assign(nt, kDefaultMaterial);
  if (mesh.materials.size() <= 1) return 0;
  tbb::enumerable_thread_specific<eval::Workspace> workspaces([&] { return program.workspace(); });
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, nt, 1024), [&](const tbb::blocked_range<size_t>& r) {
    eval::Workspace& ws = workspaces.local();
    const size_t n = r.size();
    std::vector<double> xs(n), ys(n), zs(n), ds(n);
    for (size_t t = r.begin(); t < r.end(); ++t) {
      const uint32_t* v = &mesh.indices[t * 3];
      Vec3 c = (Vec3(mesh.positions[v[0]]) + Vec3(mesh.positions[v[1]]) + Vec3(mesh.positions[v[2]])) / 3.0;
      xs[t - r.begin()] = c.x;
      ys[t - r.begin()] = c.y;
      zs[t - r.begin()] = c.z;
    }
    program.eval(xs.data(), ys.data(), zs.data(), n, ds.data(), ws, &mesh.triangleMaterial[r.begin()]);
  });
  return program.evaluationCount() - start;
}

Mesh meshVdb(const grid::LevelSet& levelSet, const eval::Program* program, const VdbMeshOptions& opt,
                  MeshStats* statsOut) {
  Stopwatch clock;
  MeshStats stats;
  if (opt.adaptivity < 0.0 || opt.adaptivity > 1.0)
    throwOptionError("adaptivity", "expected a number in [0, 1]");
  auto grid = grid::vdbGrid(levelSet);
  if (!grid) throw Error(ErrorKind::Internal, "meshVdb: empty level set");
  std::vector<openvdb::Vec3s> points;
  std::vector<openvdb::Vec3I> tris;
  std::vector<openvdb::Vec4I> quads;
  openvdb::tools::volumeToMesh(*grid, points, tris, quads, 0.0, opt.adaptivity);

  Mesh mesh;
  mesh.materials = opt.materials.empty() ? std::vector<Material>{Material{"default"}} : opt.materials;
  mesh.positions.resize(points.size());
  for (size_t i = 0; i < points.size(); ++i) mesh.positions[i] = Vec3f(points[i].x(), points[i].y(), points[i].z());
  mesh.indices.reserve((tris.size() + 2 * quads.size()) * 3);
  // volumeToMesh winds level-set polygons inward: emit (a, c, b) to face outward.
  for (const auto& t : tris) mesh.indices.insert(mesh.indices.end(), {t[0], t[2], t[1]});
  for (const auto& q : quads) {
    Vec3 p0(mesh.positions[q[0]]), p1(mesh.positions[q[1]]), p2(mesh.positions[q[2]]), p3(mesh.positions[q[3]]);
    if (glm::length(p0 - p2) <= glm::length(p1 - p3)) {
      mesh.indices.insert(mesh.indices.end(), {q[0], q[2], q[1], q[0], q[3], q[2]});
    } else {
      mesh.indices.insert(mesh.indices.end(), {q[0], q[3], q[1], q[1], q[3], q[2]});
    }
    stats.quadsSplit++;
  }
  // Drop unreferenced points, keeping order.
  std::vector<uint32_t> remap(mesh.positions.size(), UINT32_MAX);
  for (uint32_t i : mesh.indices) remap[i] = 0;
  uint32_t next = 0;
  for (size_t i = 0; i < remap.size(); ++i)
    if (remap[i] == 0) {
      remap[i] = next;
      mesh.positions[next++] = mesh.positions[i];
    }
  mesh.positions.resize(next);
  for (uint32_t& i : mesh.indices) i = remap[i];

  stats.extractSeconds = clock.seconds();
  Stopwatch phase;
  if (program) {
    stats.sdfEvaluations = attachNormalsAndMaterials(mesh, *program);
  } else {
    computeFaceWeightedNormals(mesh);
    mesh.triangleMaterial.assign(mesh.triangleCount(), kDefaultMaterial);
  }
  stats.attributeSeconds = phase.seconds();
  phase.reset();
  sortByMaterial(mesh);
  stats.sortSeconds = phase.seconds();
  stats.seconds = clock.seconds();
  if (statsOut) *statsOut = stats;
  return mesh;
}

}  // namespace sdfkit::mesh
