#pragma once
// Scene files: JSON documents holding an SDF tree, materials, bounds and a camera.
// Format reference: docs/scene-format.md.
#include <functional>
#include <memory>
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
  /// What the reader noticed but accepted (e.g. a mesh node's open mesh), each prefixed with the
  /// source and JSON path; the jobs pass them on in their reports.
  std::vector<std::string> warnings;
};

/// Reads the file of a `mesh` or `grid` node (`params` holds a MeshFile or a GridFile) at
/// `resolvedPath` (absolute, or relative to the working directory) and returns its field. Throws
/// Error naming the file; the reader adds the JSON path. pipeline::fileResolver() is the one
/// that reads meshes (CGAL) and .vdb grids (OpenVDB).
using FileResolver =
    std::function<std::shared_ptr<const FileField>(const NodeParams& params, const std::string& resolvedPath)>;

/// What the reader needs from its caller for nodes that hold code or files.
struct Resolvers {
  CustomResolver custom;  ///< custom nodes' functions; null: a custom node is an error
  FileResolver files;     ///< mesh and grid nodes' files; null: such a node is an error
  /// Folder that relative paths of mesh and grid nodes start from. loadSceneFile sets it to the
  /// scene file's folder; empty: the working directory.
  std::string baseDirectory;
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

/// As above, with every resolver.
Scene parseScene(const std::string& jsonText, const std::string& sourceName, const Resolvers& resolvers);

/// Reads and parses a scene file. Throws sdfkit::Error (Io when unreadable).
Scene loadSceneFile(const std::string& path);
/// As above, with custom functions resolved by `resolver`.
Scene loadSceneFile(const std::string& path, const CustomResolver& resolver);
/// As above, with every resolver; relative file paths start from the scene file's folder unless
/// resolvers.baseDirectory is set.
Scene loadSceneFile(const std::string& path, const Resolvers& resolvers);

}  // namespace sdfkit::sdf
