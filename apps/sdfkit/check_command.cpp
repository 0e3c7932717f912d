// check: flags -> CheckOptions -> sdfkit::check -> printed report (exit 1 above --max-error).
#include "check_command.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>

#include "core/error.h"
#include "pipeline/check_job.h"

namespace sdfkit::app {

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

/// "0.01" (world units) or "0.5vox" / "0.5 voxels".
Length parseLength(const std::string& text, const std::string& option) {
  const char* s = text.c_str();
  char* end = nullptr;
  double v = std::strtod(s, &end);
  std::string rest = end ? lower(std::string(end)) : std::string();
  while (!rest.empty() && rest.front() == ' ') rest.erase(rest.begin());
  Length l;
  l.value = v;
  if (rest == "vox" || rest == "voxel" || rest == "voxels") l.voxels = true;
  else if (!rest.empty() || end == s)
    throw Error(ErrorKind::InvalidInput, option + " " + text +
                                             ": expected a length in world units (e.g. 0.01) or in voxels (e.g. 0.5vox)");
  if (!(v >= 0.0) || !std::isfinite(v))
    throw Error(ErrorKind::InvalidInput, option + " " + text + ": expected a non-negative finite length");
  return l;
}

std::string fmtLen(double world, const std::optional<double>& voxel) {
  char buf[96];
  if (voxel) std::snprintf(buf, sizeof buf, "%.6g (%.4g vox)", world, world / *voxel);
  else std::snprintf(buf, sizeof buf, "%.6g", world);
  return buf;
}

void printStatsRow(const char* name, const validate::DistanceStats& s, const std::optional<double>& voxel) {
  std::printf("  %-17s %9zu  %11.5g %11.5g %11.5g %11.5g %11.5g %11.5g\n", name, s.samples, s.max, s.mean, s.rms, s.p50,
              s.p95, s.p99);
  if (voxel) {
    validate::DistanceStats v = validate::inVoxels(s, *voxel);
    std::printf("  %-17s %9s  %11.4g %11.4g %11.4g %11.4g %11.4g %11.4g\n", "  (voxels)", "", v.max, v.mean, v.rms, v.p50,
                v.p95, v.p99);
  }
  if (s.saturated)
    std::printf("  %-17s %zu samples beyond the level set's band (their values are lower bounds)\n", "", s.saturated);
}

void printTopology(const char* label, const CheckInput& in, const validate::TopologyReport& t) {
  std::printf("topology %s (%s): %zu triangles, %zu vertices; %s, %s, %s", label, in.path.c_str(), t.triangles, t.vertices,
              t.closed ? "closed" : "open", t.manifold ? "2-manifold" : "non-manifold",
              t.oriented ? "consistently oriented" : "inconsistently oriented");
  if (t.outwardOriented) std::printf(" (%s)", *t.outwardOriented ? "outward" : "inward");
  std::printf("\n  components %zu, boundary edges %zu", t.components, t.boundaryEdges);
  if (t.polygonMesh && t.boundaryEdges) std::printf(" in %zu loops", t.boundaryLoops);
  std::printf(", Euler characteristic %lld", t.euler);
  if (t.genus) std::printf(", genus %lld", *t.genus);
  if (t.nonManifoldEdges || t.nonManifoldVertices)
    std::printf(", non-manifold edges %zu, vertices %zu", t.nonManifoldEdges, t.nonManifoldVertices);
  if (t.degenerateTriangles) std::printf(", degenerate triangles %zu", t.degenerateTriangles);
  std::printf("\n  self-intersecting triangle pairs %zu%s, volume %.6g, area %.6g\n", t.selfIntersections,
              t.selfIntersectionsCapped ? "+" : "", t.volume, t.area);
}

}  // namespace

int runCheck(const CheckArgs& args) {
  CheckOptions o;
  o.samples = args.samples;
  o.seed = args.seed;
  o.voxelSize = args.voxelSize;
  o.resolution = args.resolution;
  o.selfIntersections = args.selfIntersections;
  o.threads = args.threads;
  // Parse the lengths before any work, so that bad options fail fast.
  if (!args.maxError.empty()) o.maxError = parseLength(args.maxError, "--max-error");
  if (!args.band.empty()) {
    o.band = parseLength(args.band, "--band");
    if (!(o.band->value > 0.0)) throw Error(ErrorKind::InvalidInput, "--band " + args.band + ": expected a positive length");
  }
  CheckReport r = check(args.a, args.b, o);
  const std::optional<double>& voxel = r.voxelSize;
  const std::string& voxelSource = r.voxelSource;
  const std::optional<validate::Comparison>& cmp = r.comparison;
  const std::optional<validate::TopologyReport>& topoA = r.topologyA;
  const std::optional<validate::TopologyReport>& topoB = r.topologyB;
  const std::optional<double>& limit = r.limitWS;
  const bool passed = r.passed;
  if (args.json) {
    std::cout << toJson(r, args.maxError) << "\n";
  } else {
    auto describe = [&](const char* label, const CheckInput& in) {
      std::printf("%s: %s (%s", label, in.path.c_str(), in.kindName());
      if (in.kind == CheckInput::Kind::Scene)
        std::printf(", %s", in.exact ? "exact SDF" : "distance bound: |f| underestimates distances");
      if (in.kind == CheckInput::Kind::LevelSet) std::printf(", voxel %.6g", in.voxelSize);
      if (in.kind == CheckInput::Kind::Mesh) std::printf(", %zu triangles", in.triangles);
      std::printf(")\n");
    };
    describe("A", r.a);
    if (r.b) describe("B", *r.b);
    if (voxel) std::printf("voxel size %.6g (from %s)\n", *voxel, voxelSource.empty() ? "level set" : voxelSource.c_str());
    if (cmp) {
      std::printf("distances (world units)  samples          max        mean         rms         p50         p95         p99\n");
      printStatsRow("A -> B", cmp->aToB, voxel);
      printStatsRow("B -> A", cmp->bToA, voxel);
      std::printf("Hausdorff distance %s (%s%s)\n", fmtLen(cmp->hausdorffWS, voxel).c_str(),
                  cmp->hausdorffMethod == "sampled" ? "larger sampled maximum" : "CGAL bounded error",
                  cmp->hausdorffErrorBoundWS ? (", +-" + fmtLen(*cmp->hausdorffErrorBoundWS, std::nullopt)).c_str() : "");
      if (cmp->band) {
        const validate::BandStats& s = *cmp->band;
        std::printf("signed, in the band |f| < %s: |difference| max %s, mean %.5g, bias %.3g; sign mismatches %zu of %zu "
                    "(%zu farther than the Hausdorff distance)\n",
                    fmtLen(s.bandWS, voxel).c_str(), fmtLen(s.absDifference.max, voxel).c_str(), s.absDifference.mean,
                    s.meanDifference, s.signMismatches, s.absDifference.samples, s.signMismatchesFar);
      } else if (!cmp->bandUnavailable.empty()) {
        std::printf("signed comparison: not available (%s)\n", cmp->bandUnavailable.c_str());
      }
    }
    if (topoA) printTopology("A", r.a, *topoA);
    if (topoB) printTopology("B", *r.b, *topoB);
    if (limit)
      std::printf("max error %s: %s\n", fmtLen(*limit, voxel).c_str(), passed ? "passed" : "FAILED");
  }
  if (!passed) {
    std::cerr << "sdfkit: check failed: Hausdorff distance " << fmtLen(cmp->hausdorffWS, voxel) << " exceeds --max-error "
              << args.maxError << "\n";
    return 1;
  }
  return 0;
}

}  // namespace sdfkit::app
