#include "query_command.h"

#include <cmath>
#include <cstdlib>
#include <iostream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "pipeline/query_job.h"

namespace sdfkit::app {
namespace {

Vec3 parseVec(const std::string& text, const std::string& flag) {
  double v[3];
  size_t pos = 0;
  for (int i = 0; i < 3; ++i) {
    size_t comma = text.find(',', pos);
    if ((i < 2) != (comma != std::string::npos))
      throw Error(ErrorKind::InvalidInput, flag + ": expected \"x,y,z\", got \"" + text + "\"");
    std::string tok = text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    char* end = nullptr;
    v[i] = std::strtod(tok.c_str(), &end);
    if (tok.empty() || *end != '\0' || !std::isfinite(v[i]))
      throw Error(ErrorKind::InvalidInput, flag + ": expected \"x,y,z\" (finite numbers), got \"" + text + "\"");
    pos = comma + 1;
  }
  return Vec3(v[0], v[1], v[2]);
}

void refuse(bool bad, const std::string& message) {
  if (bad) throw Error(ErrorKind::InvalidInput, "query: " + message);
}

}  // namespace

int runQuery(const QueryArgs& a) {
  QuerySettings s;
  s.kind = parseQueryKind(a.kind);
  s.json = a.json;
  s.threads = a.threads;
  if (a.tolerance) {
    refuse(!(*a.tolerance > 0), "--tolerance: expected a number > 0");
    s.closest.tolerance = s.march.tolerance = s.cast.tolerance = *a.tolerance;
  }
  if (a.maxSteps) {
    refuse(*a.maxSteps < 1, "--max-steps: expected a number >= 1");
    s.march.maxSteps = *a.maxSteps;
  }
  if (a.timeTolerance) {
    refuse(!(*a.timeTolerance > 0), "--time-tolerance: expected a number > 0");
    s.cast.timeTolerance = *a.timeTolerance;
  }
  if (a.maxCells) s.cast.maxCells = *a.maxCells;
  s.march.localBounds = a.localBounds;
  refuse(!a.other.empty() && s.kind != QueryKind::ShapeCast, "a second scene is only read by shape-cast");
  refuse(!a.rotation.empty() && s.kind != QueryKind::ShapeCast, "--rotation is only read by shape-cast");
  // An input another query kind reads is a mistake, not something to ignore silently.
  refuse(!a.points.empty() && s.kind != QueryKind::Closest, "--points is only read by closest (raycast reads --rays)");
  refuse(!a.rays.empty() && s.kind != QueryKind::Raycast, "--rays is only read by raycast (closest reads --points)");
  refuse((!a.sweeps.empty() || a.sphere) && s.kind != QueryKind::Sweep, "--sweeps and --sphere are only read by sweep");
  refuse(!a.paths.empty() && s.kind != QueryKind::ShapeCast, "--paths is only read by shape-cast");
  refuse((!a.from.empty() || !a.to.empty()) && s.kind != QueryKind::Sweep && s.kind != QueryKind::ShapeCast,
         "--from and --to are only read by sweep and shape-cast");
  switch (s.kind) {
    case QueryKind::Closest:
      refuse(a.points.empty(), "closest needs --points FILE (columns x,y,z)");
      s.points = readQueryPoints(a.points);
      break;
    case QueryKind::Raycast:
      refuse(a.rays.empty(), "raycast needs --rays FILE (columns ox,oy,oz,dx,dy,dz[,max_distance])");
      s.rays = readQueryRays(a.rays);
      break;
    case QueryKind::Sweep:
      if (!a.sweeps.empty()) {
        refuse(a.sphere || !a.from.empty() || !a.to.empty(), "give either --sweeps FILE or --sphere R --from P --to Q");
        s.sweeps = readQuerySweeps(a.sweeps);
      } else {
        refuse(!a.sphere || a.from.empty() || a.to.empty(), "sweep needs --sphere R --from x,y,z --to x,y,z (or --sweeps FILE)");
        refuse(!(*a.sphere >= 0) || !std::isfinite(*a.sphere), "--sphere: expected a radius >= 0");
        s.sweeps.push_back(query::SphereSweep{*a.sphere, parseVec(a.from, "--from"), parseVec(a.to, "--to")});
      }
      break;
    case QueryKind::ShapeCast:
      refuse(a.other.empty(), "shape-cast needs the moving shape's scene: sdfkit query SCENE shape-cast OTHER.json");
      s.other = a.other;
      if (!a.paths.empty()) {
        refuse(!a.from.empty() || !a.to.empty() || !a.rotation.empty(), "give either --paths FILE or --from T0 --to T1 [--rotation]");
        s.paths = readQueryPaths(a.paths);
      } else {
        refuse(a.from.empty() || a.to.empty(), "shape-cast needs --from x,y,z --to x,y,z (or --paths FILE)");
        query::ShapeCastPath p{parseVec(a.from, "--from"), parseVec(a.to, "--to")};
        if (!a.rotation.empty()) {
          const size_t last = a.rotation.rfind(',');
          refuse(last == std::string::npos, "--rotation: expected \"ax,ay,az,degrees\", got \"" + a.rotation + "\"");
          p.axis = parseVec(a.rotation.substr(0, last), "--rotation");
          char* end = nullptr;
          const std::string deg = a.rotation.substr(last + 1);
          p.degrees = std::strtod(deg.c_str(), &end);
          refuse(deg.empty() || *end != '\0' || !std::isfinite(p.degrees), "--rotation: expected \"ax,ay,az,degrees\", got \"" + a.rotation + "\"");
          refuse(p.degrees != 0 && !(glm::length(p.axis) > 0), "--rotation: the axis must be nonzero");
        }
        s.paths.push_back(p);
      }
      break;
  }
  if (!a.output.empty()) checkWritableTarget(a.output);
  const Scene scene = loadScene(a.input);
  QueryOutput out = runQueries(scene, s);
  if (a.output.empty()) {
    std::cout << out.text;
    std::cout.flush();
  } else {
    writeBytesAtomically(a.output, out.text);
  }
  if (a.stats)
    std::cerr << "sdfkit query " << queryKindName(s.kind) << ": " << out.queries << " queries, " << out.hits
              << (s.kind == QueryKind::Closest ? " certified" : " hits") << ", " << out.misses << " misses, " << out.unknown
              << " unknown, " << out.seconds << " s\n";
  return 0;
}

}  // namespace sdfkit::app
