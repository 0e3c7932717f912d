// sdfkit: the command line. CLI parsing only; the work is in commands.cpp over lib/.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <cstdlib>
#include <iostream>

#include "check_command.h"
#include "cli_docs.h"
#include "commands.h"
#include "progress_bar.h"
#include "render_command.h"
#include "eval_command.h"
#include "query_command.h"
#include "core/error.h"

namespace {

const char* const kExitCodes =
    "Exit codes: 0 ok, 1 check failed (check --max-error), 2 bad input (file, option; nothing written), "
    "3 refused for resources (the job's estimated memory exceeds --max-memory), 4 internal error.";

/// The end of a command's --help: the exit codes, then examples, last (run from the source
/// folder; they write into the current folder; tests/cli/delivery_cli_test.cpp runs every one).
void setExamples(CLI::App* cmd, std::initializer_list<const char*> examples) {
  std::string text = std::string(kExitCodes) + "\n\nExamples (from the sdfkit source folder):\n";
  for (const char* e : examples) text += std::string("  ") + e + "\n";
  cmd->footer(text);
}

void addResolution(CLI::App* cmd, sdfkit::app::ResolutionArgs& r) {
  auto* vs = cmd->add_option("--voxel-size", r.voxelSize, "Voxel edge length in world units");
  auto* rs = cmd->add_option("--resolution", r.resolution,
                             "Voxels along the longest axis of the bounds (default 256)");
  vs->excludes(rs);
  cmd->add_option("--half-width", r.halfWidth, "Narrow-band half width in voxels (default 3; mesh --method dc/mc: 1, all the meshers read)");
}

CLI::App* addMeshCommand(CLI::App& app, sdfkit::app::MeshArgs& meshArgs) {
  auto* mesh = app.add_subcommand("mesh", "Sample a scene (or read a .vdb level set) and write a mesh");
  mesh->add_option("input", meshArgs.input, "Scene file (.json) or level set (.vdb)")->required();
  mesh->add_option("-o,--output", meshArgs.output, "Output mesh: .glb .gltf .obj .ply .stl .off")->required();
  addResolution(mesh, meshArgs.res);
  mesh->add_option("--method", meshArgs.method,
                   "Mesher: dc (dual contouring, sharp features; default), mc (marching cubes), vdb (OpenVDB volumeToMesh)")
      ->check(CLI::IsMember({"vdb", "mc", "dc"}));
  mesh->add_option("--adaptivity", meshArgs.adaptivity, "volumeToMesh adaptivity in [0, 1] (default 0)");
  mesh->add_option("--threads", meshArgs.threads, "Worker threads (default 0: all cores)");
  mesh->add_flag("--json", meshArgs.json, "Print one JSON report on stdout");
  mesh->add_flag("--topology", meshArgs.topology,
                 "Report closedness, manifoldness, volume, area and self-intersecting triangle pairs");
  mesh->add_flag("!--no-repair", meshArgs.repair,
                 "dc/mc: skip the verified self-intersection repair (about halves the mesh stage; the mesh may then self-intersect)");
  mesh->add_flag("--self-intersections", meshArgs.selfIntersections,
                 "Count self-intersecting triangle pairs of the result (CGAL; in --json as self_intersections)");
  mesh->add_flag("--ascii", meshArgs.asciiOutput, "Write .ply and .stl as text");
  mesh->add_flag("--quantize", meshArgs.quantize,
                 ".glb/.gltf: KHR_mesh_quantization (int16 positions with a restoring node transform, int8 normals)");
  mesh->add_flag("--compress", meshArgs.compress,
                 ".glb/.gltf: EXT_meshopt_compression (meshoptimizer codecs; required extension, no fallback data)");
  mesh->add_flag("--vertex-colors", meshArgs.vertexColors,
                 ".glb/.gltf, scenes: COLOR_0 = the materials' base colour blended at each vertex");
  mesh->add_option("--preview", meshArgs.preview,
                   "Also write a self-contained browser preview of the mesh and its report (.html; see `sdfkit view`)");
  mesh->add_option("--decimate", meshArgs.decimate,
                   "Decimate with OpenMesh (quadric + Hausdorff + normal-flip guard) so that no removed vertex "
                   "lies farther than ERR from the result: world units, or voxels as 0.5vox");
  mesh->add_option("--max-triangles", meshArgs.maxTriangles, "Decimate down to at most N triangles");
  mesh->add_flag("!--no-clean", meshArgs.clean, "Keep zero-area triangles (by default they are collapsed away)");
  mesh->add_flag("--weld", meshArgs.weld, "Merge vertices with identical positions before cleaning");
  mesh->add_option("--tiles", meshArgs.tiles,
                   "Mesh in NX,NY,NZ tiles on the voxel lattice (docs/scale-out.md); -o a mesh file: merged and welded, "
                   "or a folder: one part per tile, index.gltf and manifest.json");
  mesh->add_option("--tile-size", meshArgs.tileSize, "Tiles of N cells per side (instead of --tiles)");
  mesh->add_option("--tile", meshArgs.tile, "Run only tile I of the plan into the folder -o (job arrays; then sdfkit merge)");
  mesh->add_option("--margin", meshArgs.margin, "Voxels a tile samples beyond its cells (default 16)");
  mesh->add_flag("--resume", meshArgs.resume, "Keep the parts of the same plan already in the folder -o (checksums verified); make the others");
  mesh->add_option("--max-memory", meshArgs.maxMemory,
                   "Refuse (exit 3) a job whose estimated peak memory exceeds SIZE, e.g. 4G or 512M (default: 75% of physical memory)");
  setExamples(mesh, {"sdfkit mesh data/scenes/csg.json -o csg.glb",
                     "sdfkit mesh data/scenes/csg.json -o csg-tiles/ --tiles 2,2,2 --resolution 128",
                     "sdfkit mesh data/scenes/showcase.json -o showcase.stl --resolution 128 --ascii",
                     "sdfkit mesh data/meshes/bracket.off -o bracket.ply --resolution 96 --json",
                     "sdfkit mesh data/scenes/showcase.json -o showcase-web.glb --quantize --compress --vertex-colors",
                     "sdfkit mesh data/scenes/materials.json -o materials.glb --resolution 96 --preview materials.html",
                     "sdfkit sample data/scenes/blob.json -o blob.vdb && sdfkit mesh blob.vdb -o blob.obj --method mc"});
  return mesh;
}

CLI::App* addSampleCommand(CLI::App& app, sdfkit::app::SampleArgs& sampleArgs) {
  auto* sample = app.add_subcommand("sample", "Sample a scene or a mesh into a sparse OpenVDB level set (.vdb)");
  sample->add_option("input", sampleArgs.input, "Scene file (.json) or mesh (.off .obj .ply .stl .glb .gltf)")->required();
  sample->add_option("--sign", sampleArgs.sign,
                     "Mesh inputs: auto (default: pseudonormals if watertight, else winding number), pseudonormal, winding")
      ->check(CLI::IsMember({"auto", "pseudonormal", "winding"}));
  sample->add_option("-o,--output", sampleArgs.output, "Output level set (.vdb)")->required();
  addResolution(sample, sampleArgs.res);
  sample->add_option("--threads", sampleArgs.threads, "Worker threads (default 0: all cores)");
  sample->add_flag("--json", sampleArgs.json, "Print one JSON report on stdout");
  sample->add_flag("--dense", sampleArgs.dense, "Evaluate every voxel of the bounds (baseline for comparisons)");
  sample->add_option("--max-memory", sampleArgs.maxMemory,
                     "Refuse (exit 3) a job whose estimated peak memory exceeds SIZE, e.g. 4G or 512M (default: 75% of physical memory)");
  setExamples(sample, {"sdfkit sample data/scenes/csg.json -o csg.vdb --resolution 128",
                       "sdfkit sample data/meshes/pebble.off -o pebble.vdb --resolution 48 --sign winding --json",
                       "sdfkit sample data/scenes/gyroid.json -o gyroid.vdb --voxel-size 0.05 --half-width 2"});
  return sample;
}

CLI::App* addInfoCommand(CLI::App& app, sdfkit::app::InfoArgs& infoArgs) {
  auto* info = app.add_subcommand("info", "Describe a scene: nodes, bounds, Lipschitz bound, materials");
  info->add_option("input", infoArgs.input, "Scene file (.json)")->required();
  info->add_flag("--json", infoArgs.json, "Print one JSON object on stdout");
  setExamples(info, {"sdfkit info data/scenes/showcase.json", "sdfkit info data/scenes/csg.json --json"});
  return info;
}

CLI::App* addViewCommand(CLI::App& app, sdfkit::app::ViewArgs& viewArgs) {
  auto* view = app.add_subcommand("view", "Write a self-contained HTML preview of a mesh (three.js inlined; no network needed)");
  view->add_option("input", viewArgs.input, "Mesh (.glb .gltf .obj .ply .stl .off)")->required();
  view->add_option("-o,--output", viewArgs.output, "Output page (.html)")->required();
  view->add_flag("--json", viewArgs.json, "Print one JSON report on stdout");
  setExamples(view, {"sdfkit mesh data/scenes/csg.json -o csg.glb --resolution 128 && sdfkit view csg.glb -o csg.html",
                     "sdfkit view data/meshes/bracket.off -o bracket.html --json"});
  return view;
}

CLI::App* addRenderCommand(CLI::App& app, sdfkit::app::RenderArgs& renderArgs) {
  auto* render = app.add_subcommand("render", "Ray-march a scene (or ray-trace a .vdb level set) into a PNG image");
  render->add_option("input", renderArgs.input, "Scene file (.json) or level set (.vdb)")->required();
  render->add_option("-o,--output", renderArgs.output, "Output image (.png)")->required();
  render->add_option("--width", renderArgs.width, "Image width in pixels (default 640)");
  render->add_option("--height", renderArgs.height, "Image height in pixels (default 360)");
  render->add_option("--camera", renderArgs.camera,
                     "eye=x,y,z:target=x,y,z:up=x,y,z:fov=deg (any subset; default: the scene's camera, else framed)");
  render->add_option("--tracer", renderArgs.tracer, "sphere | enhanced | segment | vdb (default sphere; vdb for .vdb)");
  render->add_option("--max-steps", renderArgs.maxSteps, "Marching steps before a ray counts as a miss (default 256)");
  render->add_option("--epsilon", renderArgs.epsilon, "Hit threshold in pixel widths at the hit distance (default 0.25)");
  render->add_option("--omega", renderArgs.omega, "Enhanced tracer: starting cap of its per-ray adaptive over-relaxation, in [1, 2) (default 1.6)");
  render->add_flag("--cones,!--no-cones", renderArgs.cones,
                   "Cone pre-pass: start each tile's rays where cones over them proved the way clear (default: on for the enhanced tracer only)");
  render->add_option("--samples", renderArgs.samples, "Supersampling: N x N rays per pixel (default 1)");
  render->add_flag("--shadows", renderArgs.shadows, "Soft shadows from the key light");
  render->add_flag("--ao", renderArgs.ao, "Ambient occlusion");
  render->add_flag("--transparent", renderArgs.transparent, "RGBA output, alpha 0 where the ray missed (no floor)");
  render->add_flag("--no-floor", renderArgs.noFloor, "Do not draw the shadow-catching floor under the model");
  render->add_flag("--no-prune", renderArgs.noPrune, "Evaluate the whole program everywhere (baseline for region pruning)");
  render->add_option("--heatmap", renderArgs.heatmap, "Also write the per-pixel step count as a colour-mapped PNG");
  render->add_option("--heatmap-max", renderArgs.heatmapMax, "Top of the heatmap scale in steps (default: the maximum)");
  render->add_option("--frames", renderArgs.frames,
                     "Render N frames along a camera path (--orbit or --path); -o is then a pattern with %d, e.g. frames/%04d.png");
  auto* orbit = render->add_option("--orbit", renderArgs.orbit,
                                   "Camera path: orbit about the bounds' centre (vertical axis), DEG degrees per frame");
  auto* path = render->add_option("--path", renderArgs.path,
                                  "Camera path: JSON list of cameras {eye, target, up, fov}, linearly interpolated over the frames");
  orbit->excludes(path);
  render->add_flag("--reuse,!--no-reuse", renderArgs.reuse,
                   "Sequences: start rays at the previous frame's reprojected depth where certified (default on)");
  render->add_flag("--compare", renderArgs.compare,
                   "Sequences: also render every frame without reuse and report the differences (--json)");
  addResolution(render, renderArgs.res);
  render->add_option("--threads", renderArgs.threads, "Worker threads (default 0: all cores)");
  render->add_flag("--json", renderArgs.json, "Print one JSON report on stdout");
  setExamples(render, {"sdfkit render data/scenes/csg.json -o csg.png --shadows --ao",
                       "sdfkit render data/scenes/showcase.json -o showcase.png --tracer enhanced --width 320 --height 180",
                       "sdfkit render data/scenes/blob.json -o orbit-%03d.png --frames 4 --orbit 90",
                       "sdfkit sample data/scenes/csg.json -o csg.vdb && sdfkit render csg.vdb -o csg-vdb.png"});
  return render;
}

CLI::App* addCheckCommand(CLI::App& app, sdfkit::app::CheckArgs& checkArgs) {
  auto* check = app.add_subcommand("check", "Measure scenes, level sets and meshes against each other (Hausdorff, topology)");
  check->add_option("a", checkArgs.a, "Scene (.json), level set (.vdb) or mesh (.glb .gltf .obj .ply .stl .off)")->required();
  check->add_option("b", checkArgs.b, "Second input of the same kinds (omit for the topology of mesh A only)");
  check->add_option("--samples", checkArgs.samples, "Points per measured direction and in the band (default 100000)");
  check->add_option("--seed", checkArgs.seed, "Seed of the sampling (default 1)");
  check->add_option("--band", checkArgs.band, "Half width of the signed-comparison band: world units or e.g. 3vox (default 3 voxels, or 1% of the bounding diagonal without a voxel size)");
  check->add_option("--max-error", checkArgs.maxError, "Exit 1 when the Hausdorff estimate exceeds this: world units or e.g. 0.5vox");
  auto* cvs = check->add_option("--voxel-size", checkArgs.voxelSize, "Voxel size for figures in voxels");
  auto* cres = check->add_option("--resolution", checkArgs.resolution, "Voxel size as `mesh --resolution N` derives it from the scene");
  cvs->excludes(cres);
  check->add_flag("!--no-self-intersections", checkArgs.selfIntersections, "Skip the self-intersection test");
  check->add_option("--threads", checkArgs.threads, "Worker threads (default 0: all cores)");
  check->add_flag("--json", checkArgs.json, "Print one JSON report on stdout (schema: docs/validation.md)");
  setExamples(check, {"sdfkit mesh data/scenes/blob.json -o blob.glb --resolution 128",
                      "sdfkit check data/scenes/blob.json blob.glb --resolution 128 --max-error 0.5vox",
                      "sdfkit check blob.glb --json"});
  return check;
}

CLI::App* addEvalCommand(CLI::App& app, sdfkit::app::EvalArgs& evalArgs) {
  auto* evalCmd = app.add_subcommand("eval", "Print the distance (and gradient, material) at points, one line per point");
  evalCmd->add_option("input", evalArgs.input, "Scene file (.json) or mesh (.off .obj .ply .stl .glb .gltf)")->required();
  auto* evPts = evalCmd->add_option("--points", evalArgs.points, "File of \"x y z\" or \"x,y,z\" lines, - for stdin");
  auto* evRnd = evalCmd->add_option("--random", evalArgs.random, "N random points in the scene's bounds");
  evPts->excludes(evRnd);
  evalCmd->add_option("--seed", evalArgs.seed, "Seed of --random (default 1)");
  evalCmd->add_flag("--gradient", evalArgs.gradient, "Add the analytic gradient gx, gy, gz");
  evalCmd->add_flag("--material", evalArgs.material, "Add the dominant material's name");
  evalCmd->add_option("--format", evalArgs.format, "csv (default) or json (one object per line)")
      ->check(CLI::IsMember({"csv", "json"}));
  evalCmd->add_option("--near-surface", evalArgs.nearSurface,
                      "With --random: put a share of the points near the surface, offset by N(0, SIGMA^2) per axis")
      ->check(CLI::NonNegativeNumber);
  evalCmd->add_option("--near-fraction", evalArgs.nearFraction, "Share of --random points near the surface (default 0.5)")
      ->check(CLI::Range(0.0, 1.0));
  evalCmd->add_option("-o,--output", evalArgs.output,
                      "With --random: write the training set x,y,z,distance,gx,gy,gz to FILE (.csv or .npy) instead of stdout");
  setExamples(evalCmd, {"sdfkit eval data/scenes/csg.json --random 5 --gradient --material",
                        "sdfkit eval data/scenes/csg.json --random 100000 --near-surface 0.02 -o train.npy",
                        "echo '0 0 0' | sdfkit eval data/scenes/showcase.json --points - --format json"});
  return evalCmd;
}

CLI::App* addQueryCommand(CLI::App& app, sdfkit::app::QueryArgs& q) {
  auto* cmd = app.add_subcommand("query", "Collision queries: closest points, ray casts, sphere sweeps, shape casts (docs/queries.md)");
  cmd->add_option("input", q.input, "Scene file (.json)")->required();
  cmd->add_option("kind", q.kind, "closest | raycast | sweep | shape-cast")
      ->required()->check(CLI::IsMember({"closest", "raycast", "sweep", "shape-cast"}));
  cmd->add_option("other", q.other, "shape-cast: the moving shape's scene file (.json)");
  cmd->add_option("--points", q.points, "closest: CSV file, columns x,y,z");
  cmd->add_option("--rays", q.rays, "raycast: CSV file, columns ox,oy,oz,dx,dy,dz[,max_distance]");
  cmd->add_option("--sweeps", q.sweeps, "sweep: CSV file, columns radius,fx,fy,fz,tx,ty,tz");
  cmd->add_option("--paths", q.paths, "shape-cast: CSV file, columns x0,y0,z0,x1,y1,z1[,ax,ay,az,degrees]");
  cmd->add_option("--sphere", q.sphere, "sweep: radius of the moving sphere");
  cmd->add_option("--from", q.from, "sweep: centre at time 0; shape-cast: translation at time 0 (x,y,z)");
  cmd->add_option("--to", q.to, "sweep: centre at time 1; shape-cast: translation at time 1 (x,y,z)");
  cmd->add_option("--rotation", q.rotation, "shape-cast: ax,ay,az,degrees: the moving shape's rotation about its origin at time 1 (none at time 0)");
  cmd->add_option("-o,--output", q.output, "Write the results to this file (atomically) instead of stdout");
  cmd->add_flag("--json", q.json, "JSON instead of CSV");
  cmd->add_option("--threads", q.threads, "Worker threads (default 0: all cores)");
  cmd->add_option("--tolerance", q.tolerance, "Contact / on-surface tolerance in world units (default 1e-10)");
  cmd->add_option("--max-steps", q.maxSteps, "raycast, sweep: steps before a query is reported unknown (default 100000)");
  cmd->add_option("--time-tolerance", q.timeTolerance, "shape-cast: gap between the proven and the found contact time (default 1e-5; cost grows as its inverse)");
  cmd->add_option("--max-cells", q.maxCells, "shape-cast: cells of the moving shape examined at most (default 2000000)");
  cmd->add_flag("--local-bounds", q.localBounds, "raycast, sweep: segment tracing with local Lipschitz bounds (fewer steps on grazing rays)");
  cmd->add_flag("--stats", q.stats, "Print a summary (counts, seconds) on stderr");
  setExamples(cmd, {"sdfkit query data/scenes/csg.json sweep --sphere 0.1 --from -3,0.6,0.6 --to 3,0.6,0.6",
                    "sdfkit query data/scenes/csg.json shape-cast data/scenes/blob.json --from -3,0.6,0.6 --to 3,0.6,0.6 --json"});
  return cmd;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sdfkit: signed distance functions to sparse level sets, meshes and images"};
  // "sdfkit X.Y.Z", then one "LIBRARY VERSION" line per library it is built with.
  app.set_version_flag("--version", [] {
    std::string text = std::string("sdfkit ") + SDFKIT_VERSION;
    for (const sdfkit::LibraryVersion& v : sdfkit::libraryVersions()) text += "\n" + v.name + " " + v.version;
    return text;
  });
  app.require_subcommand(1);
  bool quiet = false;
  app.add_flag("-q,--quiet", quiet, "No warnings and no progress bar (the bar is drawn on stderr only when it is a terminal)");
  app.fallthrough();  // -q also after the command: sdfkit mesh ... -q
  setExamples(&app, {"sdfkit mesh data/scenes/csg.json -o csg.glb", "sdfkit render data/scenes/csg.json -o csg.png",
                     "sdfkit mesh --help"});

  sdfkit::app::MeshArgs meshArgs;
  sdfkit::app::SampleArgs sampleArgs;
  sdfkit::app::InfoArgs infoArgs;
  sdfkit::app::RenderArgs renderArgs;
  sdfkit::app::CheckArgs checkArgs;
  sdfkit::app::EvalArgs evalArgs;
  CLI::App* mesh = addMeshCommand(app, meshArgs);
  CLI::App* sample = addSampleCommand(app, sampleArgs);
  CLI::App* info = addInfoCommand(app, infoArgs);
  CLI::App* render = addRenderCommand(app, renderArgs);
  CLI::App* check = addCheckCommand(app, checkArgs);
  CLI::App* evalCmd = addEvalCommand(app, evalArgs);
  sdfkit::app::QueryArgs queryArgs;
  CLI::App* queryCmd = addQueryCommand(app, queryArgs);
  sdfkit::app::MergeArgs mergeArgs;
  CLI::App* merge = app.add_subcommand("merge", "Check a folder of tile parts, write its index (index.gltf, manifest.json) and optionally one merged mesh");
  merge->add_option("folder", mergeArgs.folder, "Folder written by sdfkit mesh --tiles/--tile")->required();
  merge->add_option("-o,--output", mergeArgs.output, "Also write the welded mesh: .glb .gltf .obj .ply .stl .off");
  merge->add_flag("--ascii", mergeArgs.asciiOutput, "Write .ply and .stl as text");
  merge->add_flag("--json", mergeArgs.json, "Print one JSON report on stdout");
  setExamples(merge, {"for i in 0 1 2 3; do sdfkit mesh data/scenes/csg.json -o parts/ --tiles 2,2,1 --tile $i --resolution 96; done",
                      "sdfkit merge parts/ -o csg.glb"});
  sdfkit::app::ViewArgs viewArgs;
  CLI::App* viewCmd = addViewCommand(app, viewArgs);
  std::string shell;
  CLI::App* completion = app.add_subcommand("completion", "Print a shell completion script (bash or zsh) for sdfkit");
  completion->add_option("shell", shell, "bash | zsh")->required()->check(CLI::IsMember({"bash", "zsh"}));
  CLI::App* man = app.add_subcommand("man", "Print the man page (roff), generated from this help");
  setExamples(man, {"sdfkit man > sdfkit.1 && man -l sdfkit.1 | cat", "sdfkit man | groff -man -Tutf8 | cat"});
  setExamples(completion, {"sdfkit completion bash > sdfkit.bash",
                           "sdfkit completion zsh > _sdfkit"});

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);  // prints the message
    return 2;
  }

  // Every output is complete (written atomically and closed) when a command returns, so the
  // process ends right away: no static destructors or thread-pool teardown (tens of ms after a
  // large mesh), streams flushed first.
  auto finish = [](int rc) {
    std::cout.flush();
    std::cerr.flush();
    std::fflush(nullptr);
    std::_Exit(rc);
    return rc;
  };
  sdfkit::app::setUpProgress(quiet);
  try {
    if (*mesh) return finish(sdfkit::app::runMesh(meshArgs));
    if (*sample) return finish(sdfkit::app::runSample(sampleArgs));
    if (*info) return sdfkit::app::runInfo(infoArgs);
    if (*render) return finish(sdfkit::app::runRender(renderArgs));
    if (*check) return finish(sdfkit::app::runCheck(checkArgs));
    if (*evalCmd) return sdfkit::app::runEval(evalArgs, std::cin, std::cout);
    if (*queryCmd) return finish(sdfkit::app::runQuery(queryArgs));
    if (*merge) return finish(sdfkit::app::runMerge(mergeArgs));
    if (*viewCmd) return finish(sdfkit::app::runView(viewArgs));
    if (*man) {
      std::cout << sdfkit::app::manPage(app);
      return 0;
    }
    if (*completion) {
      std::cout << (shell == "bash" ? sdfkit::app::bashCompletion(app) : sdfkit::app::zshCompletion(app));
      return 0;
    }
  } catch (const sdfkit::Error& e) {
    std::cerr << "sdfkit: error: " << sdfkit::app::cliMessage(e) << "\n";
    return sdfkit::exitCodeFor(e.kind());
  } catch (const std::exception& e) {
    std::cerr << "sdfkit: internal error: " << e.what() << "\n";
    return 4;
  }
  return 0;
}
