#pragma once
// Collision queries as one library call (query/query.h does the work): query files (CSV) in,
// results as CSV or JSON text out. docs/queries.md lists the columns of every file.
//
// Input files: one query per line, numbers separated by commas (spaces and tabs around them
// are allowed); blank lines and lines starting with '#' are skipped; the first other line may
// be a header (it starts with a letter). A bad line throws Error(InvalidInput) naming the file
// and the line number.
#include <string>
#include <vector>

#include "pipeline/pipeline.h"
#include "query/query.h"

namespace sdfkit {

enum class QueryKind { Closest, Raycast, Sweep, ShapeCast };
/// "closest", "raycast", "sweep", "shape-cast"; throws Error about option "kind" otherwise.
QueryKind parseQueryKind(const std::string& name);
const char* queryKindName(QueryKind kind);

/// Columns x,y,z.
std::vector<Vec3> readQueryPoints(const std::string& path);
/// Columns ox,oy,oz,dx,dy,dz[,max_distance] (direction of any nonzero length).
std::vector<query::QueryRay> readQueryRays(const std::string& path);
/// Columns radius,fx,fy,fz,tx,ty,tz (from, to: the sphere's centre at times 0 and 1).
std::vector<query::SphereSweep> readQuerySweeps(const std::string& path);
/// Columns x0,y0,z0,x1,y1,z1[,ax,ay,az,degrees] (the moving shape's translation at times 0 and 1;
/// its rotation about its origin at time 1, none at time 0).
std::vector<query::ShapeCastPath> readQueryPaths(const std::string& path);

struct QuerySettings {
  QueryKind kind = QueryKind::Closest;
  std::vector<Vec3> points;                  ///< closest
  std::vector<query::QueryRay> rays;         ///< raycast
  std::vector<query::SphereSweep> sweeps;    ///< sweep
  std::vector<query::ShapeCastPath> paths;   ///< shape-cast
  std::string other;                         ///< shape-cast: the moving shape's scene file (.json)
  query::ClosestOptions closest;
  query::MarchOptions march;                 ///< raycast, sweep
  query::ShapeCastOptions cast;
  bool json = false;  ///< JSON (one document: {"kind", "count", "results": [...]}) instead of CSV
  int threads = 0;    ///< "threads": 0 = all cores
};

struct QueryOutput {
  std::string text;  ///< CSV (header + one line per query, in input order) or JSON
  size_t queries = 0, hits = 0, misses = 0, unknown = 0;  ///< closest: hits = certified
  double seconds = 0.0;
};

/// Runs the queries of `settings` against a scene. Same input, same text, for any thread count.
QueryOutput runQueries(const Scene& scene, const QuerySettings& settings);

// The formatters behind runQueries (CSV: header line + one line per query; numbers %.17g).
std::string closestCsv(const std::vector<Vec3>& points, const std::vector<query::ClosestResult>& r,
                       const std::vector<Material>& materials, bool json);
std::string raycastCsv(const std::vector<query::QueryRay>& rays, const std::vector<query::RayHit>& r,
                       const std::vector<Material>& materials, bool json);
std::string sweepCsv(const std::vector<query::SphereSweep>& s, const std::vector<query::SweepHit>& r,
                     const std::vector<Material>& materials, bool json);
std::string shapeCastCsv(const std::vector<query::ShapeCastPath>& p, const std::vector<query::ShapeCastHit>& r,
                         const std::vector<Material>& materials, bool json);

}  // namespace sdfkit
