// Tiled meshing: plans, one tile as a job, the welder, parts, the index and the merge (tiles.h).
#include "core/parallel.h"
#include "pipeline/tiles.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <unordered_map>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/process.h"
#include "io/mesh_file.h"
#include "mesh/postprocess.h"
#include "pipeline/mesh_steps.h"
#include "pipeline/thin_features.h"

namespace sdfkit {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

namespace {

constexpr const char* kIndexName = "index.gltf";
constexpr const char* kManifestName = "manifest.json";

std::string partStem(size_t index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "tile_%06zu", index);
  return buf;
}

json boxJson(const Aabb& b) { return json{{"min", {b.min.x, b.min.y, b.min.z}}, {"max", {b.max.x, b.max.y, b.max.z}}}; }

Aabb boxFromJson(const json& j) {
  Aabb b;
  for (int a = 0; a < 3; ++a) b.min[a] = j.at("min").at(size_t(a)).get<double>(), b.max[a] = j.at("max").at(size_t(a)).get<double>();
  return b;
}

uint64_t fnv1aFile(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw Error(ErrorKind::Io, path + ": cannot open for reading");
  uint64_t h = 1469598103934665603ull;
  std::vector<unsigned char> buf(1 << 20);
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), f)) > 0)
    for (size_t i = 0; i < n; ++i) h = (h ^ buf[i]) * 1099511628211ull;
  const bool bad = std::ferror(f) != 0;
  std::fclose(f);
  if (bad) throw Error(ErrorKind::Io, path + ": read failed");
  return h;
}

std::string hex64(uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

std::string readText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorKind::Io, path + ": cannot open for reading");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

json parseJsonFile(const std::string& path) {
  try {
    return json::parse(readText(path));
  } catch (const json::exception& e) {
    throw Error(ErrorKind::InvalidInput, path + ": not valid JSON (" + e.what() + ")");
  }
}

/// Seam vertices are those within this many voxels of an inner cut plane: the only ones that
/// two tiles can share.
constexpr double kSeamReach = 4.0;

}  // namespace

// ---------------------------------------------------------------------------------------------
// Plans

void validateTileOptions(const TileOptions& t, const MeshOptions& m) {
  if (t.tiles && t.tileSize) throwOptionError("tiles", "give either tiles or tile_size, not both");
  if (!t.tiles && !t.tileSize) throwOptionError("tiles", "expected tiles (NX, NY, NZ) or tile_size");
  if (t.tiles)
    for (int n : *t.tiles)
      if (n < 1 || n > 1024) throwOptionError("tiles", "expected three tile counts in [1, 1024], got " + std::to_string(n));
  if (t.tileSize && *t.tileSize < 16) throwOptionError("tile_size", "expected at least 16 cells per tile side");
  if (t.marginVoxels < 4 || t.marginVoxels > 256) throwOptionError("margin", "expected a margin of 4 to 256 voxels");
  if (m.decimate || m.maxTriangles > 0)
    throwOptionError("decimate", "decimation is not available with tiles (it would move the vertices the tiles share); "
                                 "decimate the merged mesh");
  if (m.method == MeshMethod::Vdb && m.adaptivity > 0.0)
    throwOptionError("adaptivity", "tiles need adaptivity 0 (adaptive cells would cross the cuts differently on each side)");
}

Tile TilePlan::tile(size_t index) const {
  if (index >= size())
    throwOptionError("tile", "expected a tile index in [0, " + std::to_string(size() - 1) + "], got " + std::to_string(index));
  Tile t;
  t.index = index;
  t.cell = {int(index / (size_t(counts[1]) * size_t(counts[2]))), int((index / size_t(counts[2])) % size_t(counts[1])),
            int(index % size_t(counts[2]))};
  for (size_t a = 0; a < 3; ++a) {
    const int c = t.cell[a];
    t.owned.min[a] = cuts[a][size_t(c)];
    t.owned.max[a] = cuts[a][size_t(c) + 1];
    t.sampled.min[a] = std::max(lattice.min[a], t.owned.min[a] - marginVoxels);
    t.sampled.max[a] = std::min(lattice.max[a], t.owned.max[a] + marginVoxels);
    t.ownedWS.min[int(a)] = double(t.owned.min[a]) * voxelSize;
    t.ownedWS.max[int(a)] = double(t.owned.max[a]) * voxelSize;
  }
  return t;
}

bool TilePlan::owns(const Tile& t, const Vec3& c) const {
  for (size_t a = 0; a < 3; ++a) {
    if (t.cell[a] > 0 && !(c[int(a)] >= double(t.owned.min[a]) * voxelSize)) return false;
    if (t.cell[a] + 1 < counts[a] && !(c[int(a)] < double(t.owned.max[a]) * voxelSize)) return false;
  }
  return true;
}

std::string TilePlan::key() const {
  std::ostringstream s;
  s.precision(17);
  s << methodName(method) << " h=" << voxelSize << " bounds=" << boundsWS.min.x << "," << boundsWS.min.y << ","
    << boundsWS.min.z << "," << boundsWS.max.x << "," << boundsWS.max.y << "," << boundsWS.max.z << " margin=" << marginVoxels;
  for (size_t a = 0; a < 3; ++a) {
    s << " cuts" << "xyz"[a] << "=";
    for (size_t i = 0; i < cuts[a].size(); ++i) s << (i ? "," : "") << cuts[a][i];
  }
  return s.str();
}

