// Sparse, surface-following sampling of an SDF program into an OpenVDB level set.
#include <openvdb/openvdb.h>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <array>
#include <optional>
#include <cmath>
#include <cstdio>

#include "core/parallel.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/process.h"
#include "eval/prune.h"
#include "grid/vdb_access.h"

namespace sdfkit::grid {

using openvdb::Coord;
using LeafT = openvdb::FloatTree::LeafNodeType;

constexpr double kMaxCoordinate = 1e9;

double resolveVoxelSize(const Aabb& bounds, std::optional<double> voxelSize, std::optional<int> resolution) {
  if (voxelSize && resolution)
    throwOptionError("voxel_size", "exclusive with resolution: give one of them");
  if (voxelSize) {
    if (!(*voxelSize > 0.0) || !std::isfinite(*voxelSize))
      throwOptionError("voxel_size", "expected a positive number");
    return *voxelSize;
  }
  int n = resolution ? *resolution : 256;
  if (n < 2 || n > 16384) throwOptionError("resolution", "expected an integer in [2, 16384]");
  Vec3 size = bounds.size();
  double longest = std::max({size.x, size.y, size.z});
  return longest / n;
}

Aabb samplingBounds(const eval::Program& program, const std::optional<Aabb>& sceneBounds,
                    std::optional<double> voxelSize, std::optional<int> resolution, double halfWidth,
                    double* voxelSizeOut) {
  // The grid stores single-precision values and OpenVDB indexes voxels with 32-bit integers:
  // coordinates beyond 1e9 world units lose every digit that a voxel needs.
  auto checkReach = [](const Aabb& b, const char* which) {
    const double reach = std::max({std::abs(b.min.x), std::abs(b.min.y), std::abs(b.min.z), std::abs(b.max.x),
                                   std::abs(b.max.y), std::abs(b.max.z)});
    if (reach > kMaxCoordinate) {
      char text[64];
      std::snprintf(text, sizeof text, "%g", reach);
      throw Error(ErrorKind::InvalidInput, std::string(which) + " reach " + text +
                                               " world units, beyond sdfkit's limit of 1e+09 (the level set holds "
                                               "single-precision values); scale the scene down");
    }
  };
  if (sceneBounds) {
    checkReach(*sceneBounds, "the scene's bounds");
    *voxelSizeOut = resolveVoxelSize(*sceneBounds, voxelSize, resolution);
    return *sceneBounds;
  }
  const Aabb& nb = program.bounds();
  if (nb.empty()) throw Error(ErrorKind::InvalidInput, "the scene is empty: its SDF has no interior anywhere");
  if (!nb.finite())
    throw Error(ErrorKind::InvalidInput,
                "the scene is unbounded (it contains a plane, a 2D shape outside extrude and revolve, or another infinite node): add \"bounds\": "
                "{\"min\": [x,y,z], \"max\": [x,y,z]} to the scene file");
  checkReach(nb, "the nodes' bounds");
  double h = resolveVoxelSize(nb, voxelSize, resolution);
  *voxelSizeOut = h;
  return nb.expanded((halfWidth + 2.0) * h);
}

void checkVoxelSize(double voxelSize, const char* option) {
  if (voxelSize >= kMinVoxelSize) return;
  char text[160];
  std::snprintf(text, sizeof text,
                "the voxel size %.4g is below OpenVDB's smallest, %.4g world units; scale the scene up or use a coarser "
                "voxel",
                voxelSize, kMinVoxelSize);
  throw Error(ErrorKind::InvalidInput, option, text);
}

SampleOptions sampleOptionsFor(const eval::Program& program, const std::optional<Aabb>& sceneBounds,
                               std::optional<double> voxelSize, std::optional<int> resolution, double halfWidth) {
  if (!(halfWidth >= 1.0) || !(halfWidth <= 64.0))
    throwOptionError("half_width", "expected a number of voxels in [1, 64]");
  SampleOptions opt;
  opt.halfWidth = halfWidth;
  opt.boundsWS = samplingBounds(program, sceneBounds, voxelSize, resolution, halfWidth, &opt.voxelSize);
  checkVoxelSize(opt.voxelSize, voxelSize ? "voxel_size" : "resolution");
  const Vec3 cells = opt.boundsWS.size() / opt.voxelSize;
  if (cells.x * cells.y * cells.z > 1e13)
    throw Error(ErrorKind::InvalidInput, "the voxel size is too small for the bounds (" + std::to_string(uint64_t(cells.x)) +
                                             " x " + std::to_string(uint64_t(cells.y)) + " x " +
                                             std::to_string(uint64_t(cells.z)) + " cells)");
  return opt;
}

void clipToBox(const Aabb& boundsWS, const float* x, const float* y, const float* z, size_t n, float* d) {
  const Vec3 c = boundsWS.center(), h = 0.5 * boundsWS.size();
  const float cx = float(c.x), cy = float(c.y), cz = float(c.z);
  const float hx = float(h.x), hy = float(h.y), hz = float(h.z);
  for (size_t i = 0; i < n; ++i) {
    float qx = std::abs(x[i] - cx) - hx, qy = std::abs(y[i] - cy) - hy, qz = std::abs(z[i] - cz) - hz;
    float mx = std::max(qx, 0.f), my = std::max(qy, 0.f), mz = std::max(qz, 0.f);
    float box = std::sqrt(mx * mx + my * my + mz * mz) + std::min(std::max(qx, std::max(qy, qz)), 0.f);
    d[i] = std::max(d[i], box);
  }
}

namespace {

constexpr int kLevels = 3;
constexpr int kLog2[kLevels] = {12, 7, 3};  // FloatTree 5-4-3: 4096, 128, 8 voxels per side

int floorDiv(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }
int alignDown(int v, int size) { return floorDiv(v, size) * size; }

/// Evaluates max(sdf, box(bounds)) at world points, in float.
struct ClippedField {
  const eval::Program& program;
  Aabb bounds;
  void eval(const float* x, const float* y, const float* z, size_t n, float* d, eval::Workspace& ws) const {
    program.eval(x, y, z, n, d, ws);
    clipToBox(bounds, x, y, z, n, d);
  }
};

enum class Cls : uint8_t { Outside, Inside, Near };

/// What the steps of one sample() call share.
struct Sampling {
  const eval::Program& program;
  const SampleOptions& opt;
  double h;
  Coord lo, hi;  // the index box
  float bg;      // background: the band's half width in world units
  double L;      // Lipschitz bound used to skip nodes (at least 1)
  tbb::enumerable_thread_specific<eval::Workspace>& workspaces;
  SampleStats& stats;
};

/// The candidates of one level whose centre is farther than their half-diagonal plus the band
/// from the surface (|d| / L), classified inside or outside; the others are near (all near in
/// dense mode).
std::vector<Cls> classify(const Sampling& S, const std::vector<Coord>& candidates, int s) {
  std::vector<Cls> cls(candidates.size(), Cls::Near);
  if (S.opt.dense) return cls;
  const double h = S.h;
  const double halfDiag = std::sqrt(3.0) * 0.5 * (s - 1) * h;
  const double limit = halfDiag + S.opt.halfWidth * h;
  const ClippedField field{S.program, S.opt.boundsWS};
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, candidates.size(), 256), [&](const tbb::blocked_range<size_t>& r) {
    eval::Workspace& ws = S.workspaces.local();
    std::array<float, 256> xs, ys, zs, ds;
    size_t m = 0, base = r.begin();
    for (size_t i = r.begin(); i < r.end(); ++i) {
      const Coord& c = candidates[i];
      xs[m] = float((c.x() + 0.5 * (s - 1)) * h);
      ys[m] = float((c.y() + 0.5 * (s - 1)) * h);
      zs[m] = float((c.z() + 0.5 * (s - 1)) * h);
      if (++m == xs.size() || i + 1 == r.end()) {
        field.eval(xs.data(), ys.data(), zs.data(), m, ds.data(), ws);
        for (size_t j = 0; j < m; ++j) {
          double d = ds[j];
          cls[base + j] = std::abs(d) / S.L > limit ? (d < 0 ? Cls::Inside : Cls::Outside) : Cls::Near;
        }
        base += m;
        m = 0;
      }
    }
  });
  return cls;
}

