#pragma once
// Internal: the steps of a mesh job that meshScene() and the tiled jobs (tiles.cpp) share.
#include <optional>
#include <vector>

#include "core/material.h"
#include "eval/program.h"
#include "grid/level_set.h"
#include "mesh/mesh.h"
#include "pipeline/pipeline.h"

namespace sdfkit::detail {

/// What a mesher is given besides the level set and the user's options.
struct MesherInputs {
  const eval::Program* program = nullptr;  ///< the scene's field (dc and mc refine on it), or none (a .vdb)
  std::vector<Material> materials;         ///< the scene's materials (empty: a .vdb)
  const Scene* scene = nullptr;            ///< names the nearest nodes in the thin-feature warning
  /// The repair's last resort may change the connectivity (off for tiles, whose seams must
  /// match their neighbours').
  bool collapseEdges = true;
};

/// Runs the chosen mesher (dc and mc refine on the field clipped to r.boundsWS when a program is
/// given); fills the mesher's part of the report, including the thin-feature warning.
mesh::Mesh runMesher(grid::LevelSet levelSet, const MesherInputs& in, const MeshOptions& o, MeshReport& r);
/// Clean, decimate, topology: the steps after any mesher; fills the rest of the report.
void postProcess(mesh::Mesh& m, const eval::Program* program, const MeshOptions& o, MeshReport& r);

/// The memory check of a scene job before anything is allocated (resources.cpp).
void checkSceneJob(const Scene& scene, const eval::Program& program, std::optional<double> voxelSize,
                   std::optional<int> resolution, double halfWidth, bool mesh, bool vdbMesher,
                   std::optional<uint64_t> maxMemory);

}  // namespace sdfkit::detail