TilePlan planTiles(const Scene& scene, const eval::Program& program, const MeshOptions& mesh, const TileOptions& t) {
  validateMeshOptions(mesh, MeshInput::Scene);
  validateTileOptions(t, mesh);
  const double halfWidth = mesh.halfWidth.value_or(mesh.method == MeshMethod::Vdb ? 3.0 : 1.0);
  grid::SampleOptions so;
  try {
    so = grid::sampleOptionsFor(program, scene.bounds, mesh.voxelSize, mesh.resolution, halfWidth);
  } catch (const Error& e) {
    throw e.inFile(scene.sourceName);
  }
  TilePlan plan;
  plan.voxelSize = so.voxelSize;
  plan.boundsWS = so.boundsWS;
  plan.lattice = grid::indexBoxOf(so.boundsWS, so.voxelSize);
  plan.marginVoxels = t.marginVoxels;
  plan.method = mesh.method;
  for (size_t a = 0; a < 3; ++a) {
    const int lo = plan.lattice.min[a], cells = plan.lattice.max[a] - lo;
    int n = t.tiles ? (*t.tiles)[a] : (cells + *t.tileSize - 1) / *t.tileSize;
    n = std::max(n, 1);
    if (n > cells)
      throwOptionError("tiles", std::string("axis ") + "xyz"[a] + " has " + std::to_string(cells) +
                                    " cells, fewer than the " + std::to_string(n) + " tiles asked for");
    plan.counts[a] = n;
    for (int k = 0; k <= n; ++k)
      plan.cuts[a].push_back(t.tiles ? lo + int(int64_t(k) * cells / n) : lo + std::min(k * *t.tileSize, cells));
  }
  return plan;
}

// ---------------------------------------------------------------------------------------------
// One tile

namespace {

/// Keeps the triangles whose centroid the tile owns, and the vertices they use (in order).
void keepOwned(mesh::Mesh& m, const TilePlan& plan, const Tile& tile) {
  const size_t nt = m.triangleCount();
  std::vector<uint8_t> keep(nt, 0);
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, nt, 4096), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t t = r.begin(); t < r.end(); ++t) {
      const uint32_t* v = &m.indices[3 * t];
      const Vec3 c = (Vec3(m.positions[v[0]]) + Vec3(m.positions[v[1]]) + Vec3(m.positions[v[2]])) / 3.0;
      keep[t] = plan.owns(tile, c);
    }
  });
  std::vector<uint32_t> remap(m.positions.size(), UINT32_MAX);
  size_t out = 0;
  for (size_t t = 0; t < nt; ++t) {
    if (!keep[t]) continue;
    for (int k = 0; k < 3; ++k) m.indices[3 * out + size_t(k)] = m.indices[3 * t + size_t(k)];
    if (!m.triangleMaterial.empty()) m.triangleMaterial[out] = m.triangleMaterial[t];
    for (int k = 0; k < 3; ++k) remap[m.indices[3 * out + size_t(k)]] = 0;
    ++out;
  }
  m.indices.resize(3 * out);
  if (!m.triangleMaterial.empty()) m.triangleMaterial.resize(out);
  uint32_t next = 0;
  for (size_t v = 0; v < m.positions.size(); ++v)
    if (remap[v] == 0) {
      remap[v] = next;
      m.positions[next] = m.positions[v];
      if (!m.normals.empty()) m.normals[next] = m.normals[v];
      if (m.colors.size() == m.positions.size()) m.colors[next] = m.colors[v];
      ++next;
    }
  if (m.colors.size() == m.positions.size()) m.colors.resize(next);
  else m.colors.clear();
  m.positions.resize(next);
  if (!m.normals.empty()) m.normals.resize(next);
  for (uint32_t& i : m.indices) i = remap[i];
}

}  // namespace

MeshResult meshTile(const Scene& scene, const eval::Program& program, const TilePlan& plan, size_t index,
                    const MeshOptions& o) {
  validateMeshOptions(o, MeshInput::Scene);
  const Tile tile = plan.tile(index);
  ThreadLimit limit(o.threads);
  MeshResult out;
  MeshReport& r = out.report;
  r.method = o.method;
  r.warnings = scene.warnings;
  const double halfWidth = o.halfWidth.value_or(o.method == MeshMethod::Vdb ? 3.0 : 1.0);
  {
    // The tile's estimate: a job over the sampled box at the plan's voxel size.
    Scene part = scene;
    part.bounds = Aabb{Vec3(tile.sampled.min[0], tile.sampled.min[1], tile.sampled.min[2]) * plan.voxelSize,
                       Vec3(tile.sampled.max[0], tile.sampled.max[1], tile.sampled.max[2]) * plan.voxelSize};
    try {
      detail::checkSceneJob(part, program, plan.voxelSize, std::nullopt, halfWidth, true, o.method == MeshMethod::Vdb,
                            o.maxMemory);
    } catch (const Error& e) {
      throw e.inFile(scene.sourceName);
    }
  }
  grid::SampleOptions so;
  so.voxelSize = plan.voxelSize;
  so.halfWidth = halfWidth;
  so.boundsWS = plan.boundsWS;
  so.restrictIndex = tile.sampled;
  grid::SampleStats stats;
  grid::LevelSet ls = grid::sample(program, so, &stats);
  r.sampleSeconds = stats.seconds;
  r.voxelSize = plan.voxelSize;
  r.activeVoxels = stats.activeVoxels;
  r.leafNodes = stats.leafNodes;
  r.boundsWS = plan.boundsWS;
  Stopwatch clock;
  // No edge collapses in a tile: they change connectivity near the cuts, where both tiles'
  // triangles must meet vertex for vertex.
  detail::MesherInputs in;
  in.program = &program;
  in.materials = scene.materials;
  in.collapseEdges = false;
  out.mesh = detail::runMesher(std::move(ls), in, o, r);
  keepOwned(out.mesh, plan, tile);
  mesh::sortByMaterial(out.mesh);
  r.meshSeconds = clock.seconds();
  r.sdfEvaluations = program.evaluationCount();
  r.triangles = out.mesh.triangleCount();
  r.vertices = out.mesh.vertexCount();
  r.materials = mesh::materialRuns(out.mesh).size();
  return out;
}

