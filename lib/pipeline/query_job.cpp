// Query files in, query results out (pipeline/query_job.h).
#include "pipeline/query_job.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>

#include "core/error.h"
#include "core/process.h"

namespace sdfkit {

namespace {

/// Reads the numeric rows of a query file: each row has between minColumns and maxColumns
/// finite numbers. Throws Error naming the file and the line of the first bad row.
std::vector<std::vector<double>> readRows(const std::string& path, size_t minColumns, size_t maxColumns,
                                          const std::string& columns) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorKind::Io, path + ": cannot open the query file");
  std::vector<std::vector<double>> rows;
  std::string line;
  bool first = true;
  const std::string expected = "expected " +
                               (minColumns == maxColumns ? std::to_string(minColumns)
                                                         : std::to_string(minColumns) + " or " + std::to_string(maxColumns)) +
                               " numbers " + columns;
  for (size_t lineNo = 1; std::getline(in, line); ++lineNo) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t start = line.find_first_not_of(" \t");
    if (start == std::string::npos || line[start] == '#') continue;
    const std::string where = path + ": line " + std::to_string(lineNo) + ": ";
    if (first && std::isalpha(static_cast<unsigned char>(line[start]))) {  // a header
      first = false;
      continue;
    }
    first = false;
    std::vector<double> row;
    size_t pos = 0;
    while (true) {
      size_t comma = line.find(',', pos);
      std::string tok = line.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
      const size_t a = tok.find_first_not_of(" \t"), b = tok.find_last_not_of(" \t");
      tok = a == std::string::npos ? std::string() : tok.substr(a, b - a + 1);
      char* end = nullptr;
      const double v = tok.empty() ? 0.0 : std::strtod(tok.c_str(), &end);
      if (tok.empty() || *end != '\0' || !std::isfinite(v))
        throw Error(ErrorKind::InvalidInput, where + expected + ", got \"" + tok + "\" in column " + std::to_string(row.size() + 1));
      row.push_back(v);
      if (comma == std::string::npos) break;
      pos = comma + 1;
    }
    if (row.size() < minColumns || row.size() > maxColumns)
      throw Error(ErrorKind::InvalidInput, where + expected + ", got " + std::to_string(row.size()));
    rows.push_back(std::move(row));
  }
  if (in.bad()) throw Error(ErrorKind::Io, path + ": read error");
  return rows;
}

std::string num(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}
std::string jnum(double v) { return std::isfinite(v) ? num(v) : std::string("null"); }
std::string vec(const Vec3& v, char sep = ',') { return num(v.x) + sep + num(v.y) + sep + num(v.z); }
std::string jvec(const Vec3& v) { return "[" + jnum(v.x) + ", " + jnum(v.y) + ", " + jnum(v.z) + "]"; }
std::string jstr(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      o += buf;
      continue;
    }
    o += c;
  }
  return o + "\"";
}
std::string matName(const std::vector<Material>& m, int32_t i) {
  return i >= 0 && size_t(i) < m.size() ? m[size_t(i)].name : std::string("default");
}
/// CSV cells must not hold commas or quotes unquoted.
std::string csvStr(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string o = "\"";
  for (char c : s) o += c == '"' ? std::string("\"\"") : std::string(1, c);
  return o + "\"";
}
const char* b(bool v) { return v ? "true" : "false"; }

std::string wrapJson(const char* kind, size_t count, const std::string& items) {
  return std::string("{\"kind\": \"") + kind + "\", \"count\": " + std::to_string(count) + ", \"results\": [\n" + items +
         "]}\n";
}

}  // namespace

QueryKind parseQueryKind(const std::string& name) {
  if (name == "closest") return QueryKind::Closest;
  if (name == "raycast") return QueryKind::Raycast;
  if (name == "sweep") return QueryKind::Sweep;
  if (name == "shape-cast") return QueryKind::ShapeCast;
  throwOptionError("kind", "unknown query '" + name + "'; expected one of closest, raycast, sweep, shape-cast");
}

