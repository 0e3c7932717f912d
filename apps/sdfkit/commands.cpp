// mesh, sample and info: flags -> library options -> library call -> printed report.
#include "commands.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <array>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/process.h"
#include "output_path.h"
#include "progress_bar.h"
#include "pipeline/pipeline.h"
#include "pipeline/preview.h"

namespace sdfkit::app {

std::string withCommas(uint64_t v) {
  std::string s = std::to_string(v);
  for (int i = int(s.size()) - 3; i > 0; i -= 3) s.insert(size_t(i), ",");
  return s;
}

std::string jsonEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (static_cast<unsigned char>(c) < 0x20) continue;
    out += c;
  }
  return out;
}

void printWarnings(const std::vector<std::string>& warnings) {
  if (!warningsEnabled()) return;  // -q
  for (const std::string& w : warnings) std::cerr << "sdfkit: warning: " << cliText(w) << "\n";
}

std::string cliText(const std::string& text) {
  // Library texts name options in snake_case ("voxel_size"); the command line spells them as
  // flags ("--voxel-size"). Names with an underscore are replaced wherever they stand as a word.
  static const char* const kOptions[] = {"voxel_size", "half_width", "max_triangles", "max_error",
                                         "max_steps",  "heatmap_max", "tile_size",     "max_memory",
                                         "vertex_colors"};
  std::string out = text;
  for (const char* name : kOptions) {
    const std::string n = name;
    for (size_t pos = out.find(n); pos != std::string::npos; pos = out.find(n, pos)) {
      auto word = [&](size_t i) { return i < out.size() && (std::isalnum((unsigned char)out[i]) || out[i] == '_'); };
      // A JSON path ("/sdf/voxel_size") or a quoted member name ("voxel_size", nlohmann's
      // "key 'voxel_size' not found") is a file's spelling, not an option: kept as written.
      const bool member = pos > 0 && (out[pos - 1] == '/' || out[pos - 1] == '"' || out[pos - 1] == '\'');
      if ((pos > 0 && word(pos - 1)) || word(pos + n.size()) || member) { pos += n.size(); continue; }
      std::string flag = "--" + n;
      for (char& c : flag) if (c == '_') c = '-';
      out.replace(pos, n.size(), flag);
      pos += flag.size();
    }
  }
  return out;
}

std::string cliMessage(const Error& e) {
  std::string msg = e.what();
  const std::string& opt = e.option();
  if (!opt.empty() && msg.compare(0, opt.size(), opt) == 0) {
    // "width/height: ..." -> "--width/--height: ..."
    std::string flags;
    size_t start = 0;
    while (start <= opt.size()) {
      size_t slash = opt.find('/', start);
      std::string part = opt.substr(start, slash == std::string::npos ? std::string::npos : slash - start);
      for (char& c : part) if (c == '_') c = '-';
      if (part == "repair") part = "no-repair";  // the only spelling of repair = false on the command line
      flags += (flags.empty() ? "--" : "/--") + part;
      if (slash == std::string::npos) break;
      start = slash + 1;
    }
    msg = flags + msg.substr(opt.size());
  }
  return cliText(msg);
}

Length parseLengthText(const std::string& text, const std::string& option) {
  std::string num = text;
  bool voxels = false;
  if (num.size() > 3 && num.compare(num.size() - 3, 3, "vox") == 0) {
    num = num.substr(0, num.size() - 3);
    voxels = true;
  }
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(num, &used);
  } catch (...) {
    used = 0;
  }
  if (used != num.size() || num.empty() || !(v >= 0.0) || !std::isfinite(v))
    throw Error(ErrorKind::InvalidInput, option + ": expected a length such as 0.01 (world units) or 0.5vox (voxels), got '" + text + "'");
  return Length{v, voxels};
}