double estimateTileSurface(const eval::Program& program, const TilePlan& plan, size_t index) {
  const Tile tile = plan.tile(index);
  const double h = plan.voxelSize;
  int side = 0;
  for (size_t a = 0; a < 3; ++a) side = std::max(side, tile.owned.max[a] - tile.owned.min[a]);
  const double step = std::max(8.0, double(side) / 24.0) * h;
  std::array<int, 3> n{};
  for (size_t a = 0; a < 3; ++a)
    n[a] = std::max(1, int(std::ceil(double(tile.owned.max[a] - tile.owned.min[a]) * h / step)));
  std::vector<float> x, y, z;
  for (int i = 0; i < n[0]; ++i)
    for (int j = 0; j < n[1]; ++j)
      for (int k = 0; k < n[2]; ++k) {
        x.push_back(float(tile.ownedWS.min.x + (i + 0.5) * step));
        y.push_back(float(tile.ownedWS.min.y + (j + 0.5) * step));
        z.push_back(float(tile.ownedWS.min.z + (k + 0.5) * step));
      }
  std::vector<float> d(x.size());
  eval::Workspace ws = program.workspace();
  program.eval(x.data(), y.data(), z.data(), x.size(), d.data(), ws);
  grid::clipToBox(plan.boundsWS, x.data(), y.data(), z.data(), x.size(), d.data());
  const double reach = std::max(1.0, program.lipschitz()) * 0.5 * std::sqrt(3.0) * step;
  double cellsNear = 0;
  for (float v : d) cellsNear += std::abs(double(v)) <= reach ? 1.0 : 0.0;
  return cellsNear * step * step;  // about the surface area
}

std::vector<std::vector<size_t>> assignTiles(const eval::Program& program, const TilePlan& plan, int workers) {
  if (workers < 1) throwOptionError("workers", "expected at least one worker");
  std::vector<std::pair<double, size_t>> cost;
  for (size_t i = 0; i < plan.size(); ++i) cost.emplace_back(estimateTileSurface(program, plan, i) + 1e-12, i);
  std::stable_sort(cost.begin(), cost.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<std::vector<size_t>> out(static_cast<size_t>(workers));
  std::vector<double> load(size_t(workers), 0.0);
  for (const auto& [c, i] : cost) {
    const size_t w = size_t(std::min_element(load.begin(), load.end()) - load.begin());
    out[w].push_back(i);
    load[w] += c;
  }
  for (auto& v : out) std::sort(v.begin(), v.end());
  return out;
}

// ---------------------------------------------------------------------------------------------
// The welder

struct TileMerger::Impl {
  const TilePlan plan;
  mesh::Mesh merged;
  struct Key {
    uint32_t x, y, z;
    bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z; }
  };
  struct KeyHash {
    size_t operator()(const Key& k) const {
      uint64_t h = (uint64_t(k.x) * 0x9E3779B97F4A7C15ull) ^ (uint64_t(k.y) * 0xC2B2AE3D27D4EB4Full) ^
                   (uint64_t(k.z) * 0x165667B19E3779F9ull);
      return size_t(h ^ (h >> 29));
    }
  };
  /// Seam vertices by position: the merged vertices there and the part each came from. A vertex
  /// is welded to one of another part only, and each merged vertex takes at most one vertex of a
  /// part: two distinct vertices of one part at the same position (vdb makes such pairs, its
  /// zero-area triangles) stay two, as in the untiled mesh.
  struct Entry {
    uint32_t vertex;
    uint32_t part;
    uint32_t lastPartWelded;
  };
  std::unordered_map<Key, std::vector<Entry>, KeyHash> seam;
  size_t welded = 0;
  uint32_t parts = 0;
  bool first = true;

  explicit Impl(const TilePlan& p) : plan(p) {}

  bool nearCut(const Vec3f& p) const {
    const double reach = kSeamReach * plan.voxelSize;
    for (size_t a = 0; a < 3; ++a) {
      // The inner cuts next to p (cuts are increasing): the first at or above it and the one below.
      const std::vector<int>& c = plan.cuts[a];
      const double x = double(p[int(a)]);
      auto it = std::lower_bound(c.begin() + 1, c.end() - 1, x, [&](int cut, double v) { return double(cut) * plan.voxelSize < v; });
      if (it != c.end() - 1 && std::abs(x - double(*it) * plan.voxelSize) <= reach) return true;
      if (it != c.begin() + 1 && std::abs(x - double(*(it - 1)) * plan.voxelSize) <= reach) return true;
    }
    return false;
  }
};