const char* queryKindName(QueryKind kind) {
  switch (kind) {
    case QueryKind::Closest: return "closest";
    case QueryKind::Raycast: return "raycast";
    case QueryKind::Sweep: return "sweep";
    case QueryKind::ShapeCast: return "shape-cast";
  }
  return "?";
}

std::vector<Vec3> readQueryPoints(const std::string& path) {
  std::vector<Vec3> out;
  for (const auto& r : readRows(path, 3, 3, "x,y,z")) out.emplace_back(r[0], r[1], r[2]);
  return out;
}

std::vector<query::QueryRay> readQueryRays(const std::string& path) {
  std::vector<query::QueryRay> out;
  size_t index = 0;
  for (const auto& r : readRows(path, 6, 7, "ox,oy,oz,dx,dy,dz[,max_distance]")) {
    ++index;
    query::QueryRay ray;
    ray.origin = Vec3(r[0], r[1], r[2]);
    ray.direction = Vec3(r[3], r[4], r[5]);
    if (r.size() == 7) ray.maxDistance = r[6];
    if (!(glm::length(ray.direction) > 0) || !std::isfinite(glm::length(ray.direction)))
      throw Error(ErrorKind::InvalidInput, path + ": ray " + std::to_string(index) + ": the direction must be nonzero");
    if (!(ray.maxDistance >= 0))
      throw Error(ErrorKind::InvalidInput, path + ": ray " + std::to_string(index) + ": max_distance must be >= 0");
    out.push_back(ray);
  }
  return out;
}

std::vector<query::SphereSweep> readQuerySweeps(const std::string& path) {
  std::vector<query::SphereSweep> out;
  size_t index = 0;
  for (const auto& r : readRows(path, 7, 7, "radius,fx,fy,fz,tx,ty,tz")) {
    ++index;
    if (!(r[0] >= 0))
      throw Error(ErrorKind::InvalidInput, path + ": sweep " + std::to_string(index) + ": the radius must be >= 0");
    out.push_back(query::SphereSweep{r[0], Vec3(r[1], r[2], r[3]), Vec3(r[4], r[5], r[6])});
  }
  return out;
}

std::vector<query::ShapeCastPath> readQueryPaths(const std::string& path) {
  std::vector<query::ShapeCastPath> out;
  size_t index = 0;
  for (const auto& r : readRows(path, 6, 10, "x0,y0,z0,x1,y1,z1[,ax,ay,az,degrees]")) {
    ++index;
    if (r.size() != 6 && r.size() != 10)
      throw Error(ErrorKind::InvalidInput, path + ": path " + std::to_string(index) + ": expected 6 or 10 numbers, got " +
                                               std::to_string(r.size()));
    query::ShapeCastPath p{Vec3(r[0], r[1], r[2]), Vec3(r[3], r[4], r[5])};
    if (r.size() == 10) {
      p.axis = Vec3(r[6], r[7], r[8]);
      p.degrees = r[9];
      if (p.degrees != 0 && !(glm::length(p.axis) > 0))
        throw Error(ErrorKind::InvalidInput, path + ": path " + std::to_string(index) + ": the rotation axis must be nonzero");
    }
    out.push_back(p);
  }
  return out;
}

