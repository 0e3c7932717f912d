// Reports as JSON: the schema the command line prints with --json (docs/pipeline.md).
#include <nlohmann/json.hpp>

#include "core/process.h"
#include "pipeline/pipeline.h"

namespace sdfkit {

using Json = nlohmann::ordered_json;

namespace {

Json boxJson(const Aabb& b) {
  return Json{{"min", {b.min.x, b.min.y, b.min.z}}, {"max", {b.max.x, b.max.y, b.max.z}}};
}

Json meshDetailJson(const MeshReport& r, Json& thin) {
  if (r.vdb) return Json{{"extract", r.vdb->extractSeconds}, {"attributes", r.vdb->attributeSeconds}, {"sort", r.vdb->sortSeconds}};
  if (!r.contour) return nullptr;
  const mesh::ContourStats& cs = *r.contour;
  Json d{{"cells", cs.cells},   {"crossings", cs.crossings},           {"loops", cs.loops},
         {"ambiguous_faces", cs.ambiguousFaces}, {"split_loops", cs.splitLoops}, {"unresolved_edges", cs.unresolvedEdges},
         {"intersecting_pairs_repaired", cs.intersectingPairs}, {"repaired_vertices", cs.repairedVertices},
         {"flipped_edges", cs.flippedEdges}, {"collapsed_edges", cs.collapsedEdges}, {"unrepaired_pairs", cs.remainingIntersections}, {"uncertified_triangles", cs.uncertifiedTriangles}};
  Json phases = Json::object();
  for (const auto& [name, sec] : cs.phaseSeconds) phases[name] = sec;
  d["seconds"] = phases;
  thin = Json{{"possible", cs.thinPossible}, {"detected", cs.thinDetected}};
  if (cs.thinBoxWS)
    thin["box"] = Json{{"min", {cs.thinBoxWS->min.x, cs.thinBoxWS->min.y, cs.thinBoxWS->min.z}},
                       {"max", {cs.thinBoxWS->max.x, cs.thinBoxWS->max.y, cs.thinBoxWS->max.z}}};
  return d;
}

Json postJson(const MeshReport& r) {
  Json post = Json::object();
  if (r.clean) {
    post["welded_vertices"] = r.clean->weldedVertices;
    post["degenerate_removed"] = r.clean->degenerateRemoved;
  }
  if (r.decimation) {
    post["decimated_from"] = r.decimation->trianglesBefore;
    post["decimate_seconds"] = r.decimation->seconds;
    post["max_error"] = r.decimateMaxError;
  }
  return post;
}

Json topologyJson(const mesh::Topology& t) {
  return Json{{"closed", t.closed()},
         {"manifold", t.manifold()},
         {"oriented", t.oriented()},
         {"boundary_edges", t.boundaryEdges},
         {"non_manifold_edges", t.nonManifoldEdges},
         {"non_manifold_vertices", t.nonManifoldVertices},
         {"components", t.components},
         {"euler", t.euler},
         {"volume", t.signedVolume},
         {"area", t.area}};
}

/// A mesh report; with `c`, the whole conversion's (output, format, write and total seconds).
Json meshReportJson(const MeshReport& r, const ConvertReport* c) {
  Json thin = nullptr;
  Json detail = meshDetailJson(r, thin);
  Json report = Json::object();
  if (c) {
    report["output"] = c->output;
    report["format"] = io::formatName(c->format);
  }
  report.update(Json{{"method", methodName(r.method)},
              {"triangles", r.triangles},
              {"vertices", r.vertices},
              {"active_voxels", r.activeVoxels},
              {"leaf_nodes", r.leafNodes},
              {"sdf_evaluations", r.sdfEvaluations},
              {"voxel_size", r.voxelSize},
              {"materials", r.materials},
              {"bounds", r.boundsWS ? boxJson(*r.boundsWS) : Json(nullptr)},
              {"mesh_detail", detail},
              {"thin_features", thin},
              {"post", postJson(r)}});
  if (r.topology) report["topology"] = topologyJson(*r.topology);
  if (r.selfIntersections) report["self_intersections"] = *r.selfIntersections;
  Json seconds{{"sample", r.sampleSeconds}, {"mesh", r.meshSeconds}};
  if (c) seconds.update(Json{{"write", c->writeSeconds}, {"total", c->totalSeconds}});
  report["seconds"] = seconds;
  report["triangles_per_s"] = r.meshSeconds > 0 ? double(r.triangles) / r.meshSeconds : 0.0;  // of the mesh stage
  report["peak_rss_mb"] = c ? c->peakRssMb : peakRssMb();
  report["warnings"] = r.warnings;
  return report;
}

}  // namespace

std::string toJson(const ConvertReport& c) { return meshReportJson(c.mesh, &c).dump(2); }
std::string toJson(const MeshReport& r) { return meshReportJson(r, nullptr).dump(2); }

std::string toJson(const SampleReport& r, const grid::LevelSet& levelSet, const std::string& output,
                   double writeSeconds, double totalSeconds) {
  const grid::SampleStats& s = r.stats;
  Json report{{"output", output},
              {"active_voxels", s.activeVoxels},
              {"leaf_nodes", s.leafNodes},
              {"leaves_evaluated", s.leavesEvaluated},
              {"inside_tiles", s.insideTiles},
              {"sdf_evaluations", s.sdfEvaluations},
              {"dense_voxels", s.denseVoxels},
              {"mean_instructions_per_leaf", s.meanInstructionsPerLeaf},
              {"instructions", r.instructions},
              {"voxel_size", r.voxelSize},
              {"background", levelSet.background()},
              {"bounds", boxJson(r.boundsWS)},
              {"grid_memory_mb", double(levelSet.memoryBytes()) / (1024.0 * 1024.0)},
              {"seconds", Json{{"sample", s.seconds}, {"write", writeSeconds}, {"total", totalSeconds}}},
              {"peak_rss_mb", peakRssMb()},
              {"warnings", r.warnings}};
  if (!r.meshSign.empty()) report["sign"] = r.meshSign;
  return report.dump(2);
}

std::string toJson(const SceneInfo& info) {
  Json mats = Json::array();
  for (const Material& m : info.materials)
    mats.push_back(Json{{"name", m.name},
                        {"base_color", {m.baseColor.x, m.baseColor.y, m.baseColor.z}},
                        {"metallic", m.metallic},
                        {"roughness", m.roughness}});
  Json report{{"nodes", info.nodes},
              {"bounds", info.boundsWS ? boxJson(*info.boundsWS) : Json(nullptr)},
              {"node_bounds", info.nodeBoundsWS ? boxJson(*info.nodeBoundsWS) : Json(nullptr)},
              {"empty", info.empty},
              {"lipschitz", info.lipschitz},
              {"exact", info.exact},
              {"instructions", info.instructions},
              {"registers", Json{{"point", info.pointRegisters}, {"value", info.valueRegisters}}},
              {"materials", mats}};
  report["files"] = info.files;
  report["warnings"] = info.warnings;
  return report.dump(2);
}

}  // namespace sdfkit
