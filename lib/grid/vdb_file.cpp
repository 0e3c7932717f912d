// LevelSet accessors and .vdb file I/O.
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>

#include <filesystem>
#include <mutex>

#include "core/atomic_file.h"
#include "core/error.h"
#include "grid/vdb_access.h"

namespace sdfkit::grid {

namespace {
void initOpenVdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}
}  // namespace

LevelSet::LevelSet() : impl_(std::make_shared<Impl>()) {}
LevelSet::LevelSet(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}

LevelSet wrapVdbGrid(openvdb::FloatGrid::Ptr grid) {
  auto impl = std::make_shared<LevelSet::Impl>();
  impl->grid = std::move(grid);
  return LevelSet(impl);
}

double LevelSet::voxelSize() const { return impl_->grid ? impl_->grid->voxelSize()[0] : 0.0; }
double LevelSet::background() const { return impl_->grid ? impl_->grid->background() : 0.0; }
uint64_t LevelSet::activeVoxelCount() const { return impl_->grid ? impl_->grid->activeVoxelCount() : 0; }
uint64_t LevelSet::leafCount() const { return impl_->grid ? impl_->grid->tree().leafCount() : 0; }
size_t LevelSet::memoryBytes() const { return impl_->grid ? impl_->grid->memUsage() : 0; }
std::string LevelSet::name() const { return impl_->grid ? impl_->grid->getName() : std::string(); }

Aabb LevelSet::activeBoundsWS() const {
  Aabb box;
  if (!impl_->grid || impl_->grid->activeVoxelCount() == 0) return box;
  openvdb::CoordBBox bb = impl_->grid->evalActiveVoxelBoundingBox();
  openvdb::Vec3d a = impl_->grid->indexToWorld(bb.min()), b = impl_->grid->indexToWorld(bb.max());
  box.extend(Vec3(a.x(), a.y(), a.z()));
  box.extend(Vec3(b.x(), b.y(), b.z()));
  return box;
}

double LevelSet::sampleWS(const Vec3& p) const {
  openvdb::tools::GridSampler<openvdb::FloatGrid, openvdb::tools::BoxSampler> sampler(*impl_->grid);
  return sampler.wsSample(openvdb::Vec3d(p.x, p.y, p.z));
}

void writeVdb(const LevelSet& ls, const std::string& path) {
  initOpenVdb();
  if (!ls.impl()->grid) throw Error(ErrorKind::Internal, "writeVdb: empty level set");
  writeFileAtomically(path, [&](const std::string& tmp) {
    try {
      openvdb::io::File file(tmp);
      openvdb::GridPtrVec grids{ls.impl()->grid};
      file.write(grids);
      file.close();
    } catch (const openvdb::Exception& e) {
      throw Error(ErrorKind::Io, path + ": cannot write .vdb: " + e.what());
    }
  });
}

LevelSet readVdb(const std::string& path) {
  initOpenVdb();
  if (!std::filesystem::exists(path)) throw Error(ErrorKind::Io, path + ": no such file");
  openvdb::GridPtrVecPtr grids;
  try {
    openvdb::io::File file(path);
    file.open();
    grids = file.getGrids();
    file.close();
  } catch (const openvdb::Exception& e) {
    throw Error(ErrorKind::InvalidInput, path + ": not a readable .vdb file: " + e.what());
  }
  for (auto& g : *grids) {
    auto fg = openvdb::gridPtrCast<openvdb::FloatGrid>(g);
    if (fg && fg->getGridClass() == openvdb::GRID_LEVEL_SET) return wrapVdbGrid(fg);
  }
  throw Error(ErrorKind::InvalidInput, path + ": expected a float grid of class level set; the file has none");
}

}  // namespace sdfkit::grid
