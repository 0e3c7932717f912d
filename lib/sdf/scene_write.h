#pragma once
// Writing scene files: the inverse of parseScene (sdf/scene.h). Format: docs/scene-format.md.
#include <string>
#include <vector>

#include "core/material.h"
#include "sdf/node.h"
#include "sdf/scene.h"

namespace sdfkit::sdf {

/// The scene as a scene file. parseScene of the text gives the same scene: nodes equal (every
/// parameter bit for bit, rotations and scales in the form they were given), the same materials,
/// bounds and camera, so the same compiled program. Every parameter of a node is written, defaults
/// included (a sine displacement has no octaves, lacunarity, gain or seed); material 0, the
/// implicit default, is not. Throws sdfkit::Error(InvalidInput) when a node names a material
/// index the table does not hold. Values that JSON cannot hold (NaN, infinities) are written as
/// null, which the reader rejects.
std::string writeScene(const Scene& scene);

/// One node tree as a bare-node document; `materials` names the nodes' material indices
/// (Scene::materials; the default table holds only material 0).
std::string toJson(const Node& node, const std::vector<Material>& materials = {Material{"default"}});

}  // namespace sdfkit::sdf
