// Estimates of a job's memory before it allocates, and the refusal above the limit (resources.h).
#include "pipeline/resources.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.h"
#include "grid/level_set.h"

namespace sdfkit {

namespace {

// Per-element costs in bytes, from peak RSS against the counts of `sdfkit mesh --json` on the
// example scenes at 256 and 512 (docs/reliability.md), rounded up.
constexpr double kBaseBytes = 48.0 * 1024 * 1024;  // the process, OpenVDB, TBB, the program
constexpr double kBytesPerInstruction = 8192;      // programs specialised per block and leaf
constexpr double kBytesPerLeaf = 2300;             // 8^3 floats, masks, the tree above
constexpr double kBytesPerTriangle = 96;           // mesher arrays, the mesh, the writer's buffers
constexpr double kBytesPerVdbVoxel = 24;           // volumeToMesh's per-voxel data (method vdb)
constexpr double kVoxelsPerLeaf = 64;              // band voxels per leaf (the examples hold 80-180)
constexpr double kTrianglesPerBandVoxel = 1.5;     // per active voxel of a band one voxel wide

struct Job {
  double voxelSize = 0.0;
  double halfWidth = 1.0;
  double denseVoxels = 0.0;
  double longest = 0.0;  ///< longest axis of the sampling bounds
};

Job jobOf(const Scene& scene, const eval::Program& program, std::optional<double> voxelSize,
          std::optional<int> resolution, double halfWidth) {
  grid::SampleOptions so = grid::sampleOptionsFor(program, scene.bounds, voxelSize, resolution, halfWidth);
  Job j;
  j.voxelSize = so.voxelSize;
  j.halfWidth = halfWidth;
  const Vec3 cells = so.boundsWS.size() / so.voxelSize;
  j.denseVoxels = std::max(1.0, cells.x) * std::max(1.0, cells.y) * std::max(1.0, cells.z);
  j.longest = std::max({so.boundsWS.size().x, so.boundsWS.size().y, so.boundsWS.size().z});
  return j;
}

/// Active voxels at the job's voxel size from two coarse passes, and the exponent of growth.
double bandVoxels(const Scene& scene, const Job& job, bool* coarse) {
  // A copy compiled afresh: the job's program keeps its evaluation count (reports).
  const eval::Program probe = eval::compile(scene);
  auto countAt = [&](int n) {
    grid::SampleOptions so = grid::sampleOptionsFor(probe, scene.bounds, std::nullopt, n, job.halfWidth);
    grid::SampleStats st;
    grid::sample(probe, so, &st);
    return std::pair<double, double>(double(st.activeVoxels), so.voxelSize);
  };
  const auto [a1, h1] = countAt(64);
  const auto [a2, h2] = countAt(128);
  *coarse = true;
  if (job.voxelSize >= h2) return a2 * std::pow(h2 / job.voxelSize, 2.0);
  const double k = a1 > 0 && a2 > 0 ? std::clamp(std::log2(a2 / a1), 2.0, 3.0) : 2.0;
  return std::max(a2, 1.0) * std::pow(h2 / job.voxelSize, k);
}

double instructionsBytes(const eval::Program& program) { return kBytesPerInstruction * double(program.code().size()); }

/// Fills leaves, triangles and peak from the active voxels.
void complete(ResourceEstimate& e, double active, double halfWidth, double base, bool mesh, bool vdbMesher) {
  e.activeVoxels = uint64_t(std::min(active, 1.8e19));
  const double leaves = std::ceil(active / kVoxelsPerLeaf);
  e.leaves = uint64_t(std::min(leaves, 1.8e19));
  double peak = base + kBytesPerLeaf * leaves;
  if (mesh) {
    const double triangles = kTrianglesPerBandVoxel * active / std::max(1.0, halfWidth);
    e.triangles = uint64_t(std::min(triangles, 1.8e19));
    peak += kBytesPerTriangle * triangles;
    if (vdbMesher) peak += kBytesPerVdbVoxel * active;
  } else {
    peak += kBytesPerLeaf * leaves;  // the writer's copy of the grid
  }
  e.peakBytes = peak;
}

ResourceEstimate estimateScene(const Scene& scene, const eval::Program& program, std::optional<double> voxelSize,
                               std::optional<int> resolution, double halfWidth, bool mesh, bool vdbMesher,
                               std::optional<uint64_t> limit) {
  const Job job = jobOf(scene, program, voxelSize, resolution, halfWidth);
  const double base = kBaseBytes + instructionsBytes(program);
  ResourceEstimate e;
  e.voxelSize = job.voxelSize;
  // Every voxel of the box active: when even that fits, no pass is needed.
  complete(e, job.denseVoxels, halfWidth, base, mesh, vdbMesher);
  if (limit && e.peakBytes <= double(*limit)) return e;
  const double active = std::min(job.denseVoxels, bandVoxels(scene, job, &e.coarsePasses));
  complete(e, active, halfWidth, base, mesh, vdbMesher);
  if (limit && e.peakBytes > double(*limit) && double(*limit) > base) {
    // Memory above the base grows as 1 / h^2 for a resolved surface.
    const double h = job.voxelSize * std::sqrt((e.peakBytes - base) / (double(*limit) - base)) * 1.05;
    e.fittingVoxelSize = h;
    e.fittingResolution = int(std::floor(job.longest / h));
  }
  return e;
}

}  // namespace

uint64_t defaultMaxMemory() {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page <= 0) return uint64_t(16) << 30;
  return uint64_t(double(pages) * double(page) * 0.75);
}

