// `mpirun -np R sdfkit mesh SCENE -o OUT --tiles ...`: the tiles of one plan over MPI ranks
// (docs/scale-out.md). Every rank makes the same plan and the same balanced assignment (by
// estimated surface, pipeline/tiles.h), so no work is sent around: each rank meshes its tiles and
// writes their parts, the reports are gathered, and rank 0 checks the parts and writes the index
// (and the merged file). A rank that fails reports its error; a rank that dies ends the job
// (mpirun's default), before any index is written.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "commands.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/process.h"
#include "eval/program.h"

#ifdef SDFKIT_HAVE_MPI
#include <mpi.h>
#include <nlohmann/json.hpp>
#endif

namespace sdfkit::app {

bool underMpi() {
#ifdef SDFKIT_HAVE_MPI
  return std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMIX_RANK") || std::getenv("PMI_SIZE");
#else
  return false;
#endif
}

#ifndef SDFKIT_HAVE_MPI

int runMeshMpi(const MeshArgs&) {
  throw Error(ErrorKind::InvalidInput, "this sdfkit is built without MPI (SDFKIT_WITH_MPI): run the tiles with --tile I");
}

#else

namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

/// Gathers one string per rank on rank 0 (empty elsewhere).
std::vector<std::string> gatherStrings(const std::string& mine, int rank, int ranks) {
  int len = int(mine.size());
  std::vector<int> lens(size_t(ranks), 0), offsets(size_t(ranks), 0);
  MPI_Gather(&len, 1, MPI_INT, lens.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::string all;
  if (rank == 0) {
    int total = 0;
    for (int r = 0; r < ranks; ++r) offsets[size_t(r)] = total, total += lens[size_t(r)];
    all.resize(size_t(total));
  }
  MPI_Gatherv(mine.data(), len, MPI_CHAR, all.data(), lens.data(), offsets.data(), MPI_CHAR, 0, MPI_COMM_WORLD);
  std::vector<std::string> out;
  if (rank == 0)
    for (int r = 0; r < ranks; ++r) out.push_back(all.substr(size_t(offsets[size_t(r)]), size_t(lens[size_t(r)])));
  return out;
}

struct MpiSession {
  MpiSession() { MPI_Init(nullptr, nullptr); }
  ~MpiSession() { MPI_Finalize(); }
};

/// This rank's share: its tiles meshed into the parts folder. Its report, or its error (kind
/// and message), as JSON for rank 0.
json meshRankTiles(const MeshArgs& a, int rank, int ranks, const std::string& partsFolder, bool folder,
                   const Stopwatch& clock) {
  try {
    if (a.tile) throw Error(ErrorKind::InvalidInput, "--tile: under mpirun the ranks share the tiles; omit --tile");
    MeshOptions o;
    TileOptions t;
    TiledRunOptions run;
    tiledOptions(a, o, t, run.save);
    if (!folder) {
      io::meshFormatFromPath(a.output);
      checkWritableTarget(a.output);
    }
    const Scene scene = loadScene(a.input);
    const eval::Program program = eval::compile(scene);
    const TilePlan plan = planTiles(scene, program, o, t);
    const std::vector<std::vector<size_t>> assigned = assignTiles(program, plan, ranks);
    if (rank == 0) {
      std::error_code ec;
      fs::create_directories(partsFolder, ec);
      fs::remove(fs::path(partsFolder) / "index.gltf", ec);
      fs::remove(fs::path(partsFolder) / "manifest.json", ec);
    }
    MPI_Barrier(MPI_COMM_WORLD);
    run.only = assigned[size_t(rank)];
    run.writeIndex = false;
    run.worker = rank;
    run.resume = a.resume;
    TiledReport r;
    if (!run.only.empty()) r = meshTiled(a.input, partsFolder, o, t, run);
    // This rank's thin-feature line goes: rank 0 gives one for the whole job.
    json thinTiles = json::array();  // [x, y, z, edges] of this rank's tiles with thin features
    if (r.thinDetected > 0) {
      const std::string own = tiledThinFeatureWarning(r.parts, r.voxelSize);
      r.warnings.erase(std::remove(r.warnings.begin(), r.warnings.end(), own), r.warnings.end());
      for (const TilePart& p : r.parts)
        if (p.thinDetected > 0) thinTiles.push_back({p.cell[0], p.cell[1], p.cell[2], p.thinDetected});
    }
    return {{"rank", rank},
            {"ok", true},
            {"tiles", run.only},
            {"triangles", r.triangles},
            {"seconds", clock.seconds()},
            {"peak_rss_mb", peakRssMb()},
            {"thin_features_detected", r.thinDetected},
            {"thin_tiles", thinTiles},
            {"voxel_size", r.voxelSize},
            {"warnings", r.warnings}};
  } catch (const Error& e) {
    return {{"rank", rank}, {"ok", false}, {"kind", int(e.kind())}, {"message", cliMessage(e)}};
  }
}

/// Rank 0: the ranks' reports checked (the first failing rank's exit code), their warnings
/// merged, and the parts merged into the output. Returns the job's exit code.
int mergeRanks(const MeshArgs& a, const std::vector<std::string>& reports, int ranks, const std::string& partsFolder,
               bool folder, const Stopwatch& clock) {
  int code = 0;
  json ranksJson = json::array();
  std::vector<std::string> warnings;
  uint64_t thin = 0;
  double voxelSize = 0.0;
  std::vector<TilePart> thinParts;  // the tiles with thin features, from every rank
  for (const std::string& s : reports) {
    json j = json::parse(s);
    if (!j.at("ok").get<bool>()) {
      std::cerr << "sdfkit: error: rank " << j.at("rank").get<int>() << ": " << j.at("message").get<std::string>() << "\n";
      if (code == 0) code = exitCodeFor(ErrorKind(j.at("kind").get<int>()));
    } else {
      thin += j.at("thin_features_detected").get<uint64_t>();
      voxelSize = std::max(voxelSize, j.at("voxel_size").get<double>());
      for (const auto& t : j.at("thin_tiles")) {
        TilePart p;
        p.cell = {t[0].get<int>(), t[1].get<int>(), t[2].get<int>()};
        p.thinDetected = t[3].get<uint64_t>();
        thinParts.push_back(p);
      }
      for (const auto& w : j.at("warnings"))
        if (std::find(warnings.begin(), warnings.end(), w.get<std::string>()) == warnings.end())
          warnings.push_back(w.get<std::string>());
    }
    ranksJson.push_back(j);
  }
  if (thin > 0) {
    warnings.push_back(tiledThinFeatureWarning(thinParts, voxelSize));
  }
  if (code != 0) return code;
  try {
    SaveOptions save;
    save.binary = !a.asciiOutput;
    TiledReport merged = mergeParts(partsFolder, folder ? "" : a.output, save);
    if (!folder) {
      std::error_code ec;
      fs::remove_all(partsFolder, ec);
      merged.output = a.output;
      merged.folder = false;
    }
    merged.totalSeconds = clock.seconds();
    printWarnings(warnings);
    json out = json::parse(toJson(merged));
    out["ranks"] = ranksJson;
    out["rank_count"] = ranks;
    if (a.json) std::cout << out.dump(1) << "\n";
    else
      std::printf("wrote %s: %zu tiles over %d ranks, %s triangles, %.3f s\n", a.output.c_str(), merged.parts.size(), ranks,
                  withCommas(merged.triangles).c_str(), merged.totalSeconds);
  } catch (const Error& e) {
    std::cerr << "sdfkit: error: " << cliMessage(e) << "\n";
    return exitCodeFor(e.kind());
  }
  return 0;
}

}  // namespace

int runMeshMpi(const MeshArgs& a) {
  MpiSession session;
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  Stopwatch clock;
  const bool folder = isPartsFolder(a.output);
  // One merged file: the parts go to a folder next to it, removed after the merge.
  const std::string partsFolder = folder ? a.output : a.output + ".parts/";
  const json mine = meshRankTiles(a, rank, ranks, partsFolder, folder, clock);
  const std::vector<std::string> reports = gatherStrings(mine.dump(), rank, ranks);
  int code = rank == 0 ? mergeRanks(a, reports, ranks, partsFolder, folder, clock) : 0;
  MPI_Bcast(&code, 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::cout.flush();
  return code;
}

#endif

}  // namespace sdfkit::app