uint64_t parseSizeText(const std::string& text, const std::string& option) {
  std::string num = text;
  double unit = 1.0;
  if (!num.empty() && (num.back() == 'B' || num.back() == 'b') && num.size() > 1 &&
      std::isalpha(static_cast<unsigned char>(num[num.size() - 2])))
    num.pop_back();  // "4GB" as "4G"
  if (!num.empty()) {
    switch (std::toupper(static_cast<unsigned char>(num.back()))) {
      case 'K': unit = 1024.0; break;
      case 'M': unit = 1024.0 * 1024; break;
      case 'G': unit = 1024.0 * 1024 * 1024; break;
      case 'T': unit = 1024.0 * 1024 * 1024 * 1024; break;
      default: break;
    }
    if (unit > 1.0) num.pop_back();
  }
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(num, &used);
  } catch (...) {
    used = 0;
  }
  if (num.empty() || used != num.size() || !(v > 0.0) || !std::isfinite(v * unit) || v * unit >= 1.8e19)
    throw Error(ErrorKind::InvalidInput, option + ": expected a memory size such as 4G, 512M or 1.5G, got '" + text + "'");
  return uint64_t(v * unit);
}

namespace {

MeshOptions meshOptionsOf(const MeshArgs& a) {
  MeshOptions o;
  o.method = parseMeshMethod(a.method);
  o.voxelSize = a.res.voxelSize;
  o.resolution = a.res.resolution;
  o.halfWidth = a.res.halfWidth;
  o.adaptivity = a.adaptivity;
  o.clean = a.clean;
  o.weld = a.weld;
  if (!a.decimate.empty()) o.decimate = parseLengthText(a.decimate, "--decimate");
  o.maxTriangles = a.maxTriangles.value_or(0);
  if (!a.maxMemory.empty()) o.maxMemory = parseSizeText(a.maxMemory, "--max-memory");
  o.topology = a.topology;
  o.selfIntersections = a.selfIntersections;
  o.threads = a.threads;
  o.vertexColors = a.vertexColors;
  o.repair = a.repair;
  return o;
}

std::array<int, 3> parseTileCounts(const std::string& text) {
  std::array<int, 3> n{};
  std::stringstream in(text);
  std::string item;
  size_t k = 0;
  while (std::getline(in, item, ',')) {
    size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (k >= 3 || used == 0 || used != item.size())
      throw Error(ErrorKind::InvalidInput, "--tiles: expected three tile counts NX,NY,NZ such as 2,2,2, got '" + text + "'");
    n[k++] = v;
  }
  if (k != 3) throw Error(ErrorKind::InvalidInput, "--tiles: expected three tile counts NX,NY,NZ such as 2,2,2, got '" + text + "'");
  return n;
}

void printTiled(const MeshArgs& a, const TiledReport& r) {
  if (a.json) {
    std::cout << toJson(r) << "\n";
    return;
  }
  std::printf("wrote %s: %zu tiles (%d x %d x %d), %s triangles, %s vertices, %.3f s, peak %.0f MB\n", r.output.c_str(),
              r.parts.size(), r.counts[0], r.counts[1], r.counts[2], withCommas(r.triangles).c_str(),
              withCommas(r.vertices).c_str(), r.totalSeconds, r.peakRssMb);
  if (r.resumedTiles) std::printf("kept %zu parts of an earlier run (--resume)\n", r.resumedTiles);
  std::string dir = r.output;
  while (dir.size() > 1 && dir.back() == '/') dir.pop_back();
  if (r.folder) std::printf(r.indexWritten ? "index: %s/index.gltf, manifest: %s/manifest.json\n"
                                           : "parts only (no index yet: run the other tiles, then `sdfkit merge %s`)\n",
                            dir.c_str(), dir.c_str());
  if (r.topology)
    std::printf("topology: closed=%s manifold=%s oriented=%s components=%d\n", r.topology->closed() ? "yes" : "no",
                r.topology->manifold() ? "yes" : "no", r.topology->oriented() ? "yes" : "no", int(r.topology->components));
  if (r.selfIntersections) std::printf("self-intersecting triangle pairs: %zu\n", *r.selfIntersections);
}

}  // namespace

void tiledOptions(const MeshArgs& a, MeshOptions& o, TileOptions& t, SaveOptions& save) {
  o = meshOptionsOf(a);
  if (!a.tiles.empty()) t.tiles = parseTileCounts(a.tiles);
  t.tileSize = a.tileSize;
  t.marginVoxels = a.margin;
  save.binary = !a.asciiOutput;
  save.quantize = a.quantize;
  save.compress = a.compress;
  save.preview = a.preview;
  validateMeshOptions(o, MeshInput::Scene);
  validateTileOptions(t, o);
}