std::string formatBytes(double bytes) {
  char text[64];
  if (bytes >= 1024.0 * 1024 * 1024) std::snprintf(text, sizeof text, "%.1f GB", bytes / (1024.0 * 1024 * 1024));
  else std::snprintf(text, sizeof text, "%.0f MB", bytes / (1024.0 * 1024));
  return text;
}

ResourceEstimate estimateMesh(const Scene& scene, const eval::Program& program, const MeshOptions& o) {
  const double hw = o.halfWidth.value_or(o.method == MeshMethod::Vdb ? 3.0 : 1.0);
  return estimateScene(scene, program, o.voxelSize, o.resolution, hw, true, o.method == MeshMethod::Vdb, std::nullopt);
}

ResourceEstimate estimateSample(const Scene& scene, const eval::Program& program, const SampleOptions& o) {
  return estimateScene(scene, program, o.voxelSize, o.resolution, o.halfWidth, false, false, std::nullopt);
}

ResourceEstimate estimateMesh(const grid::LevelSet& ls, const MeshOptions& o) {
  ResourceEstimate e;
  e.voxelSize = ls.voxelSize();
  const double hw = ls.voxelSize() > 0 ? std::max(1.0, ls.background() / ls.voxelSize()) : 1.0;
  complete(e, double(ls.activeVoxelCount()), hw, kBaseBytes + double(ls.memoryBytes()), true,
           o.method == MeshMethod::Vdb);
  e.leaves = ls.leafCount();
  return e;
}

void refuseAbove(const ResourceEstimate& e, uint64_t limit, const std::string& what) {
  if (!(e.peakBytes > double(limit))) return;
  auto count = [](uint64_t v) {
    std::string s = std::to_string(v);
    for (int i = int(s.size()) - 3; i > 0; i -= 3) s.insert(size_t(i), ",");
    return s;
  };
  char voxel[64];
  std::snprintf(voxel, sizeof voxel, "%g", e.voxelSize);
  std::string msg = what + ": the job would need about " + formatBytes(e.peakBytes) + " (estimated " +
                    count(e.activeVoxels) + " active voxels" +
                    (e.triangles ? ", " + count(e.triangles) + " triangles" : std::string()) + " at voxel size " + voxel +
                    "), above max_memory " + formatBytes(double(limit));
  if (e.fittingVoxelSize > 0) {
    char fit[64];
    std::snprintf(fit, sizeof fit, "%.3g", e.fittingVoxelSize);
    msg += std::string("; a voxel size of ") + fit + " or larger would fit" +
           (e.fittingResolution >= 2 ? " (resolution " + std::to_string(e.fittingResolution) + ")" : std::string());
  }
  throw Error(ErrorKind::Resources, msg);
}

namespace detail {
/// The check that meshScene() and sample() run before allocating (pipeline.cpp).
void checkSceneJob(const Scene& scene, const eval::Program& program, std::optional<double> voxelSize,
                   std::optional<int> resolution, double halfWidth, bool mesh, bool vdbMesher,
                   std::optional<uint64_t> maxMemory) {
  const uint64_t limit = maxMemory.value_or(defaultMaxMemory());
  ResourceEstimate e = estimateScene(scene, program, voxelSize, resolution, halfWidth, mesh, vdbMesher, limit);
  refuseAbove(e, limit, scene.sourceName.empty() ? std::string("the job") : scene.sourceName);
}
}  // namespace detail

}  // namespace sdfkit
