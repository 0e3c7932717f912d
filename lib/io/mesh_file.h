#pragma once
// Mesh files. Writers: .glb/.gltf (+ .bin) through tinygltf; .obj, .ply, .stl, .off through
// OpenMesh. Every writer is atomic (core/atomic_file.h). Readers return the same flat Mesh.
#include <string>

#include "mesh/mesh.h"

namespace sdfkit::io {

enum class MeshFormat { Glb, Gltf, Obj, Ply, Stl, Off };

/// Format from the file extension (case-insensitive). Throws Error(InvalidInput) naming
/// the supported extensions when the extension is unknown.
MeshFormat meshFormatFromPath(const std::string& path);
const char* formatName(MeshFormat format);

struct WriteOptions {
  bool binary = true;       ///< .ply and .stl: binary (true) or ASCII
  bool writeNormals = true;
  std::string generator = std::string("sdfkit ") + SDFKIT_VERSION;
};

/// Writes the mesh; the format comes from the extension. Bytes depend only on the mesh.
void writeMesh(const mesh::Mesh& mesh, const std::string& path, const WriteOptions& options = {});

/// Reads a mesh (all glTF primitives of triangle mode, with node transforms applied).
/// Throws Error(Io / InvalidInput) naming the file and the problem.
mesh::Mesh readMesh(const std::string& path);

// Format-specific entry points (used by writeMesh / readMesh).
void writeGltf(const mesh::Mesh& mesh, const std::string& path, bool binary, const WriteOptions& options);
mesh::Mesh readGltf(const std::string& path);
void writeOpenMesh(const mesh::Mesh& mesh, const std::string& path, MeshFormat format, const WriteOptions& options);
mesh::Mesh readOpenMesh(const std::string& path);

}  // namespace sdfkit::io