int runMesh(const MeshArgs& a) {
  if (a.tile && !a.tiled()) throw Error(ErrorKind::InvalidInput, "--tile: needs --tiles or --tile-size (the plan it is a tile of)");
  if (a.asciiOutput && !hasExtension(a.output, ".ply") && !hasExtension(a.output, ".stl"))
    throw Error(ErrorKind::InvalidInput, "--ascii: applies to .ply and .stl outputs only, not to " + a.output);
  if (a.maxTriangles && *a.maxTriangles == 0)
    throw Error(ErrorKind::InvalidInput, "--max-triangles: expected a positive number of triangles, got 0 (omit it for no limit)");
  refuseOutputOverInput({a.output}, {a.input});
  if (a.tiled()) {
    if (underMpi()) return runMeshMpi(a);
    MeshOptions o;
    TileOptions t;
    TiledRunOptions run;
    tiledOptions(a, o, t, run.save);
    if (a.tile) run.only = {*a.tile};
    run.resume = a.resume;
    if (a.resume && !isPartsFolder(a.output))
      throw Error(ErrorKind::InvalidInput, "--resume: keeps the parts of a folder output; " + a.output + " is a mesh file");
    TiledReport r = meshTiled(a.input, a.output, o, t, run);
    printWarnings(r.warnings);
    printTiled(a, r);
    return 0;
  }
  MeshOptions o = meshOptionsOf(a);
  SaveOptions save;
  save.binary = !a.asciiOutput;
  save.quantize = a.quantize;
  save.compress = a.compress;
  save.preview = a.preview;
  if (!a.preview.empty()) refuseOutputOverInput({a.preview}, {a.input});
  ConvertReport r = convert(a.input, a.output, o, save);
  printWarnings(r.mesh.warnings);
  if (a.json) {
    std::cout << toJson(r) << "\n";
    return 0;
  }
  const MeshReport& m = r.mesh;
  std::printf("wrote %s: %s triangles, %s vertices, %s active voxels (voxel %.6g), %.3f s (sample %.3f, mesh %.3f, write %.3f), peak %.0f MB\n",
              a.output.c_str(), withCommas(m.triangles).c_str(), withCommas(m.vertices).c_str(),
              withCommas(m.activeVoxels).c_str(), m.voxelSize, r.totalSeconds, m.sampleSeconds, m.meshSeconds,
              r.writeSeconds, r.peakRssMb);
  if (m.topology) {
    const mesh::Topology& t = *m.topology;
    std::printf("topology: closed=%s manifold=%s oriented=%s components=%d euler=%lld volume=%.6g area=%.6g\n",
                t.closed() ? "yes" : "no", t.manifold() ? "yes" : "no", t.oriented() ? "yes" : "no", int(t.components),
                t.euler, t.signedVolume, t.area);
  }
  if (m.selfIntersections) std::printf("self-intersecting triangle pairs: %zu\n", *m.selfIntersections);
  return 0;
}

int runMerge(const MergeArgs& a) {
  if (a.asciiOutput && !hasExtension(a.output, ".ply") && !hasExtension(a.output, ".stl"))
    throw Error(ErrorKind::InvalidInput, "--ascii: applies to .ply and .stl outputs only");
  SaveOptions save;
  save.binary = !a.asciiOutput;
  TiledReport r = mergeParts(a.folder, a.output, save);
  if (a.json) {
    std::cout << toJson(r) << "\n";
    return 0;
  }
  std::printf("merged %zu parts of %s: %s triangles%s%s; wrote %s/index.gltf and %s/manifest.json, %.3f s\n", r.parts.size(),
              a.folder.c_str(), withCommas(r.triangles).c_str(), a.output.empty() ? "" : " into ", a.output.c_str(),
              a.folder.c_str(), a.folder.c_str(), r.totalSeconds);
  return 0;
}

