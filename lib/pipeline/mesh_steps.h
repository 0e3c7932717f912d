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

/// Runs the chosen mesher (dc and mc refine on the field clipped to r.boundsWS when a program is
/// given); fills the mesher's part of the report, including the thin-feature warning (which names
/// the scene's nearest nodes when `scene` is given). `collapseEdges`: the repair's last resort
/// may change the connectivity (off for tiles, whose seams must match their neighbours').
mesh::Mesh runMesher(grid::LevelSet levelSet, const eval::Program* program, const std::vector<Material>& materials,
                     const MeshOptions& o, MeshReport& r, const Scene* scene = nullptr, bool collapseEdges = true);
/// Clean, decimate, topology: the steps after any mesher; fills the rest of the report.
void postProcess(mesh::Mesh& m, const eval::Program* program, const MeshOptions& o, MeshReport& r);

/// The memory check of a scene job before anything is allocated (resources.cpp).
void checkSceneJob(const Scene& scene, const eval::Program& program, std::optional<double> voxelSize,
                   std::optional<int> resolution, double halfWidth, bool mesh, bool vdbMesher,
                   std::optional<uint64_t> maxMemory);

}  // namespace sdfkit::detail