TileMerger::TileMerger(const TilePlan& plan) : impl_(std::make_unique<Impl>(plan)) {}
TileMerger::~TileMerger() = default;

void TileMerger::add(const mesh::Mesh& t) {
  Impl& s = *impl_;
  mesh::Mesh& m = s.merged;
  if (s.first) m.materials = {Material{"default"}}, s.first = false;
  // Materials by value, in the order the triangles first use them (the same whether the tiles
  // come from memory or from their part files, which keep only the materials they use).
  auto same = [](const Material& a, const Material& b) {
    return a.name == b.name && a.baseColor == b.baseColor && a.metallic == b.metallic && a.roughness == b.roughness;
  };
  std::vector<int32_t> materialOf(t.materials.size() + 1, -1);
  auto mapMaterial = [&](int32_t tm) {
    const size_t i = tm >= 0 && size_t(tm) < t.materials.size() ? size_t(tm) : 0;
    if (materialOf[i] >= 0) return materialOf[i];
    const Material src = t.materials.empty() ? Material{"default"} : t.materials[i];
    size_t k = 0;
    while (k < m.materials.size() && !same(m.materials[k], src)) ++k;
    if (k == m.materials.size()) m.materials.push_back(src);
    return materialOf[i] = int32_t(k);
  };
  const bool normals = t.normals.size() == t.positions.size() && (m.positions.empty() || m.normals.size() == m.positions.size());
  if (!normals) m.normals.clear();
  std::vector<uint32_t> remap(t.positions.size());
  for (size_t v = 0; v < t.positions.size(); ++v) {
    const Vec3f& p = t.positions[v];
    if (s.nearCut(p)) {
      Impl::Key k;
      std::memcpy(&k.x, &p.x, 4), std::memcpy(&k.y, &p.y, 4), std::memcpy(&k.z, &p.z, 4);
      std::vector<Impl::Entry>& entries = s.seam[k];
      Impl::Entry* match = nullptr;
      for (Impl::Entry& e : entries)
        if (e.part != s.parts && e.lastPartWelded != s.parts) {
          match = &e;
          break;
        }
      if (match) {
        match->lastPartWelded = s.parts;
        remap[v] = match->vertex;
        ++s.welded;
        continue;
      }
      entries.push_back(Impl::Entry{uint32_t(m.positions.size()), s.parts, UINT32_MAX});
    }
    remap[v] = uint32_t(m.positions.size());
    m.positions.push_back(p);
    if (normals) m.normals.push_back(t.normals[v]);
  }
  for (uint32_t i : t.indices) m.indices.push_back(remap[i]);
  const bool mats = t.triangleMaterial.size() == t.triangleCount();
  for (size_t f = 0; f < t.triangleCount(); ++f) m.triangleMaterial.push_back(mapMaterial(mats ? t.triangleMaterial[f] : 0));
  ++s.parts;
}

mesh::Mesh TileMerger::take() {
  mesh::Mesh m = std::move(impl_->merged);
  impl_->merged = mesh::Mesh();
  impl_->seam.clear();
  if (m.materials.empty()) m.materials = {Material{"default"}};
  mesh::sortByMaterial(m);
  return m;
}

size_t TileMerger::weldedVertices() const { return impl_->welded; }

// ---------------------------------------------------------------------------------------------
// Parts, index and manifest

bool isPartsFolder(const std::string& output) {
  if (output.empty()) return false;
  if (output.back() == '/') return true;
  for (const char* e : {".glb", ".gltf", ".obj", ".ply", ".stl", ".off"})
    if (hasExtension(output, e)) return false;
  return true;
}

