// A mesh into a narrow-band level set through OpenVDB: its unsigned distances in the band, the
// sign of every band voxel from the mesh (pseudonormals for watertight meshes, the generalised
// winding number for the others), then signedFloodFill, which carries those signs into the tiles
// and voxels beyond the band (they lie on the side of the band voxels next to them, never across
// a hole).
#include <openvdb/openvdb.h>
#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tree/LeafManager.h>

#include <chrono>
#include <cmath>

#include "core/error.h"
#include "fields/fields.h"
#include "grid/level_set.h"
#include "grid/vdb_access.h"

namespace sdfkit::fields {

grid::LevelSet meshToLevelSet(const mesh::Mesh& m, const MeshToLevelSetOptions& o, MeshToLevelSetReport* report) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!(o.voxelSize > 0.0) || !std::isfinite(o.voxelSize))
    throw Error(ErrorKind::InvalidInput, "voxel_size", "expected a positive number");
  grid::checkVoxelSize(o.voxelSize);
  if (!(o.halfWidth >= 1.0 && o.halfWidth <= 64.0))
    throw Error(ErrorKind::InvalidInput, "half_width", "expected a number of voxels in [1, 64]");
  openvdb::initialize();
  MeshSdf sdf(m, o.sign);  // welds, diagnoses, and gives the winding numbers
  MeshToLevelSetReport rep;
  rep.diagnosis = sdf.diagnosis();
  rep.sign = sdf.sign();
  const Aabb box = sdf.boundsWS();
  const double extent = maxComponent(box.max - box.min);
  if (extent / o.voxelSize > 1e5)
    throw Error(ErrorKind::InvalidInput, "voxel_size",
                std::to_string(o.voxelSize) + " gives more than 100,000 voxels across the mesh");
  if (std::string w = signWarning(rep.diagnosis, o.sign, rep.sign); !w.empty()) rep.warnings.push_back(w);

  // The welded triangles of non-zero area, as OpenVDB wants them.
  std::vector<openvdb::Vec3s> points;
  std::vector<openvdb::Vec3I> triangles;
  points.reserve(m.positions.size());
  for (const Vec3f& v : m.positions) points.emplace_back(v.x, v.y, v.z);
  triangles.reserve(m.triangleCount());
  for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
    const uint32_t a = m.indices[t], b = m.indices[t + 1], c = m.indices[t + 2];
    if (a == b || b == c || a == c) continue;
    triangles.emplace_back(a, b, c);
  }
  const openvdb::math::Transform::Ptr xform = openvdb::math::Transform::createLinearTransform(o.voxelSize);
  const float halfWidth = float(o.halfWidth);
  openvdb::FloatGrid::Ptr g;
  // OpenVDB's unsigned distances agree with CGAL's in the band (its signed meshToLevelSet left band
  // voxels up to 0.97 voxel off the exact distance on armadillo at 128). The sign of each band voxel comes from the mesh: the
  // pseudonormal at the closest point (watertight meshes) or the winding number.
  const std::vector<openvdb::Vec4I> quads;
  g = openvdb::tools::meshToUnsignedDistanceField<openvdb::FloatGrid>(*xform, points, triangles, quads, halfWidth);
  // Leaves are disjoint, and each writes only its own buffer (no accessor is shared).
  openvdb::tree::LeafManager<openvdb::FloatTree> leaves(g->tree());
  const bool winding = rep.sign == sdf::MeshSign::Winding;
  leaves.foreach([&](openvdb::FloatTree::LeafNodeType& leaf, size_t) {
    std::vector<Vec3> centres;
    std::vector<openvdb::Index> offsets;
    for (auto it = leaf.beginValueOn(); it; ++it) {
      const openvdb::Vec3d w = xform->indexToWorld(it.getCoord());
      centres.emplace_back(w.x(), w.y(), w.z());
      offsets.push_back(it.pos());
    }
    std::vector<double> v(centres.size());
    if (winding) {
      for (size_t i = 0; i < centres.size(); ++i) v[i] = 0.5 - sdf.windingNumber(centres[i]);
    } else {
      for (size_t i = 0; i < centres.size(); ++i) sdf.signedDistances(&centres[i], 1, &v[i]);
    }
    for (size_t i = 0; i < centres.size(); ++i)
      if (v[i] < 0.0) leaf.setValueOnly(offsets[i], -std::abs(leaf.getValue(offsets[i])));
  });
  openvdb::tools::signedFloodFill(g->tree());
  g->setGridClass(openvdb::GRID_LEVEL_SET);
  g->setName(o.name.empty() ? std::string("mesh") : o.name);
  rep.activeVoxels = g->activeVoxelCount();
  if (rep.activeVoxels == 0)
    throw Error(ErrorKind::InvalidInput, "voxel_size", "the mesh gave an empty level set (is it smaller than a voxel?)");
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (report) *report = std::move(rep);
  return grid::wrapVdbGrid(g);
}

}  // namespace sdfkit::fields