/// Children of the near nodes of one level (at the leaf level: the near nodes themselves),
/// generated in parallel in fixed chunks and concatenated in chunk order, so the result does
/// not depend on the thread count.
std::vector<Coord> nearChildren(const Sampling& S, const std::vector<Coord>& candidates, const std::vector<Cls>& cls, int level) {
  const int s = 1 << kLog2[level];
  const int cs = level + 1 < kLevels ? 1 << kLog2[level + 1] : 0;
  const Coord lo = S.lo, hi = S.hi;
  const size_t chunk = 256, nChunks = (candidates.size() + chunk - 1) / chunk;
  std::vector<std::vector<Coord>> nextOf(nChunks);
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, nChunks, 1), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t c = r.begin(); c < r.end(); ++c)
      for (size_t i = c * chunk; i < std::min(candidates.size(), (c + 1) * chunk); ++i) {
        if (cls[i] != Cls::Near) continue;
        const Coord& o = candidates[i];
        if (level + 1 == kLevels) {
          nextOf[c].push_back(o);
          continue;
        }
        const int x0 = std::max(o.x(), alignDown(lo.x(), cs)), x1 = std::min(o.x() + s - 1, hi.x());
        const int y0 = std::max(o.y(), alignDown(lo.y(), cs)), y1 = std::min(o.y() + s - 1, hi.y());
        const int z0 = std::max(o.z(), alignDown(lo.z(), cs)), z1 = std::min(o.z() + s - 1, hi.z());
        for (int x = x0; x <= x1; x += cs)
          for (int y = y0; y <= y1; y += cs)
            for (int z = z0; z <= z1; z += cs) nextOf[c].emplace_back(x, y, z);
      }
  });
  std::vector<Coord> next;
  size_t total = 0;
  for (const auto& v : nextOf) total += v.size();
  next.reserve(total);
  for (const auto& v : nextOf) next.insert(next.end(), v.begin(), v.end());
  return next;
}

