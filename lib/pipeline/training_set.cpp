// Training sets for neural SDFs: uniform points in a box plus points near the surface, with
// signed distances and analytic gradients; written as CSV or NumPy .npy.
#include <charconv>
#include <cmath>
#include <cstring>
#include <random>

#include "core/atomic_file.h"
#include "core/error.h"
#include "pipeline/pipeline.h"
#include "validate/validate.h"

namespace sdfkit {

TrainingSet trainingSet(const Scene& scene, const TrainingSetOptions& o) {
  if (o.points == 0 || o.points > (size_t(1) << 32)) throwOptionError("points", "expected a number of points in [1, 2^32]");
  if (!(o.nearSurface >= 0.0) || !std::isfinite(o.nearSurface)) throwOptionError("near_surface", "expected a number >= 0");
  if (!(o.nearFraction >= 0.0 && o.nearFraction <= 1.0)) throwOptionError("near_fraction", "expected a number in [0, 1]");
  ThreadLimit limit(o.threads);
  const eval::Program program = eval::compile(scene);
  const Aabb box = o.boxWS ? *o.boxWS : (scene.bounds ? *scene.bounds : program.bounds());
  if (!box.finite() || box.empty())
    throw Error(ErrorKind::InvalidInput, scene.sourceName + ": the scene has no finite box for the points (add \"bounds\")");
  TrainingSet set;
  const size_t nNear = o.nearSurface > 0.0 ? size_t(std::llround(double(o.points) * o.nearFraction)) : 0;
  set.uniformPoints = o.points - nNear;
  set.pointsWS.reserve(o.points);
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (size_t i = 0; i < set.uniformPoints; ++i) set.pointsWS.push_back(box.min + Vec3(u(rng), u(rng), u(rng)) * box.size());
  if (nNear > 0) {
    // Surface points: a thin band's points projected onto the surface (validate::sampleImplicit).
    const validate::Field field = validate::Field::fromProgram(program);
    validate::ImplicitSampleOptions so;
    so.samples = nNear;
    so.seed = o.seed ^ 0x5eed5eed5eedULL;
    so.boxWS = box;
    so.bandWS = 0.01 * glm::length(box.size());
    const validate::ImplicitSamples surf = validate::sampleImplicit(field, so);
    if (surf.surfacePointsWS.empty())
      throw Error(ErrorKind::InvalidInput, scene.sourceName + ": no surface inside the box to sample near");
    set.surfaceMisses = nNear > surf.surfacePointsWS.size() ? nNear - surf.surfacePointsWS.size() : 0;
    std::normal_distribution<double> offset(0.0, o.nearSurface);
    for (size_t i = 0; i < nNear; ++i) {
      const Vec3& s = surf.surfacePointsWS[i % surf.surfacePointsWS.size()];
      set.pointsWS.push_back(s + Vec3(offset(rng), offset(rng), offset(rng)));
    }
  }
  set.distances.resize(set.pointsWS.size());
  set.gradients.resize(set.pointsWS.size());
  auto ws = program.workspace();
  program.analyticGradients(set.pointsWS.data(), set.pointsWS.size(), set.distances.data(), set.gradients.data(), ws);
  return set;
}

void saveTrainingSet(const TrainingSet& set, const std::string& path) {
  const size_t n = set.pointsWS.size();
  auto row = [&](size_t i, double* r) {
    const Vec3 &p = set.pointsWS[i], &g = set.gradients[i];
    const double v[7] = {p.x, p.y, p.z, set.distances[i], g.x, g.y, g.z};
    std::memcpy(r, v, sizeof v);
  };
  std::string bytes;
  if (hasExtension(path, ".npy")) {
    // NPY format 1.0: magic, version, header length (little-endian u16), a Python dict literal
    // padded with spaces to a multiple of 64 bytes and ended by '\n', then the data.
    std::string header = "{'descr': '<f8', 'fortran_order': False, 'shape': (" + std::to_string(n) + ", 7), }";
    const size_t total = 10 + header.size() + 1;
    header.append((64 - total % 64) % 64, ' ');
    header += '\n';
    bytes = std::string("\x93NUMPY\x01\x00", 8);
    bytes += char(header.size() & 0xff);
    bytes += char((header.size() >> 8) & 0xff);
    bytes += header;
    const size_t at = bytes.size();
    bytes.resize(at + n * 7 * sizeof(double));
    for (size_t i = 0; i < n; ++i) row(i, reinterpret_cast<double*>(&bytes[at]) + i * 7);  // x86-64: little-endian
  } else if (hasExtension(path, ".csv")) {
    bytes = "x,y,z,distance,gx,gy,gz\n";
    char buf[32];
    for (size_t i = 0; i < n; ++i) {
      double r[7];
      row(i, r);
      for (int k = 0; k < 7; ++k) {
        auto res = std::to_chars(buf, buf + sizeof buf, r[k]);
        bytes.append(buf, res.ptr);
        bytes += k == 6 ? '\n' : ',';
      }
    }
  } else {
    throw Error(ErrorKind::InvalidInput, path + ": expected an output path ending in .csv or .npy");
  }
  writeBytesAtomically(path, bytes);
}

}  // namespace sdfkit