std::string closestCsv(const std::vector<Vec3>& points, const std::vector<query::ClosestResult>& r,
                       const std::vector<Material>& materials, bool json) {
  std::string out;
  if (!json) out = "x,y,z,distance,cx,cy,cz,nx,ny,nz,lower_bound,certified,material\n";
  for (size_t i = 0; i < r.size(); ++i) {
    const auto& q = r[i];
    if (json) {
      out += "{\"point\": " + jvec(points[i]) + ", \"found\": " + b(q.found) + ", \"distance\": " + jnum(q.distance) +
             ", \"closest\": " + jvec(q.point) + ", \"normal\": " + jvec(q.normal) + ", \"lower_bound\": " +
             jnum(q.lowerBound) + ", \"certified\": " + b(q.certified) + ", \"searched\": " + b(q.searched) +
             ", \"material\": " + jstr(matName(materials, q.material)) + "}" + (i + 1 < r.size() ? ",\n" : "\n");
    } else {
      out += vec(points[i]) + ',' + num(q.distance) + ',' + vec(q.point) + ',' + vec(q.normal) + ',' + num(q.lowerBound) + ',' +
             (q.certified ? "1" : "0") + ',' + csvStr(matName(materials, q.material)) + '\n';
    }
  }
  return json ? wrapJson("closest", r.size(), out) : out;
}

std::string raycastCsv(const std::vector<query::QueryRay>& rays, const std::vector<query::RayHit>& r,
                       const std::vector<Material>& materials, bool json) {
  std::string out;
  if (!json) out = "status,distance,px,py,pz,nx,ny,nz,material,steps\n";
  for (size_t i = 0; i < r.size(); ++i) {
    const auto& h = r[i];
    const bool hit = h.status == query::Status::Hit;
    if (json) {
      out += std::string("{\"status\": \"") + query::statusName(h.status) + "\"";
      if (h.status != query::Status::Miss) out += ", \"distance\": " + jnum(h.distance);
      if (hit)
        out += ", \"point\": " + jvec(h.point) + ", \"normal\": " + jvec(h.normal) + ", \"material\": " +
               jstr(matName(materials, h.material)) + ", \"inside\": " + b(h.inside);
      out += ", \"steps\": " + std::to_string(h.steps) + "}" + (i + 1 < r.size() ? ",\n" : "\n");
    } else if (hit) {
      out += std::string("hit,") + num(h.distance) + ',' + vec(h.point) + ',' + vec(h.normal) + ',' +
             csvStr(matName(materials, h.material)) + ',' + std::to_string(h.steps) + '\n';
    } else {
      out += std::string(query::statusName(h.status)) + ',' + (h.status == query::Status::Unknown ? num(h.distance) : "") +
             ",,,,,,,," + std::to_string(h.steps) + '\n';
    }
  }
  (void)rays;
  return json ? wrapJson("raycast", r.size(), out) : out;
}

std::string sweepCsv(const std::vector<query::SphereSweep>& s, const std::vector<query::SweepHit>& r,
                     const std::vector<Material>& materials, bool json) {
  std::string out;
  if (!json) out = "status,time,cx,cy,cz,px,py,pz,nx,ny,nz,material,steps\n";
  for (size_t i = 0; i < r.size(); ++i) {
    const auto& h = r[i];
    const bool hit = h.status == query::Status::Hit;
    if (json) {
      out += std::string("{\"status\": \"") + query::statusName(h.status) + "\"";
      if (h.status != query::Status::Miss) out += ", \"time\": " + jnum(h.time) + ", \"centre\": " + jvec(h.centre);
      if (hit)
        out += ", \"contact\": " + jvec(h.contact) + ", \"normal\": " + jvec(h.normal) + ", \"material\": " +
               jstr(matName(materials, h.material)) + ", \"initially_overlapping\": " + b(h.initiallyOverlapping);
      out += ", \"steps\": " + std::to_string(h.steps) + "}" + (i + 1 < r.size() ? ",\n" : "\n");
    } else if (hit) {
      out += std::string("hit,") + num(h.time) + ',' + vec(h.centre) + ',' + vec(h.contact) + ',' + vec(h.normal) + ',' +
             csvStr(matName(materials, h.material)) + ',' + std::to_string(h.steps) + '\n';
    } else if (h.status == query::Status::Unknown) {
      out += "unknown," + num(h.time) + ',' + vec(h.centre) + ",,,,,,,," + std::to_string(h.steps) + '\n';
    } else {
      out += "miss,,,,,,,,,,,," + std::to_string(h.steps) + '\n';
    }
  }
  (void)s;
  return json ? wrapJson("sweep", r.size(), out) : out;
}