/// Descends the node hierarchy from the 4096-blocks covering the index box. Inside tiles above
/// the leaf level go into the tree serially through one accessor (consecutive tiles share their
/// parent node); leaf-sized inside tiles into leafLevelInside (assembled with the leaves).
/// Returns the origins of the leaves to evaluate.
std::vector<Coord> descend(const Sampling& S, openvdb::FloatTree& tree, std::vector<Coord>& leafLevelInside) {
  openvdb::tree::ValueAccessor<openvdb::FloatTree> treeAcc(tree);  // the serial insertions only
  std::vector<Coord> candidates;
  {
    const int s = 1 << kLog2[0];
    for (int x = alignDown(S.lo.x(), s); x <= S.hi.x(); x += s)
      for (int y = alignDown(S.lo.y(), s); y <= S.hi.y(); y += s)
        for (int z = alignDown(S.lo.z(), s); z <= S.hi.z(); z += s) candidates.emplace_back(x, y, z);
  }
  std::vector<Coord> leafOrigins;
  for (int level = 0; level < kLevels; ++level) {
    const std::vector<Cls> cls = classify(S, candidates, 1 << kLog2[level]);
    std::vector<Coord> next = nearChildren(S, candidates, cls, level);
    for (size_t i = 0; i < candidates.size(); ++i)
      if (cls[i] == Cls::Inside) {
        if (level + 1 == kLevels) leafLevelInside.push_back(candidates[i]);
        else treeAcc.addTile(openvdb::Index(kLevels - level), candidates[i], -S.bg, false);
        ++S.stats.insideTiles;
      }
    if (level + 1 == kLevels) leafOrigins.swap(next);
    if (level + 1 < kLevels) candidates.swap(next);
  }
  return leafOrigins;  // (treeAcc, whose cached nodes would predate the assembly, ends here)
}