namespace {

json planJson(const TilePlan& p) {
  json cuts = json::array();
  for (size_t a = 0; a < 3; ++a) cuts.push_back(p.cuts[a]);
  return json{{"key", p.key()},
              {"method", methodName(p.method)},
              {"voxel_size", p.voxelSize},
              {"bounds", boxJson(p.boundsWS)},
              {"lattice", {{"min", p.lattice.min}, {"max", p.lattice.max}}},
              {"counts", p.counts},
              {"cuts", cuts},
              {"margin", p.marginVoxels},
              {"tiles", p.size()}};
}

TilePlan planFromJson(const json& j) {
  TilePlan p;
  p.method = parseMeshMethod(j.at("method").get<std::string>());
  p.voxelSize = j.at("voxel_size").get<double>();
  p.boundsWS = boxFromJson(j.at("bounds"));
  p.lattice.min = j.at("lattice").at("min").get<std::array<int, 3>>();
  p.lattice.max = j.at("lattice").at("max").get<std::array<int, 3>>();
  p.counts = j.at("counts").get<std::array<int, 3>>();
  for (size_t a = 0; a < 3; ++a) p.cuts[a] = j.at("cuts").at(a).get<std::vector<int>>();
  p.marginVoxels = j.at("margin").get<int>();
  return p;
}

json partJson(const TilePart& t, const TilePlan& plan) {
  json j{{"index", t.index},
         {"cell", t.cell},
         {"owned_bounds", boxJson(t.ownedWS)},
         {"mesh_bounds", t.meshBoundsWS ? boxJson(*t.meshBoundsWS) : json()},
         {"triangles", t.triangles},
         {"vertices", t.vertices},
         {"file", t.file},
         {"bin", t.bin},
         {"checksum_fnv1a64", t.bin.empty() ? "" : hex64(t.checksum)},
         {"seconds", {{"sample", t.sampleSeconds}, {"mesh", t.meshSeconds}, {"write", t.writeSeconds}}},
         {"worker", t.worker},
         {"unrepaired_pairs", t.remainingIntersections},
         {"warnings", t.warnings}};
  j["plan"] = planJson(plan);
  return j;
}

TilePart partFromJson(const json& j) {
  TilePart t;
  t.index = j.at("index").get<size_t>();
  t.cell = j.at("cell").get<std::array<int, 3>>();
  t.ownedWS = boxFromJson(j.at("owned_bounds"));
  if (!j.at("mesh_bounds").is_null()) t.meshBoundsWS = boxFromJson(j.at("mesh_bounds"));
  t.triangles = j.at("triangles").get<size_t>();
  t.vertices = j.at("vertices").get<size_t>();
  t.file = j.at("file").get<std::string>();
  t.bin = j.at("bin").get<std::string>();
  const std::string c = j.at("checksum_fnv1a64").get<std::string>();
  t.checksum = c.empty() ? 0 : std::stoull(c, nullptr, 16);
  t.sampleSeconds = j.at("seconds").at("sample").get<double>();
  t.meshSeconds = j.at("seconds").at("mesh").get<double>();
  t.writeSeconds = j.at("seconds").at("write").get<double>();
  t.worker = j.at("worker").get<int>();
  t.remainingIntersections = j.at("unrepaired_pairs").get<uint64_t>();
  t.warnings = j.at("warnings").get<std::vector<std::string>>();
  return t;
}

/// A tile's entry from its mesh job (no file yet).
TilePart partOf(const TilePlan& plan, size_t index, const MeshResult& m, int worker) {
  const Tile tile = plan.tile(index);
  TilePart part;
  part.index = index;
  part.cell = tile.cell;
  part.ownedWS = tile.ownedWS;
  if (m.mesh.triangleCount() > 0) part.meshBoundsWS = mesh::boundsOf(m.mesh);
  part.triangles = m.report.triangles;
  part.vertices = m.report.vertices;
  part.sampleSeconds = m.report.sampleSeconds;
  part.meshSeconds = m.report.meshSeconds;
  part.worker = worker;
  if (m.report.contour) {
    part.remainingIntersections = m.report.contour->remainingIntersections;
    part.thinDetected = m.report.contour->thinDetected;
  }
  part.warnings = m.report.warnings;
  return part;
}

/// Meshes one tile and writes its part (.gltf + .bin, then its .json entry, each atomically).
TilePart writePart(const Scene& scene, const eval::Program& program, const TilePlan& plan, size_t index,
                   const MeshOptions& o, const fs::path& folder, int worker) {
  MeshResult m = meshTile(scene, program, plan, index, o);
  TilePart part = partOf(plan, index, m, worker);
  Stopwatch clock;
  const std::string stem = partStem(index);
  if (m.mesh.triangleCount() > 0) {
    part.file = stem + ".gltf";
    part.bin = stem + ".bin";
    io::writeMesh(m.mesh, (folder / part.file).string());
    part.checksum = fnv1aFile((folder / part.bin).string());
  }
  part.writeSeconds = clock.seconds();
  writeBytesAtomically((folder / (stem + ".json")).string(), partJson(part, plan).dump(1) + "\n");
  return part;
}

/// The index: one glTF scene whose nodes are the parts' meshes, their buffers the parts' .bin
/// files (the parts' documents renumbered into one).
void writeIndex(const fs::path& folder, const std::vector<TilePart>& parts) {
  json doc{{"asset", {{"version", "2.0"}, {"generator", std::string("sdfkit ") + SDFKIT_VERSION}}}};
  json buffers = json::array(), views = json::array(), accessors = json::array(), meshes = json::array(),
       nodes = json::array(), materials = json::array(), sceneNodes = json::array();
  for (const TilePart& p : parts) {
    if (p.file.empty()) continue;
    const json t = parseJsonFile((folder / p.file).string());
    const size_t b0 = buffers.size(), v0 = views.size(), a0 = accessors.size();
    std::vector<size_t> materialOf;
    if (t.contains("materials"))
      for (const json& mat : t["materials"]) {
        size_t k = 0;
        while (k < materials.size() && materials[k] != mat) ++k;
        if (k == materials.size()) materials.push_back(mat);
        materialOf.push_back(k);
      }
    for (json b : t.at("buffers")) buffers.push_back(b);
    for (json v : t.at("bufferViews")) {
      v["buffer"] = v["buffer"].get<size_t>() + b0;
      views.push_back(v);
    }
    for (json a : t.at("accessors")) {
      if (a.contains("bufferView")) a["bufferView"] = a["bufferView"].get<size_t>() + v0;
      accessors.push_back(a);
    }
    for (json m : t.at("meshes")) {
      for (json& prim : m["primitives"]) {
        for (auto& [name, acc] : prim["attributes"].items()) acc = acc.get<size_t>() + a0;
        if (prim.contains("indices")) prim["indices"] = prim["indices"].get<size_t>() + a0;
        if (prim.contains("material")) prim["material"] = materialOf.at(prim["material"].get<size_t>());
      }
      m["name"] = partStem(p.index);
      nodes.push_back(json{{"name", partStem(p.index)}, {"mesh", meshes.size()}});
      sceneNodes.push_back(nodes.size() - 1);
      meshes.push_back(m);
    }
  }
  if (!materials.empty()) doc["materials"] = materials;
  if (!meshes.empty()) {
    doc["buffers"] = buffers, doc["bufferViews"] = views, doc["accessors"] = accessors, doc["meshes"] = meshes;
    doc["nodes"] = nodes;
  }
  json sceneJson{{"name", "sdfkit tiles"}};
  if (!sceneNodes.empty()) sceneJson["nodes"] = sceneNodes;  // (the spec forbids an empty list)
  doc["scenes"] = json::array({sceneJson});
  doc["scene"] = 0;
  writeBytesAtomically((folder / kIndexName).string(), doc.dump(1) + "\n");
}

void writeManifest(const fs::path& folder, const TilePlan& plan, const std::vector<TilePart>& parts) {
  json tiles = json::array();
  size_t triangles = 0;
  for (const TilePart& p : parts) {
    json j = partJson(p, plan);
    j.erase("plan");
    tiles.push_back(j);
    triangles += p.triangles;
  }
  json m{{"sdfkit_version", SDFKIT_VERSION}, {"index", kIndexName}, {"plan", planJson(plan)}, {"triangles", triangles},
         {"tiles", tiles}};
  writeBytesAtomically((folder / kManifestName).string(), m.dump(1) + "\n");
}

void removeIndex(const fs::path& folder) {
  std::error_code ec;
  fs::remove(folder / kIndexName, ec);
  fs::remove(folder / kManifestName, ec);
}

TiledReport reportOf(const TilePlan& plan, const std::string& output, bool folder) {
  TiledReport r;
  r.output = output;
  r.folder = folder;
  r.planKey = plan.key();
  r.counts = plan.counts;
  r.voxelSize = plan.voxelSize;
  r.boundsWS = plan.boundsWS;
  r.method = plan.method;
  return r;
}

/// The part of tile `index` already in the folder, when it is of this plan and its .bin matches
/// its checksum (--resume); otherwise none.
std::optional<TilePart> existingPart(const fs::path& dir, const std::string& key, size_t index) {
  const fs::path entry = dir / (partStem(index) + ".json");
  if (!fs::exists(entry)) return std::nullopt;
  try {
    const json j = json::parse(readText(entry.string()));
    if (planFromJson(j.at("plan")).key() != key) return std::nullopt;
    TilePart p = partFromJson(j);
    if (p.index != index) return std::nullopt;
    if (!p.bin.empty() && (!fs::exists(dir / p.file) || !fs::exists(dir / p.bin) || fnv1aFile((dir / p.bin).string()) != p.checksum))
      return std::nullopt;
    return p;
  } catch (const std::exception&) {
    return std::nullopt;  // unreadable: made again
  }
}

/// Removes the tile_NNNNNN.{json,gltf,bin} files that are not parts of this plan (a folder reused
/// for another job), so that a later merge sees one plan only.
void removeOtherPlansParts(const fs::path& dir, const std::string& key, size_t tiles) {
  std::vector<fs::path> stale;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.size() < 11 || name.rfind("tile_", 0) != 0 || e.path().extension() != ".json") continue;
    bool ours = false;
    try {
      const json j = json::parse(readText(e.path().string()));
      ours = planFromJson(j.at("plan")).key() == key && j.at("index").get<size_t>() < tiles;
    } catch (const std::exception&) {
    }
    if (!ours) stale.push_back(e.path());
  }
  for (const fs::path& p : stale) {
    std::error_code ec;
    for (const char* ext : {".json", ".gltf", ".bin"}) fs::remove(fs::path(p).replace_extension(ext), ec);
  }
}