std::string shapeCastCsv(const std::vector<query::ShapeCastPath>& p, const std::vector<query::ShapeCastHit>& r,
                         const std::vector<Material>& materials, bool json) {
  std::string out;
  if (!json) out = "status,time,time_upper,px,py,pz,nx,ny,nz,material,cells\n";
  for (size_t i = 0; i < r.size(); ++i) {
    const auto& h = r[i];
    const bool hit = h.status == query::Status::Hit;
    if (json) {
      out += std::string("{\"status\": \"") + query::statusName(h.status) + "\"";
      if (h.status != query::Status::Miss) out += ", \"time\": " + jnum(h.time);
      if (hit)
        out += ", \"time_upper\": " + jnum(h.timeUpper) + ", \"contact\": " + jvec(h.contact) + ", \"normal\": " +
               jvec(h.normal) + ", \"material\": " + jstr(matName(materials, h.material));
      out += ", \"cells\": " + std::to_string(h.cells) + "}" + (i + 1 < r.size() ? ",\n" : "\n");
    } else if (hit) {
      out += std::string("hit,") + num(h.time) + ',' + num(h.timeUpper) + ',' + vec(h.contact) + ',' + vec(h.normal) + ',' +
             csvStr(matName(materials, h.material)) + ',' + std::to_string(h.cells) + '\n';
    } else if (h.status == query::Status::Unknown) {
      out += "unknown," + num(h.time) + ",,,,,,,,," + std::to_string(h.cells) + '\n';
    } else {
      out += "miss,,,,,,,,,," + std::to_string(h.cells) + '\n';
    }
  }
  (void)p;
  return json ? wrapJson("shape-cast", r.size(), out) : out;
}

QueryOutput runQueries(const Scene& scene, const QuerySettings& s) {
  ThreadLimit limit(s.threads);
  const Stopwatch clock;
  const eval::Program program = eval::compile(scene);
  QueryOutput out;
  auto count = [&](query::Status st) {
    ++out.queries;
    if (st == query::Status::Hit) ++out.hits;
    else if (st == query::Status::Miss) ++out.misses;
    else ++out.unknown;
  };
  switch (s.kind) {
    case QueryKind::Closest: {
      const auto r = query::closestPoints(program, s.points, s.closest);
      for (const auto& q : r) {
        ++out.queries;
        if (q.certified) ++out.hits;
      }
      out.text = closestCsv(s.points, r, program.materials(), s.json);
      break;
    }
    case QueryKind::Raycast: {
      const auto r = query::raycast(program, s.rays, s.march);
      for (const auto& h : r) count(h.status);
      out.text = raycastCsv(s.rays, r, program.materials(), s.json);
      break;
    }
    case QueryKind::Sweep: {
      const auto r = query::sweepSpheres(program, s.sweeps, s.march);
      for (const auto& h : r) count(h.status);
      out.text = sweepCsv(s.sweeps, r, program.materials(), s.json);
      break;
    }
    case QueryKind::ShapeCast: {
      if (s.other.empty()) throwOptionError("other", "shape-cast needs the moving shape's scene file");
      const Scene other = loadScene(s.other);
      eval::Program moving;
      try {
        moving = eval::compile(other);
      } catch (const Error& e) {
        throw e.inFile(s.other);
      }
      std::vector<query::ShapeCastHit> r;
      try {
        r = query::shapeCast(program, moving, s.paths, s.cast);
      } catch (const Error& e) {
        if (e.option().empty()) throw Error(e.kind(), s.other + ": " + e.what());
        throw;
      }
      for (const auto& h : r) count(h.status);
      out.text = shapeCastCsv(s.paths, r, program.materials(), s.json);
      break;
    }
  }
  out.seconds = clock.seconds();
  return out;
}

}  // namespace sdfkit
