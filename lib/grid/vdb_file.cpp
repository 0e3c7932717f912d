// LevelSet accessors and .vdb file I/O.
#include <openvdb/io/File.h>
#include <openvdb/io/Stream.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>
#include <tbb/version.h>

#include <cctype>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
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
/// OpenVDB stamps each file with a random UUID (36 characters at byte 21 of the header:
/// magic 8, file version 4, library version 4+4, grid-offsets flag 1). To make the same
/// grid give the same bytes, replace it with a UUID-shaped FNV-1a hash of the rest.
void makeUuidDeterministic(const std::string& tmp, const std::string& path) {
  std::fstream f(tmp, std::ios::in | std::ios::out | std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  constexpr size_t kAt = 21, kLen = 36;
  if (bytes.size() < kAt + kLen) throw Error(ErrorKind::Io, path + ": OpenVDB wrote a truncated file");
  for (size_t i = 0; i < kLen; ++i) {
    char c = bytes[kAt + i];
    bool dash = i == 8 || i == 13 || i == 18 || i == 23;
    if (dash ? c != '-' : !std::isxdigit(static_cast<unsigned char>(c))) return;  // unknown layout: leave as is
  }
  uint64_t h1 = 1469598103934665603ull, h2 = 1099511628211ull * 31;
  for (size_t i = 0; i < bytes.size(); ++i) {
    if (i >= kAt && i < kAt + kLen) continue;
    h1 = (h1 ^ uint8_t(bytes[i])) * 1099511628211ull;
    h2 = (h2 ^ uint8_t(bytes[i])) * 0x100000001b3ull + 7;
  }
  char hex[33];
  std::snprintf(hex, sizeof hex, "%016llx%016llx", (unsigned long long)h1, (unsigned long long)h2);
  std::string uuid = std::string(hex, 8) + "-" + std::string(hex + 8, 4) + "-" + std::string(hex + 12, 4) + "-" +
                     std::string(hex + 16, 4) + "-" + std::string(hex + 20, 12);
  f.clear();
  f.seekp(std::streamoff(kAt));
  f.write(uuid.data(), std::streamsize(kLen));
  f.flush();
  if (!f) throw Error(ErrorKind::Io, path + ": cannot finish writing the .vdb file");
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

void LevelSet::sampleWS(const Vec3* p, size_t n, double* out) const {
  openvdb::FloatGrid::ConstAccessor acc = impl_->grid->getConstAccessor();
  openvdb::tools::GridSampler<openvdb::FloatGrid::ConstAccessor, openvdb::tools::BoxSampler> sampler(
      acc, impl_->grid->transform());
  for (size_t i = 0; i < n; ++i) out[i] = sampler.wsSample(openvdb::Vec3d(p[i].x, p[i].y, p[i].z));
}

void writeVdb(const LevelSet& ls, const std::string& path, const std::string& source) {
  initOpenVdb();
  if (!ls.impl()->grid) throw Error(ErrorKind::Internal, "writeVdb: empty level set");
  // A copy with its own metadata and the same (shared) tree: the level set is left as it is.
  openvdb::FloatGrid::Ptr out = ls.impl()->grid->copy();
  out->insertMeta("sdfkit_version", openvdb::StringMetadata(SDFKIT_VERSION));
  out->insertMeta("sdfkit_voxel_size", openvdb::DoubleMetadata(ls.voxelSize()));
  if (!source.empty())
    out->insertMeta("sdfkit_source", openvdb::StringMetadata(std::filesystem::path(source).filename().string()));
  writeFileAtomically(path, [&](const std::string& tmp) {
    try {
      openvdb::io::File file(tmp);
      openvdb::GridPtrVec grids{out};
      file.write(grids);
      file.close();
    } catch (const openvdb::Exception& e) {
      throw Error(ErrorKind::Io, path + ": cannot write .vdb: " + e.what());
    }
    makeUuidDeterministic(tmp, path);
  });
}

std::vector<LibraryVersion> libraryVersions() {
  return {{"OpenVDB", OPENVDB_LIBRARY_VERSION_STRING}, {"TBB", TBB_VERSION_STRING}};
}

LevelSet readVdb(const std::string& path) {
  initOpenVdb();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw Error(ErrorKind::Io, path + ": no such file");
  const uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) throw Error(ErrorKind::Io, path + ": cannot read (not a regular file?)");
  if (size == 0) throw Error(ErrorKind::InvalidInput, path + ": the file is empty; expected an OpenVDB level set");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorKind::Io, path + ": cannot open for reading");
  char head[8] = {};
  in.read(head, sizeof head);
  // OpenVDB's magic number, 0x56444220 as a little-endian int64: " BDV" and four zero bytes.
  if (size < 8 || std::memcmp(head, " BDV\0\0\0\0", 8) != 0) {
    const std::string text(head, size_t(in.gcount()));
    const size_t first = text.find_first_not_of(" \t\r\n");
    if (first != std::string::npos && text[first] == '{')
      throw Error(ErrorKind::InvalidInput, path + ": this is JSON text (a scene?), not an OpenVDB level set; a scene "
                                                  "file needs the extension .json");
    throw Error(ErrorKind::InvalidInput, path + ": not an OpenVDB file (it does not start with the .vdb magic number)");
  }
  in.seekg(0);
  // OpenVDB's readers do not check the stream after each read: a cut file makes them read
  // lengths from a failed stream (a 200-byte cut printed a 1.7 GB message). Reading through a
  // stream that throws at the first short read stops at the cut.
  in.exceptions(std::ios::failbit | std::ios::badbit | std::ios::eofbit);
  auto brief = [](std::string what) {
    if (what.size() > 200) what = what.substr(0, 200) + "...";
    for (char& c : what)
      if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
    return what;
  };
  openvdb::GridPtrVecPtr grids;
  try {
    openvdb::io::Stream stream(in, /*delayLoad=*/false);
    grids = stream.getGrids();
  } catch (const std::ios_base::failure&) {
    throw Error(ErrorKind::InvalidInput, path + ": truncated or corrupt .vdb file: a read ran past its end (" +
                                             std::to_string(size) + " bytes)");
  } catch (const std::bad_alloc&) {
    throw Error(ErrorKind::InvalidInput, path + ": corrupt .vdb file: it declares a size that cannot be allocated");
  } catch (const std::length_error&) {
    throw Error(ErrorKind::InvalidInput, path + ": corrupt .vdb file: it declares a size that cannot be allocated");
  } catch (const openvdb::Exception& e) {
    throw Error(ErrorKind::InvalidInput, path + ": not a readable .vdb file: " + brief(e.what()));
  }
  if (grids)
    for (auto& g : *grids) {
      auto fg = openvdb::gridPtrCast<openvdb::FloatGrid>(g);
      if (fg && fg->getGridClass() == openvdb::GRID_LEVEL_SET) return wrapVdbGrid(fg);
    }
  throw Error(ErrorKind::InvalidInput, path + ": expected a float grid of class level set; the file has none");
}

}  // namespace sdfkit::grid
