#pragma once
// The warning about features thinner than a voxel (mesh::ContourStats::thinDetected): where they
// are (a world-space box), which scene nodes they are next to, and what to do. Internal to the
// pipeline (pipeline.cpp's meshers).
#include <string>

#include "mesh/contour.h"
#include "sdf/scene.h"

namespace sdfkit::detail {

/// The nodes nearest the missed features: for each of the contour's sample midpoints, the leaf
/// node (primitive) of the scene whose own distance, under its transforms, is smallest in
/// magnitude there; the (at most three) most frequent, as "JSONPATH (type)". Empty for scenes
/// with more than 256 leaves (the search compiles each leaf's chain), or without samples.
std::vector<std::string> nodesNearThinFeatures(const sdf::Scene& scene, const std::vector<Vec3f>& samples);

/// A number in a warning: 4 significant digits.
std::string warningNumber(double v);

/// When the mesh has no triangles: what happened, and what to look at.
inline constexpr const char* kEmptySurfaceWarning =
    "the surface is empty inside the bounds; writing an empty mesh (the field has one sign at every sample: check "
    "the bounds against the shape, e.g. `sdfkit eval SCENE --random 1000` shows whether any distance is negative)";

/// The warning text (option names in snake_case, as every library text).
std::string thinFeatureWarning(const mesh::ContourStats& stats, double voxelSize, const sdf::Scene* scene);

}  // namespace sdfkit::detail