int runSample(const SampleArgs& a) {
  Stopwatch total;
  refuseOutputOverInput({a.output}, {a.input});
  ThreadLimit limit(a.threads);
  if (!isLevelSetPath(a.output))
    throw Error(ErrorKind::InvalidInput, a.output + ": expected an output path ending in .vdb");
  if (isLevelSetPath(a.input))
    throw Error(ErrorKind::InvalidInput, a.input + ": this is a level set; sample reads a scene (.json) or a mesh");
  SampleOptions o;
  o.meshSign = parseMeshSign(a.sign);
  o.voxelSize = a.res.voxelSize;
  o.resolution = a.res.resolution;
  o.halfWidth = a.res.halfWidthOr(3.0);
  o.dense = a.dense;
  if (!a.maxMemory.empty()) o.maxMemory = parseSizeText(a.maxMemory, "--max-memory");
  validateSampleOptions(o);  // every option before any work
  checkWritableTarget(a.output);
  Sampled s = isMeshPath(a.input) ? sampleMeshFile(a.input, o) : sample(loadScene(a.input), o);
  printWarnings(s.report.warnings);
  Stopwatch clock;
  saveLevelSet(s.levelSet, a.output, a.input);
  const double tWrite = clock.seconds();
  if (a.json) {
    std::cout << toJson(s.report, s.levelSet, a.output, tWrite, total.seconds()) << "\n";
    return 0;
  }
  const grid::SampleStats& st = s.report.stats;
  if (!s.report.meshSign.empty()) {
    std::printf("wrote %s: %s active voxels in %s leaves (voxel %.6g), sign by %s, %.3f s, peak %.0f MB\n", a.output.c_str(),
                withCommas(st.activeVoxels).c_str(), withCommas(st.leafNodes).c_str(), s.report.voxelSize,
                s.report.meshSign == "pseudonormal" ? "pseudonormals (watertight mesh)" : "winding number",
                total.seconds(), peakRssMb());
    return 0;
  }
  std::printf("wrote %s: %s active voxels in %s leaves (voxel %.6g), %s SDF evaluations (%.2f%% of dense), %.3f s, peak %.0f MB\n",
              a.output.c_str(), withCommas(st.activeVoxels).c_str(), withCommas(st.leafNodes).c_str(), s.report.voxelSize,
              withCommas(st.sdfEvaluations).c_str(),
              100.0 * double(st.sdfEvaluations) / double(std::max<uint64_t>(1, st.denseVoxels)), total.seconds(),
              peakRssMb());
  return 0;
}

int runView(const ViewArgs& a) {
  refuseOutputOverInput({a.output}, {a.input});
  if (!isMeshPath(a.input))
    throw Error(ErrorKind::InvalidInput, a.input + ": expected a mesh file (.glb .gltf .obj .ply .stl .off)");
  ViewReport v = viewMesh(a.input, a.output);
  if (a.json) {
    std::printf("{\"output\":\"%s\",\"triangles\":%zu,\"vertices\":%zu,\"model_bytes\":%zu,\"html_bytes\":%zu}\n",
                jsonEscape(v.output).c_str(), v.triangles, v.vertices, v.modelBytes, v.htmlBytes);
    return 0;
  }
  std::printf("wrote %s: %s triangles, %s vertices (model %s bytes, page %s bytes); open it in a browser\n",
              v.output.c_str(), withCommas(v.triangles).c_str(), withCommas(v.vertices).c_str(),
              withCommas(v.modelBytes).c_str(), withCommas(v.htmlBytes).c_str());
  return 0;
}

int runInfo(const InfoArgs& a) {
  Scene scene = loadScene(a.input);
  printWarnings(scene.warnings);
  SceneInfo info = describe(scene);
  if (a.json) {
    std::cout << toJson(info) << "\n";
    return 0;
  }
  std::printf("%s: %zu nodes, %zu instructions, Lipschitz bound %g (%s)\n", a.input.c_str(), info.nodes,
              info.instructions, info.lipschitz, info.exact ? "exact distance" : "distance bound");
  if (info.boundsWS) {
    const Aabb& b = *info.boundsWS;
    std::printf("bounds: [%g, %g, %g] .. [%g, %g, %g]%s\n", b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z,
                info.boundsFromScene ? " (from the scene file)" : " (from the nodes)");
  } else if (info.empty) {
    std::printf("bounds: none\n");
  } else {
    std::printf("bounds: unbounded (add \"bounds\" to the scene to mesh it)\n");
  }
  if (info.empty) std::printf("empty: the nodes' bounds do not overlap (the SDF has no interior anywhere)\n");
  std::printf("materials:");
  for (const Material& m : info.materials) std::printf(" %s", m.name.c_str());
  std::printf("\n");
  for (const std::string& f : info.files) std::printf("file node %s\n", f.c_str());
  return 0;
}

}  // namespace sdfkit::app