void checkTiledOutput(const std::string& output, const MeshOptions& o, const TiledRunOptions& run) {
  const bool folder = isPartsFolder(output);
  if (!folder && !run.only.empty())
    throwOptionError("tile", "one tile writes a part: give a folder as the output, not the mesh file " + output);
  if (folder && (o.topology || o.selfIntersections))
    throwOptionError("topology", "the topology report needs the merged mesh: give a mesh file as the output (or run "
                                 "`sdfkit check` on the merged file)");
  if (!run.save.preview.empty())
    throwOptionError("preview", "is not written by tiled jobs: run `sdfkit view` on the merged mesh");
  if (folder) {
    // Parts are plain glTF (their index renumbers them); the compact forms apply to one merged file.
    const char* merged = "applies to a merged mesh file, not to a folder of parts (sdfkit merge -o writes one)";
    if (run.save.quantize) throwOptionError("quantize", merged);
    if (run.save.compress) throwOptionError("compress", merged);
    if (o.vertexColors) throwOptionError("vertex_colors", merged);
  } else {
    io::meshFormatFromPath(output);
    validateSaveOptions(run.save, output);
    checkWritableTarget(output);
  }
}

}  // namespace

TiledReport meshTiled(const std::string& inputPath, const std::string& output, const MeshOptions& o,
                      const TileOptions& t, const TiledRunOptions& run) {
  validateMeshOptions(o, MeshInput::Scene);
  validateTileOptions(t, o);
  if (isLevelSetPath(inputPath))
    throw Error(ErrorKind::InvalidInput, inputPath + ": tiles mesh scenes; a .vdb level set is meshed whole");
  checkTiledOutput(output, o, run);
  const Scene scene = loadScene(inputPath);
  const eval::Program program = eval::compile(scene);
  return meshTiled(scene, program, output, o, t, run);
}