inline int offsetOf(int x, int y, int z) { return (x << 6) | (y << 3) | z; }

/// The 512 values of the leaf at o into vals (LeafNode offset order: x major, z minor). Sparse
/// mode runs the node test on 4^3 and 2^3 blocks before voxels are evaluated, so the work per
/// leaf follows the band, not the leaf (voxels of skipped blocks get +-background with the
/// block's sign, exactly as a dense evaluation would after clamping).
void evaluateLeaf(const Sampling& S, const ClippedField& field, const Coord& o, eval::Workspace& ws, std::array<float, 512>& vals) {
  const double h = S.h;
  const float bg = S.bg;
  std::array<float, 512> xs, ys, zs, ds;
  std::array<int, 512> idx;
  if (S.opt.dense) {
    for (int i = 0; i < 512; ++i) {
      xs[size_t(i)] = float((o.x() + (i >> 6)) * h);
      ys[size_t(i)] = float((o.y() + ((i >> 3) & 7)) * h);
      zs[size_t(i)] = float((o.z() + (i & 7)) * h);
    }
    field.eval(xs.data(), ys.data(), zs.data(), 512, vals.data(), ws);
    return;
  }
  const double limit4 = (std::sqrt(3.0) * 1.5 * h + S.opt.halfWidth * h), limit2 = (std::sqrt(3.0) * 0.5 * h + S.opt.halfWidth * h);
  // 4^3 blocks
  float c4[8];
  for (int b = 0; b < 8; ++b) {
    xs[size_t(b)] = float((o.x() + (b & 1) * 4 + 1.5) * h);
    ys[size_t(b)] = float((o.y() + ((b >> 1) & 1) * 4 + 1.5) * h);
    zs[size_t(b)] = float((o.z() + ((b >> 2) & 1) * 4 + 1.5) * h);
  }
  field.eval(xs.data(), ys.data(), zs.data(), 8, c4, ws);
  // 2^3 blocks of the near 4^3 blocks
  int n2 = 0;
  int b2of[64];
  for (int b = 0; b < 8; ++b) {
    const int bx = (b & 1) * 4, by = ((b >> 1) & 1) * 4, bz = ((b >> 2) & 1) * 4;
    if (std::abs(double(c4[b])) / S.L > limit4) {
      const float v = c4[b] < 0 ? -bg : bg;
      for (int x = 0; x < 4; ++x)
        for (int y = 0; y < 4; ++y)
          for (int z = 0; z < 4; ++z) vals[size_t(offsetOf(bx + x, by + y, bz + z))] = v;
      continue;
    }
    for (int s = 0; s < 8; ++s) {
      const int sx = bx + (s & 1) * 2, sy = by + ((s >> 1) & 1) * 2, sz = bz + ((s >> 2) & 1) * 2;
      xs[size_t(n2)] = float((o.x() + sx + 0.5) * h);
      ys[size_t(n2)] = float((o.y() + sy + 0.5) * h);
      zs[size_t(n2)] = float((o.z() + sz + 0.5) * h);
      b2of[n2++] = offsetOf(sx, sy, sz);
    }
  }
  float c2[64];
  if (n2) field.eval(xs.data(), ys.data(), zs.data(), size_t(n2), c2, ws);
  // Voxels of the near 2^3 blocks
  int nv = 0;
  for (int j = 0; j < n2; ++j) {
    const int base = b2of[j];
    const int sx = base >> 6, sy = (base >> 3) & 7, sz = base & 7;
    if (std::abs(double(c2[j])) / S.L > limit2) {
      const float v = c2[j] < 0 ? -bg : bg;
      for (int c = 0; c < 8; ++c) vals[size_t(offsetOf(sx + (c & 1), sy + ((c >> 1) & 1), sz + ((c >> 2) & 1)))] = v;
      continue;
    }
    for (int c = 0; c < 8; ++c) {
      const int x = sx + (c & 1), y = sy + ((c >> 1) & 1), z = sz + ((c >> 2) & 1);
      xs[size_t(nv)] = float((o.x() + x) * h);
      ys[size_t(nv)] = float((o.y() + y) * h);
      zs[size_t(nv)] = float((o.z() + z) * h);
      idx[size_t(nv++)] = offsetOf(x, y, z);
    }
  }
  if (nv) field.eval(xs.data(), ys.data(), zs.data(), size_t(nv), ds.data(), ws);
  for (int j = 0; j < nv; ++j) vals[size_t(idx[size_t(j)])] = ds[size_t(j)];
}

