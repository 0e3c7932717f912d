// The fields of mesh and grid nodes, and the resolver that reads their files.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>

#include "core/error.h"
#include "fields/fields.h"
#include "io/mesh_file.h"

namespace sdfkit::fields {

namespace {

class MeshFunction final : public sdf::CustomFunction {
 public:
  explicit MeshFunction(std::shared_ptr<const MeshSdf> sdf) : sdf_(std::move(sdf)) {}
  void evaluate(const double* x, const double* y, const double* z, size_t n, double* d) const override {
    std::vector<Vec3> p(n);
    for (size_t i = 0; i < n; ++i) p[i] = Vec3(x[i], y[i], z[i]);
    sdf_->signedDistances(p.data(), n, d);
  }
  bool evaluateGradients(const double* x, const double* y, const double* z, size_t n, double* d, double* gx, double* gy,
                         double* gz) const override {
    std::vector<Vec3> p(n), g(n);
    for (size_t i = 0; i < n; ++i) p[i] = Vec3(x[i], y[i], z[i]);
    sdf_->signedDistances(p.data(), n, d, g.data());
    for (size_t i = 0; i < n; ++i) gx[i] = g[i].x, gy[i] = g[i].y, gz[i] = g[i].z;
    return true;
  }

 private:
  std::shared_ptr<const MeshSdf> sdf_;
};

/// A level set as a field: trilinear in the grid's box (values beyond the band are the band's
/// half width, with their sign), outside it max(background, distance to the box).
class GridFunction final : public sdf::CustomFunction {
 public:
  GridFunction(grid::LevelSet ls, const Aabb& box) : ls_(std::move(ls)), box_(box), bg_(ls_.background()) {}
  void evaluate(const double* x, const double* y, const double* z, size_t n, double* d) const override {
    std::vector<Vec3> p(n);
    for (size_t i = 0; i < n; ++i) p[i] = Vec3(x[i], y[i], z[i]);
    ls_.sampleWS(p.data(), n, d);
    for (size_t i = 0; i < n; ++i) {
      const Vec3 q = glm::max(box_.min - p[i], glm::max(Vec3(0.0), p[i] - box_.max));
      const double out = glm::length(q);
      if (out > 0.0) d[i] = std::max(bg_, out);
    }
  }

 private:
  grid::LevelSet ls_;
  Aabb box_;
  double bg_;
};

std::string describeSign(sdf::MeshSign s) {
  return s == sdf::MeshSign::Pseudonormal ? "pseudonormals" : "winding number";
}

}  // namespace

std::shared_ptr<const sdf::FileField> meshField(std::shared_ptr<const MeshSdf> sdf, const std::string& name) {
  auto f = std::make_shared<sdf::FileField>();
  const Aabb b = sdf->boundsWS();
  const double pad = 1e-9 * std::max(1.0, maxComponent(glm::abs(b.min)) + maxComponent(glm::abs(b.max)));
  f->boundsLS = Aabb{b.min - Vec3(pad), b.max + Vec3(pad)};
  f->lipschitz = 1.0;
  f->exact = true;
  f->description = "mesh " + name + ": " + std::to_string(sdf->triangleCount()) + " triangles, exact distance, sign by " +
                   describeSign(sdf->sign());
  f->function = std::make_shared<MeshFunction>(std::move(sdf));
  return f;
}

std::shared_ptr<const sdf::FileField> levelSetField(grid::LevelSet ls, const std::string& name) {
  if (ls.activeVoxelCount() == 0) throw Error(ErrorKind::InvalidInput, name + ": the level set is empty (no active voxel)");
  auto f = std::make_shared<sdf::FileField>();
  const double h = ls.voxelSize();
  const Aabb active = ls.activeBoundsWS();
  const Aabb box{active.min - Vec3(h), active.max + Vec3(h)};
  f->boundsLS = box;
  f->lipschitz = 1.0;
  f->exact = false;
  f->description = "grid " + name + ": voxel " + std::to_string(h) + ", " + std::to_string(ls.activeVoxelCount()) +
                   " active voxels, interpolated in its band";
  f->function = std::make_shared<GridFunction>(std::move(ls), box);
  return f;
}

sdf::FileResolver fileResolver() {
  // A file named by several nodes is read once per resolver (one scene); each node's own
  // options still apply (the cache key holds them).
  struct Cache {
    std::mutex mutex;
    std::map<std::string, std::shared_ptr<const sdf::FileField>> fields;
  };
  auto cache = std::make_shared<Cache>();
  return [cache](const sdf::NodeParams& params, const std::string& path) -> std::shared_ptr<const sdf::FileField> {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw Error(ErrorKind::Io, path + ": no such file");
    if (std::filesystem::is_directory(path, ec)) throw Error(ErrorKind::Io, path + ": is a folder, not a file");
    const std::string stem = std::filesystem::path(path).filename().string();
    std::string key = path;
    if (const auto* m = std::get_if<sdf::MeshFile>(&params))
      key += "|mesh|" + std::to_string(int(m->sign)) + "|" + std::to_string(m->voxelSize) + "|" + std::to_string(m->halfWidth);
    else key += "|grid";
    {
      std::lock_guard<std::mutex> lock(cache->mutex);
      if (auto it = cache->fields.find(key); it != cache->fields.end()) return it->second;
    }
    std::shared_ptr<const sdf::FileField> field;
    if (std::holds_alternative<sdf::GridFile>(params)) {
      field = levelSetField(grid::readVdb(path), stem);
    } else if (const auto* m = std::get_if<sdf::MeshFile>(&params)) {
      const mesh::Mesh mesh = io::readMesh(path);
      if (m->voxelSize > 0.0) {
        MeshToLevelSetOptions o;
        o.voxelSize = m->voxelSize;
        o.halfWidth = m->halfWidth;
        o.sign = m->sign;
        o.name = stem;
        MeshToLevelSetReport rep;
        grid::LevelSet ls;
        try {
          ls = meshToLevelSet(mesh, o, &rep);
        } catch (const Error& e) {
          throw e.inFile(path);  // an error about the node's voxel_size / half_width stays one: the reader names it
        }
        auto f = std::make_shared<sdf::FileField>(*levelSetField(std::move(ls), stem));
        f->warnings = rep.warnings;
        f->description = "mesh " + stem + " sampled at voxel " + std::to_string(m->voxelSize) + ", sign by " +
                         (rep.sign == sdf::MeshSign::Pseudonormal ? "pseudonormals" : "winding number");
        field = f;
      } else {
        std::shared_ptr<const MeshSdf> sdf;
        try {
          sdf = std::make_shared<MeshSdf>(mesh, m->sign);
        } catch (const Error& e) {
          throw Error(e.kind(), path + ": " + e.what());
        }
        auto f = std::make_shared<sdf::FileField>(*meshField(sdf, stem));
        if (std::string w = signWarning(sdf->diagnosis(), m->sign, sdf->sign()); !w.empty()) f->warnings.push_back(w);
        field = f;
      }
    } else {
      throw Error(ErrorKind::Internal, path + ": not a mesh or grid node");
    }
    std::lock_guard<std::mutex> lock(cache->mutex);
    cache->fields.emplace(key, field);
    return field;
  };
}

}  // namespace sdfkit::fields
