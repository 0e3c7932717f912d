#include "io/mesh_file.h"
#include "core/progress.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <new>
#include <stdexcept>

#include "core/error.h"

namespace sdfkit::io {

MeshFormat meshFormatFromPath(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext == ".glb") return MeshFormat::Glb;
  if (ext == ".gltf") return MeshFormat::Gltf;
  if (ext == ".obj") return MeshFormat::Obj;
  if (ext == ".ply") return MeshFormat::Ply;
  if (ext == ".stl") return MeshFormat::Stl;
  if (ext == ".off") return MeshFormat::Off;
  throw Error(ErrorKind::InvalidInput, path + ": unknown mesh extension '" + ext +
                                           "'; expected one of .glb, .gltf, .obj, .ply, .stl, .off");
}

const char* formatName(MeshFormat f) {
  switch (f) {
    case MeshFormat::Glb: return "glb";
    case MeshFormat::Gltf: return "gltf";
    case MeshFormat::Obj: return "obj";
    case MeshFormat::Ply: return "ply";
    case MeshFormat::Stl: return "stl";
    case MeshFormat::Off: return "off";
  }
  return "?";
}

/// What the writers count for the "writing" stage: the items of their loops (STL: triangles;
/// PLY, OFF: vertices and triangles; OBJ and glTF: vertices, normals and triangles). Compact
/// glTF counts all of it at once when the file is written.
uint64_t writeWork(const mesh::Mesh& mesh, MeshFormat f, const WriteOptions& options) {
  const uint64_t nv = mesh.positions.size(), nt = mesh.triangleCount();
  const bool normals = options.writeNormals && nv > 0 && mesh.normals.size() == nv;
  switch (f) {
    case MeshFormat::Stl: return nt;
    case MeshFormat::Ply:
    case MeshFormat::Off: return nv + nt;
    case MeshFormat::Obj: return nv + (normals ? nv : 0) + nt;
    case MeshFormat::Glb:
    case MeshFormat::Gltf: return nt > 0 ? nv + (normals ? nv : 0) + nt : 0;
  }
  return 0;
}

void writeMesh(const mesh::Mesh& mesh, const std::string& path, const WriteOptions& options) {
  MeshFormat f = meshFormatFromPath(path);
  ProgressStage progress("writing", writeWork(mesh, f, options));
  if (f == MeshFormat::Glb || f == MeshFormat::Gltf) writeGltf(mesh, path, f == MeshFormat::Glb, options);
  else writePlainMesh(mesh, path, f, options);
}

mesh::Mesh readMesh(const std::string& path) {
  MeshFormat f = meshFormatFromPath(path);
  if (!std::filesystem::exists(path)) throw Error(ErrorKind::Io, path + ": no such file");
  try {
    mesh::Mesh m = f == MeshFormat::Glb || f == MeshFormat::Gltf ? readGltf(path) : readPlainMesh(path, f);
    // Every measurement (CGAL's trees, volumes) needs finite corners; a NaN stopped `check`
    // with a floating-point exception.
    for (size_t i = 0; i < m.positions.size(); ++i) {
      const Vec3f& p = m.positions[i];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
        char text[128];
        std::snprintf(text, sizeof text, "vertex %zu is not a finite point (%g, %g, %g)", i, double(p.x), double(p.y),
                      double(p.z));
        throw Error(ErrorKind::InvalidInput, path + ": " + text);
      }
    }
    return m;
  } catch (const std::bad_alloc&) {
    throw Error(ErrorKind::InvalidInput, path + ": the file declares more data than can be allocated (corrupt?)");
  } catch (const std::length_error&) {
    throw Error(ErrorKind::InvalidInput, path + ": the file declares more data than can be allocated (corrupt?)");
  }
}

}  // namespace sdfkit::io