/// evaluateLeaf for a group of leaves at once, for programs with custom functions (each call of
/// a custom function has a fixed cost: a Python function, a network's forward pass): the same
/// points in three calls per group instead of three per leaf, so the same values.
void evaluateLeafGroup(const Sampling& S, const ClippedField& field, const Coord* origins, size_t count,
                       eval::Workspace& ws, std::vector<std::array<float, 512>>& vals) {
  const double h = S.h;
  const float bg = S.bg;
  vals.resize(count);
  std::vector<float> xs, ys, zs, ds;
  std::vector<std::pair<uint32_t, int>> at;  // (leaf, voxel offset of the block or voxel)
  auto push = [&](const Coord& o, double x, double y, double z, uint32_t leaf, int offset) {
    xs.push_back(float((o.x() + x) * h));
    ys.push_back(float((o.y() + y) * h));
    zs.push_back(float((o.z() + z) * h));
    at.emplace_back(leaf, offset);
  };
  auto run = [&] {
    ds.resize(xs.size());
    if (!xs.empty()) field.eval(xs.data(), ys.data(), zs.data(), xs.size(), ds.data(), ws);
  };
  auto clear = [&] { xs.clear(), ys.clear(), zs.clear(), at.clear(); };
  auto fill = [&](std::array<float, 512>& v, int base, int size, float value) {
    const int sx = base >> 6, sy = (base >> 3) & 7, sz = base & 7;
    for (int x = 0; x < size; ++x)
      for (int y = 0; y < size; ++y)
        for (int z = 0; z < size; ++z) v[size_t(offsetOf(sx + x, sy + y, sz + z))] = value;
  };
  if (S.opt.dense) {
    for (uint32_t l = 0; l < count; ++l)
      for (int i = 0; i < 512; ++i) push(origins[l], i >> 6, (i >> 3) & 7, i & 7, l, i);
    run();
    for (size_t j = 0; j < at.size(); ++j) vals[at[j].first][size_t(at[j].second)] = ds[j];
    return;
  }
  const double limit4 = (std::sqrt(3.0) * 1.5 * h + S.opt.halfWidth * h), limit2 = (std::sqrt(3.0) * 0.5 * h + S.opt.halfWidth * h);
  for (uint32_t l = 0; l < count; ++l)
    for (int b = 0; b < 8; ++b)
      push(origins[l], (b & 1) * 4 + 1.5, ((b >> 1) & 1) * 4 + 1.5, ((b >> 2) & 1) * 4 + 1.5, l,
           offsetOf((b & 1) * 4, ((b >> 1) & 1) * 4, ((b >> 2) & 1) * 4));
  // The blocks of this stage (size^3 voxels at `at`) farther than `limit` are filled with the
  // background of their sign; the others are returned for the next stage.
  auto keepNear = [&](double limit, int size) {
    run();
    std::vector<std::pair<uint32_t, int>> near;
    for (size_t j = 0; j < at.size(); ++j) {
      if (std::abs(double(ds[j])) / S.L > limit) fill(vals[at[j].first], at[j].second, size, ds[j] < 0 ? -bg : bg);
      else near.push_back(at[j]);
    }
    clear();
    return near;
  };
  const std::vector<std::pair<uint32_t, int>> near4 = keepNear(limit4, 4);
  for (const auto& [l, base] : near4) {
    const int bx = base >> 6, by = (base >> 3) & 7, bz = base & 7;
    for (int s = 0; s < 8; ++s) {
      const int sx = bx + (s & 1) * 2, sy = by + ((s >> 1) & 1) * 2, sz = bz + ((s >> 2) & 1) * 2;
      push(origins[l], sx + 0.5, sy + 0.5, sz + 0.5, l, offsetOf(sx, sy, sz));
    }
  }
  const std::vector<std::pair<uint32_t, int>> near2 = keepNear(limit2, 2);
  for (const auto& [l, base] : near2) {
    const int sx = base >> 6, sy = (base >> 3) & 7, sz = base & 7;
    for (int c = 0; c < 8; ++c) {
      const int x = sx + (c & 1), y = sy + ((c >> 1) & 1), z = sz + ((c >> 2) & 1);
      push(origins[l], x, y, z, l, offsetOf(x, y, z));
    }
  }
  run();
  for (size_t j = 0; j < at.size(); ++j) vals[at[j].first][size_t(at[j].second)] = ds[j];
}