TiledReport meshTiled(const Scene& scene, const eval::Program& program, const std::string& output, const MeshOptions& o,
                      const TileOptions& t, const TiledRunOptions& run) {
  Stopwatch total;
  validateMeshOptions(o, MeshInput::Scene);
  validateTileOptions(t, o);
  checkTiledOutput(output, o, run);
  const bool folder = isPartsFolder(output);
  const TilePlan plan = planTiles(scene, program, o, t);
  std::vector<size_t> tiles = run.only;
  if (tiles.empty())
    for (size_t i = 0; i < plan.size(); ++i) tiles.push_back(i);
  for (size_t i : tiles) plan.tile(i);  // range check before any work
  TiledReport r = reportOf(plan, output, folder);
  r.warnings = scene.warnings;
  const char* killTile = std::getenv("SDFKIT_TEST_KILL_TILE");  // test hook: die before this tile's part

  if (folder) {
    const fs::path dir(output);
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir)) throw Error(ErrorKind::Io, output + ": cannot create the folder (" + ec.message() + ")");
    checkWritableTarget((dir / kManifestName).string());
    // A new run invalidates an old index first, so that no index ever lists parts of two runs.
    if (run.writeIndex) removeIndex(dir);
    const std::string key = plan.key();
    if (run.only.empty()) removeOtherPlansParts(dir, key, plan.size());
    for (size_t i : tiles) {
      if (run.resume) {
        if (std::optional<TilePart> done = existingPart(dir, key, i)) {
          ++r.resumedTiles;
          r.triangles += done->triangles;
          r.vertices += done->vertices;
          r.parts.push_back(std::move(*done));
          continue;
        }
      }
      if (killTile && std::to_string(i) == killTile) std::raise(SIGKILL);
      TilePart part = writePart(scene, program, plan, i, o, dir, run.worker);
      if (run.afterTile) run.afterTile(part);
      r.triangles += part.triangles;
      r.vertices += part.vertices;
      r.parts.push_back(std::move(part));
    }
    if (run.writeIndex && tiles.size() == plan.size()) {
      writeIndex(dir, r.parts);
      writeManifest(dir, plan, r.parts);
      r.indexWritten = true;
    }
  } else {
    TileMerger merger(plan);
    for (size_t i : tiles) {
      if (killTile && std::to_string(i) == killTile) std::raise(SIGKILL);
      MeshResult m = meshTile(scene, program, plan, i, o);
      TilePart part = partOf(plan, i, m, run.worker);
      merger.add(m.mesh);
      if (run.afterTile) run.afterTile(part);
      r.parts.push_back(std::move(part));
    }
    r.weldedVertices = merger.weldedVertices();
    mesh::Mesh merged = merger.take();
    MeshReport post;
    post.voxelSize = plan.voxelSize;
    MeshOptions po = o;
    detail::postProcess(merged, &program, po, post);  // (the program: vertex colours, when asked)
    r.warnings.insert(r.warnings.end(), post.warnings.begin(), post.warnings.end());
    r.topology = post.topology;
    r.selfIntersections = post.selfIntersections;
    saveMesh(merged, output, run.save);
    r.triangles = merged.triangleCount();
    r.vertices = merged.vertexCount();
    r.indexWritten = true;
  }
  uint64_t thin = 0;
  for (const TilePart& p : r.parts) thin += p.thinDetected;
  r.thinDetected = thin;
  if (r.triangles == 0 && tiles.size() == plan.size())
    r.warnings.push_back(detail::kEmptySurfaceWarning);
  if (thin > 0) r.warnings.push_back(tiledThinFeatureWarning(r.parts, plan.voxelSize));
  r.totalSeconds = total.seconds();
  r.peakRssMb = peakRssMb();
  return r;
}

