#include "progress_bar.h"
#include "eval_command.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "eval/program.h"
#include "output_path.h"
#include "pipeline/pipeline.h"

namespace sdfkit::app {
namespace {

/// Parses "x y z" or "x,y,z" (spaces/tabs around commas allowed). Blank lines and lines starting
/// with '#' are skipped (returns false).
bool parsePoint(const std::string& line, const std::string& where, Vec3& out) {
  std::string s = line;
  if (!s.empty() && s.back() == '\r') s.pop_back();
  size_t first = s.find_first_not_of(" \t");
  if (first == std::string::npos || s[first] == '#') return false;
  for (char& c : s)
    if (c == ',') c = ' ';
  std::istringstream in(s);
  double v[3];
  for (int i = 0; i < 3; ++i) {
    std::string tok;
    if (!(in >> tok)) throw Error(ErrorKind::InvalidInput, where + ": expected 3 numbers \"x y z\" or \"x,y,z\", got \"" + line + "\"");
    char* end = nullptr;
    v[i] = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0' || !std::isfinite(v[i]))
      throw Error(ErrorKind::InvalidInput, where + ": expected a finite number, got \"" + tok + "\"");
  }
  std::string extra;
  if (in >> extra) throw Error(ErrorKind::InvalidInput, where + ": expected 3 numbers, got more: \"" + line + "\"");
  out = Vec3(v[0], v[1], v[2]);
  return true;
}

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

std::string jsonString(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    o += c;
  }
  return o + "\"";
}

}  // namespace

int runEval(const EvalArgs& a, std::istream& stdinStream, std::ostream& out) {
  if (a.format != "csv" && a.format != "json") throw Error(ErrorKind::InvalidInput, "--format: expected csv or json, got " + a.format);
  if (a.points.empty() == (a.random == 0))
    throw Error(ErrorKind::InvalidInput, "eval: give either --points FILE|- or --random N");
  if ((a.nearSurface > 0.0 || !a.output.empty()) && a.random == 0)
    throw Error(ErrorKind::InvalidInput, "eval: --near-surface and --output need --random N");
  if (!a.output.empty()) {
    if (!hasExtension(a.output, ".csv") && !hasExtension(a.output, ".npy"))
      throw Error(ErrorKind::InvalidInput, a.output + ": expected an output path ending in .csv or .npy");
    refuseOutputOverInput({a.output}, {a.input});
    checkWritableTarget(a.output);
  }
  sdf::Scene scene = loadScene(a.input);
  if (warningsEnabled())
    for (const std::string& w : scene.warnings) std::cerr << "sdfkit: warning: " << w << "\n";
  eval::Program program = eval::compile(scene);

  std::vector<Vec3> pts;
  if (a.random > 0) {
    TrainingSetOptions to;
    to.points = a.random;
    to.seed = a.seed;
    to.nearSurface = a.nearSurface;
    to.nearFraction = a.nearFraction;
    TrainingSet ts = trainingSet(scene, to);
    if (!a.output.empty()) {
      saveTrainingSet(ts, a.output);
      out << "wrote " << a.output << ": " << ts.pointsWS.size() << " points (" << ts.uniformPoints << " uniform in the box, "
          << ts.pointsWS.size() - ts.uniformPoints << " near the surface), x y z distance gx gy gz\n";
      return 0;
    }
    pts = std::move(ts.pointsWS);
  } else {
    std::ifstream file;
    std::istream* in = &stdinStream;
    std::string name = "<stdin>";
    if (a.points != "-") {
      file.open(a.points, std::ios::binary);
      if (!file) throw Error(ErrorKind::Io, a.points + ": cannot open points file");
      in = &file;
      name = a.points;
    }
    std::string line;
    for (size_t lineNo = 1; std::getline(*in, line); ++lineNo) {
      Vec3 p;
      if (parsePoint(line, name + ": line " + std::to_string(lineNo), p)) pts.push_back(p);
    }
  }

  std::vector<double> d(pts.size());
  std::vector<Vec3> g(pts.size());
  std::vector<int32_t> m(pts.size());
  auto ws = program.workspace();
  if (!pts.empty()) {
    if (a.gradient) program.analyticGradients(pts.data(), pts.size(), d.data(), g.data(), ws);
    std::vector<double> xs(pts.size()), ys(pts.size()), zs(pts.size());
    for (size_t i = 0; i < pts.size(); ++i) { xs[i] = pts[i].x; ys[i] = pts[i].y; zs[i] = pts[i].z; }
    program.eval(xs.data(), ys.data(), zs.data(), pts.size(), d.data(), ws, a.material ? m.data() : nullptr);
  }
  const auto& mats = program.materials();
  auto matName = [&](int32_t i) { return size_t(i) < mats.size() ? mats[size_t(i)].name : std::string("default"); };

  if (a.format == "csv") {
    out << "x,y,z,distance" << (a.gradient ? ",gx,gy,gz" : "") << (a.material ? ",material" : "") << "\n";
    for (size_t i = 0; i < pts.size(); ++i) {
      out << num(pts[i].x) << ',' << num(pts[i].y) << ',' << num(pts[i].z) << ',' << num(d[i]);
      if (a.gradient) out << ',' << num(g[i].x) << ',' << num(g[i].y) << ',' << num(g[i].z);
      if (a.material) out << ',' << matName(m[i]);
      out << "\n";
    }
  } else {
    for (size_t i = 0; i < pts.size(); ++i) {
      out << "{\"point\": [" << num(pts[i].x) << ", " << num(pts[i].y) << ", " << num(pts[i].z) << "], \"distance\": " << num(d[i]);
      if (a.gradient) out << ", \"gradient\": [" << num(g[i].x) << ", " << num(g[i].y) << ", " << num(g[i].z) << "]";
      if (a.material) out << ", \"material\": " << jsonString(matName(m[i]));
      out << "}\n";
    }
  }
  out.flush();
  return 0;
}

}  // namespace sdfkit::app