/// A leaf of the values: nullptr when they are uniform (*inside tells an inside tile from
/// background). Values and the active mask are written straight into the leaf's buffer.
LeafT* makeLeaf(const Coord& o, const std::array<float, 512>& vals, float bg, uint8_t* inside) {
  bool anyActive = false, allNegative = true, allPositive = true;
  for (int i = 0; i < 512; ++i) {
    anyActive = anyActive || std::abs(vals[size_t(i)]) < bg;
    allNegative = allNegative && vals[size_t(i)] < 0;
    allPositive = allPositive && vals[size_t(i)] >= 0;
  }
  if (!anyActive && (allNegative || allPositive)) {
    *inside = allNegative ? 1 : 0;
    return nullptr;
  }
  auto* leaf = new LeafT(o, bg, false);
  float* buf = leaf->buffer().data();
  typename LeafT::NodeMaskType mask;
  for (int i = 0; i < 512; ++i) {
    const float d = vals[size_t(i)];
    const bool on = std::abs(d) < bg;
    buf[i] = on ? d : (d < 0 ? -bg : bg);
    if (on) mask.setOn(openvdb::Index(i));
  }
  leaf->setValueMask(mask);
  return leaf;
}

/// Fills the leaves in parallel; each task owns its leaves until they are handed to the tree.
/// Large trees are pruned per leaf (through 128^3 and 32^3 blocks, eval/prune.h): union
/// children provably farther than others, smooth unions whose operands differ by more than k,
/// and dead code are dropped, exactly over the leaf's voxels.
std::vector<LeafT*> fillLeaves(const Sampling& S, const std::vector<Coord>& leafOrigins, std::vector<uint8_t>& leafInside) {
  std::vector<LeafT*> leaves(leafOrigins.size(), nullptr);
  leafInside.assign(leafOrigins.size(), 0);
  ProgressStage progress("sampling", leafOrigins.size());
  std::unique_ptr<eval::LeafPrograms> leafPrograms;
  if (S.opt.prune && S.program.code().size() > 24 && !S.program.hasCustom()) {
    std::vector<std::array<int, 3>> origins(leafOrigins.size());
    for (size_t i = 0; i < leafOrigins.size(); ++i) origins[i] = {leafOrigins[i].x(), leafOrigins[i].y(), leafOrigins[i].z()};
    leafPrograms = std::make_unique<eval::LeafPrograms>(S.program, origins, S.h, 0);
    S.stats.meanInstructionsPerLeaf = leafPrograms->meanInstructions();
  }
  if (S.program.hasCustom()) {
    // Groups of 64 leaves: up to 32,768 points per evaluation (Program::eval calls the custom
    // functions with up to kWideBatch of them at once). A custom function may fail: the leaves
    // made so far are freed before the error goes on.
    constexpr size_t kGroup = 64;
    const ClippedField field{S.program, S.opt.boundsWS};
    const size_t groups = (leafOrigins.size() + kGroup - 1) / kGroup;
    try {
      sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, groups, 1), [&](const tbb::blocked_range<size_t>& r) {
        eval::Workspace& ws = S.workspaces.local();
        std::vector<std::array<float, 512>> vals;
        for (size_t g = r.begin(); g < r.end(); ++g) {
          const size_t first = g * kGroup, count = std::min(kGroup, leafOrigins.size() - first);
          evaluateLeafGroup(S, field, leafOrigins.data() + first, count, ws, vals);
          for (size_t l = 0; l < count; ++l)
            leaves[first + l] = makeLeaf(leafOrigins[first + l], vals[l], S.bg, &leafInside[first + l]);
          progress.add(count);
        }
      });
    } catch (...) {
      for (LeafT* leaf : leaves) delete leaf;
      throw;
    }
    return leaves;
  }
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, leafOrigins.size(), 8), [&](const tbb::blocked_range<size_t>& r) {
    eval::Workspace& ws = S.workspaces.local();
    std::array<float, 512> vals;
    for (size_t li = r.begin(); li < r.end(); ++li) {
      const eval::Program& lp = leafPrograms ? leafPrograms->forLeaf(li) : S.program;
      const ClippedField field{lp, S.opt.boundsWS};
      evaluateLeaf(S, field, leafOrigins[li], ws, vals);
      leaves[li] = makeLeaf(leafOrigins[li], vals, S.bg, &leafInside[li]);
    }
    progress.add(r.size());
  });
  return leaves;
}

