#pragma once
// Scene files: JSON documents holding an SDF tree, materials, bounds and a camera.
// Format reference: docs/scene-format.md.
#include <optional>
#include <string>
#include <vector>

#include "core/material.h"
#include "core/math.h"
#include "sdf/node.h"

namespace sdfkit::sdf {

struct Camera {
  Vec3 eye{0.0, 0.0, 5.0};
  Vec3 target{0.0};
  Vec3 up{0.0, 1.0, 0.0};
  double fovDegrees = 45.0;  ///< vertical field of view
};

struct Scene {
  Node root;
  /// materials[0] is the default material; named materials follow in file order.
  std::vector<Material> materials{Material{"default", {0.8, 0.8, 0.8}, 0.0, 0.5}};
  std::optional<Aabb> bounds;    ///< world-space bounds given in the file
  std::optional<Camera> camera;  ///< camera given in the file
  std::string sourceName;        ///< file name used in messages
};

/// Deepest tree the reader accepts (levels below the root); deeper input is an InvalidInput error.
constexpr int kMaxTreeDepth = 1000;

/// Parses a scene from JSON text. `sourceName` prefixes every error message.
/// Throws sdfkit::Error(InvalidInput) with "<source>: <JSON path>: <what was expected>"
/// or "<source>: byte N (line L, column C): <syntax error>".
Scene parseScene(const std::string& jsonText, const std::string& sourceName);
/// As above; `custom` nodes name their function through `resolver` (sdf/custom.h). Without one,
/// a custom node is an error at its "function" member.
Scene parseScene(const std::string& jsonText, const std::string& sourceName, const CustomResolver& resolver);

/// Reads and parses a scene file. Throws sdfkit::Error (Io when unreadable).
Scene loadSceneFile(const std::string& path);
/// As above, with custom functions resolved by `resolver`.
Scene loadSceneFile(const std::string& path, const CustomResolver& resolver);

}  // namespace sdfkit::sdf