TiledReport mergeParts(const std::string& folderPath, const std::string& mergedOutput, const SaveOptions& save) {
  Stopwatch total;
  const fs::path dir(folderPath);
  if (!fs::is_directory(dir)) throw Error(ErrorKind::Io, folderPath + ": not a folder of tile parts");
  if (!mergedOutput.empty()) {
    io::meshFormatFromPath(mergedOutput);
    checkWritableTarget(mergedOutput);
  }
  std::map<size_t, TilePart> parts;
  std::optional<TilePlan> plan;
  std::string key;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("tile_", 0) != 0 || e.path().extension() != ".json") continue;
    const json j = parseJsonFile(e.path().string());
    try {
      const TilePlan p = planFromJson(j.at("plan"));
      if (!plan) plan = p, key = p.key();
      else if (p.key() != key)
        throw Error(ErrorKind::InvalidInput, e.path().string() + ": a part of another job (its plan differs from the "
                                                                 "other parts': " + p.key() + " vs " + key + ")");
      TilePart part = partFromJson(j);
      parts[part.index] = part;
    } catch (const json::exception& x) {
      throw Error(ErrorKind::InvalidInput, e.path().string() + ": not a tile part entry (" + x.what() + ")");
    }
  }
  if (!plan) throw Error(ErrorKind::InvalidInput, folderPath + ": no tile parts (tile_*.json) in this folder");
  std::vector<size_t> missing;
  for (size_t i = 0; i < plan->size(); ++i)
    if (!parts.count(i)) missing.push_back(i);
  if (!missing.empty()) {
    std::string list;
    for (size_t k = 0; k < missing.size() && k < 10; ++k) list += (k ? ", " : "") + std::to_string(missing[k]);
    if (missing.size() > 10) list += ", ...";
    throw Error(ErrorKind::InvalidInput, folderPath + ": " + std::to_string(missing.size()) + " of " +
                                             std::to_string(plan->size()) + " tiles have no part yet (" + list +
                                             "); run them with --tile I, then merge again");
  }
  std::vector<TilePart> list;
  for (auto& [i, p] : parts) {
    if (!p.bin.empty()) {
      const fs::path bin = dir / p.bin;
      if (!fs::exists(bin) || !fs::exists(dir / p.file))
        throw Error(ErrorKind::InvalidInput, bin.string() + ": missing (tile " + std::to_string(i) + ")");
      if (fnv1aFile(bin.string()) != p.checksum)
        throw Error(ErrorKind::InvalidInput, bin.string() + ": damaged (its checksum differs from " + partStem(i) + ".json)");
    }
    list.push_back(p);
  }
  removeIndex(dir);
  writeIndex(dir, list);
  writeManifest(dir, *plan, list);
  TiledReport r = reportOf(*plan, mergedOutput.empty() ? folderPath : mergedOutput, mergedOutput.empty());
  r.parts = list;
  r.indexWritten = true;
  for (const TilePart& p : list) r.triangles += p.triangles, r.vertices += p.vertices;
  if (!mergedOutput.empty()) {
    TileMerger merger(*plan);
    for (const TilePart& p : list)
      if (!p.file.empty()) merger.add(io::readMesh((dir / p.file).string()));
    r.weldedVertices = merger.weldedVertices();
    mesh::Mesh merged = merger.take();
    saveMesh(merged, mergedOutput, save);
    r.triangles = merged.triangleCount();
    r.vertices = merged.vertexCount();
  }
  r.totalSeconds = total.seconds();
  r.peakRssMb = peakRssMb();
  return r;
}

std::string tiledThinFeatureWarning(const std::vector<TilePart>& parts, double voxelSize) {
  uint64_t edges = 0;
  std::vector<const TilePart*> worst;
  for (const TilePart& p : parts) {
    edges += p.thinDetected;
    if (p.thinDetected > 0) worst.push_back(&p);
  }
  std::sort(worst.begin(), worst.end(), [](const TilePart* a, const TilePart* b) {
    return a->thinDetected != b->thinDetected ? a->thinDetected > b->thinDetected : a->cell < b->cell;
  });
  std::string w = std::to_string(edges) +
                  " cell edges have a sign change between their samples that the grid missed (features thinner than a voxel, " +
                  detail::warningNumber(voxelSize) + "; counted per tile, margins included), most in tile";
  if (worst.size() > 1) w += "s";
  for (size_t i = 0; i < worst.size() && i < 3; ++i) {
    const TilePart& p = *worst[i];
    w += std::string(i ? (i + 1 == std::min<size_t>(3, worst.size()) ? " and " : ", ") : " ") + std::to_string(p.cell[0]) + "," +
         std::to_string(p.cell[1]) + "," + std::to_string(p.cell[2]) + " (" + std::to_string(p.thinDetected) + ")";
  }
  return w + "; to capture them mesh with voxel_size " + detail::warningNumber(voxelSize / 2) +
         " (half the current one) or smaller; where two shapes only touch, the gap is real and a finer voxel only narrows it";
}

std::string toJson(const TiledReport& r) {
  json tiles = json::array();
  for (const TilePart& p : r.parts) {
    json j{{"index", p.index},
           {"cell", p.cell},
           {"triangles", p.triangles},
           {"vertices", p.vertices},
           {"seconds", {{"sample", p.sampleSeconds}, {"mesh", p.meshSeconds}, {"write", p.writeSeconds}}},
           {"worker", p.worker},
           {"unrepaired_pairs", p.remainingIntersections}};
    if (!p.file.empty()) j["file"] = p.file;
    tiles.push_back(j);
  }
  json j{{"output", r.output},
         {"folder", r.folder},
         {"method", methodName(r.method)},
         {"voxel_size", r.voxelSize},
         {"bounds", boxJson(r.boundsWS)},
         {"tiles", r.counts},
         {"tile_count", size_t(r.counts[0]) * size_t(r.counts[1]) * size_t(r.counts[2])},
         {"triangles", r.triangles},
         {"vertices", r.vertices},
         {"welded_vertices", r.weldedVertices},
         {"resumed_tiles", r.resumedTiles},
         {"index_written", r.indexWritten},
         {"parts", tiles},
         {"seconds", {{"total", r.totalSeconds}}},
         {"peak_rss_mb", r.peakRssMb},
         {"warnings", r.warnings}};
  if (r.topology) {
    const mesh::Topology& t = *r.topology;
    j["topology"] = {{"closed", t.closed()}, {"manifold", t.manifold()}, {"oriented", t.oriented()},
                     {"boundary_edges", t.boundaryEdges}, {"non_manifold_edges", t.nonManifoldEdges},
                     {"components", t.components}, {"euler", t.euler}, {"volume", t.signedVolume}, {"area", t.area}};
  }
  if (r.selfIntersections) j["self_intersections"] = *r.selfIntersections;
  return j.dump(1);
}

}  // namespace sdfkit