/// Assembly: leaves and leaf-sized inside tiles go into their 128^3 parents in parallel (one
/// task per parent, parents in coordinate order), then the parents into the tree serially.
void assemble(const Sampling& S, openvdb::FloatTree& tree, const std::vector<Coord>& leafOrigins,
              const std::vector<LeafT*>& leaves, const std::vector<uint8_t>& leafInside,
              const std::vector<Coord>& leafLevelInside) {
  using Int5 = openvdb::FloatTree::RootNodeType::ChildNodeType;
  using Int4 = Int5::ChildNodeType;
  const float bg = S.bg;
  struct Item {
    Coord origin;
    LeafT* leaf;  // nullptr: an inside tile
  };
  std::vector<Item> items;
  items.reserve(leafOrigins.size() + leafLevelInside.size());
  for (size_t li = 0; li < leafOrigins.size(); ++li) {
    if (leaves[li]) {
      items.push_back({leafOrigins[li], leaves[li]});
      ++S.stats.leafNodes;
    } else if (leafInside[li]) {
      items.push_back({leafOrigins[li], nullptr});
      ++S.stats.insideTiles;
    }
  }
  for (const Coord& o : leafLevelInside) items.push_back({o, nullptr});
  auto parentOf = [](const Coord& c) { return Coord(c.x() & ~127, c.y() & ~127, c.z() & ~127); };
  sdfkit::core::parallelSort(items.begin(), items.end(), [&](const Item& a, const Item& b) {
    const Coord pa = parentOf(a.origin), pb = parentOf(b.origin);
    return pa != pb ? pa < pb : a.origin < b.origin;
  });
  std::vector<size_t> runStart;
  for (size_t i = 0; i < items.size(); ++i)
    if (i == 0 || parentOf(items[i].origin) != parentOf(items[i - 1].origin)) runStart.push_back(i);
  runStart.push_back(items.size());
  std::vector<Int4*> parents(runStart.size() - 1, nullptr);
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, parents.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t k = r.begin(); k < r.end(); ++k) {
      auto* node = new Int4(parentOf(items[runStart[k]].origin), bg, false);
      for (size_t i = runStart[k]; i < runStart[k + 1]; ++i) {
        if (items[i].leaf) node->addLeaf(items[i].leaf);
        else node->addTile(1, items[i].origin, -bg, false);
      }
      parents[k] = node;
    }
  });
  for (Int4* node : parents) {
    Int5* top = tree.root().probeNode<Int5>(node->origin());
    if (!top) {
      top = new Int5(node->origin(), bg, false);
      tree.root().addChild(top);
    }
    top->addChild(node);
  }
}

}  // namespace

