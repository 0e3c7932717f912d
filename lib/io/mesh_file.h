#pragma once
// Mesh files. .glb/.gltf (+ .bin) through tinygltf; .obj (+ .mtl), .ply, .stl, .off by sdfkit's
// own streaming writers and one-pass readers (plain_writers.cpp, plain_readers.cpp). Every writer
// is atomic (core/atomic_file.h). Readers return the same flat Mesh.
#include <string>

#include "core/versions.h"
#include "mesh/mesh.h"

namespace sdfkit::io {

enum class MeshFormat { Glb, Gltf, Obj, Ply, Stl, Off };

/// Format from the file extension (case-insensitive). Throws Error(InvalidInput) naming
/// the supported extensions when the extension is unknown.
MeshFormat meshFormatFromPath(const std::string& path);
const char* formatName(MeshFormat format);

struct WriteOptions {
  bool binary = true;       ///< .ply and .stl: binary (true, little-endian) or ASCII
  bool writeNormals = true;
  /// .glb/.gltf: KHR_mesh_quantization (required): positions as normalized int16 in the box
  /// [-1, 1]^3 with the node transform (translation + uniform scale) that restores world units,
  /// normals as normalized int8 (docs/output.md).
  bool quantize = false;
  /// .glb/.gltf: EXT_meshopt_compression (required, no fallback data; meshoptimizer's vertex
  /// and index codecs) after meshoptimizer's vertex-cache and vertex-fetch reordering.
  bool compress = false;
  /// .glb/.gltf: COLOR_0 from Mesh::colors (when it has one colour per vertex).
  bool vertexColors = false;
  std::string generator = std::string("sdfkit ") + SDFKIT_VERSION;
};

/// Writes the mesh; the format comes from the extension. Bytes depend only on the mesh and the
/// options (numbers by std::to_chars: shortest round-trip text, locale-independent).
/// .obj also writes an .mtl of the same stem next to it (Kd = base colour, Pm/Pr = metallic and
/// roughness), when the mesh has materials; .ply carries a `material` int per face and the
/// material table as header comments ("comment material I R G B METALLIC ROUGHNESS NAME").
void writeMesh(const mesh::Mesh& mesh, const std::string& path, const WriteOptions& options = {});

/// Reads a mesh (all glTF primitives of triangle mode, with node transforms applied; polygons
/// of the other formats fan-triangulated). Throws Error(Io / InvalidInput) naming the file and
/// the problem: "PATH: line N: expected ..." in text, "PATH: byte OFFSET: ..." in binary data.
mesh::Mesh readMesh(const std::string& path);

// Format-specific entry points (used by writeMesh / readMesh).
void writeGltf(const mesh::Mesh& mesh, const std::string& path, bool binary, const WriteOptions& options);
mesh::Mesh readGltf(const std::string& path);
/// The bytes of the .glb writeMesh would write (the browser preview embeds them).
std::string glbBytes(const mesh::Mesh& mesh, const WriteOptions& options = {});
/// .stl, .ply, .obj, .off (format must be one of them).
void writePlainMesh(const mesh::Mesh& mesh, const std::string& path, MeshFormat format, const WriteOptions& options);
mesh::Mesh readPlainMesh(const std::string& path, MeshFormat format);

/// tinygltf and meshoptimizer, as this module was built with them.
std::vector<LibraryVersion> libraryVersions();

}  // namespace sdfkit::io