IndexBox indexBoxOf(const Aabb& boundsWS, double h) {
  const Vec3 loW = boundsWS.min / h, hiW = boundsWS.max / h;
  IndexBox b;
  for (int a = 0; a < 3; ++a) b.min[size_t(a)] = int(std::floor(loW[a])), b.max[size_t(a)] = int(std::ceil(hiW[a]));
  return b;
}

LevelSet sample(const eval::Program& program, const SampleOptions& opt, SampleStats* statsOut) {
  Stopwatch clock;
  if (!(opt.voxelSize > 0.0)) throw Error(ErrorKind::InvalidInput, "voxel size must be positive");
  if (!opt.boundsWS.finite() || opt.boundsWS.empty())
    throw Error(ErrorKind::InvalidInput, "sampling bounds must be finite and non-empty");
  if (!(opt.halfWidth >= 1.0)) throwOptionError("half_width", "expected at least 1 voxel");
  const double h = opt.voxelSize;
  const Vec3 loW = opt.boundsWS.min / h, hiW = opt.boundsWS.max / h;
  for (int a = 0; a < 3; ++a)
    if (std::abs(loW[a]) > 1e9 || std::abs(hiW[a]) > 1e9)
      throw Error(ErrorKind::InvalidInput, "voxel size too small for the bounds (index range overflows)");
  const IndexBox box = indexBoxOf(opt.boundsWS, h);
  const Coord lo(box.min[0], box.min[1], box.min[2]), hi(box.max[0], box.max[1], box.max[2]);
  // The nodes visited: those overlapping the restriction (tiles); their values do not depend on it.
  Coord visitLo = lo, visitHi = hi;
  if (opt.restrictIndex) {
    visitLo = Coord::maxComponent(lo, Coord(opt.restrictIndex->min[0], opt.restrictIndex->min[1], opt.restrictIndex->min[2]));
    visitHi = Coord::minComponent(hi, Coord(opt.restrictIndex->max[0], opt.restrictIndex->max[1], opt.restrictIndex->max[2]));
  }
  const uint64_t evalStart = program.evaluationCount();

  SampleStats stats;
  stats.denseVoxels = uint64_t(hi.x() - lo.x() + 1) * uint64_t(hi.y() - lo.y() + 1) * uint64_t(hi.z() - lo.z() + 1);
  tbb::enumerable_thread_specific<eval::Workspace> workspaces([&] { return program.workspace(); });
  const Sampling S{program, opt, h, visitLo, visitHi, float(opt.halfWidth * h), std::max(1.0, program.lipschitz()), workspaces, stats};

  auto grid = openvdb::FloatGrid::create(S.bg);
  grid->setTransform(openvdb::math::Transform::createLinearTransform(h));
  grid->setGridClass(openvdb::GRID_LEVEL_SET);
  grid->setName(opt.gridName);
  openvdb::FloatTree& tree = grid->tree();

  std::vector<Coord> leafLevelInside;
  const bool nothing = visitLo.x() > visitHi.x() || visitLo.y() > visitHi.y() || visitLo.z() > visitHi.z();
  const std::vector<Coord> leafOrigins = nothing ? std::vector<Coord>() : descend(S, tree, leafLevelInside);
  std::vector<uint8_t> leafInside;
  const std::vector<LeafT*> leaves = fillLeaves(S, leafOrigins, leafInside);
  assemble(S, tree, leafOrigins, leaves, leafInside, leafLevelInside);
  stats.leavesEvaluated = leafOrigins.size();
  stats.activeVoxels = tree.activeVoxelCount();
  stats.sdfEvaluations = program.evaluationCount() - evalStart;
  stats.seconds = clock.seconds();
  if (statsOut) *statsOut = stats;
  return wrapVdbGrid(grid);
}

}  // namespace sdfkit::grid
