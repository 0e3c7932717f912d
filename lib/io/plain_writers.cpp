// STL, PLY, OBJ (+ .mtl) and OFF, streamed straight from the mesh arrays through a 4 MiB
// buffer (io/plain_io.h): no copy of the mesh, numbers by std::to_chars (the same mesh gives
// the same bytes on every machine and locale), every file written atomically.
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <future>
#include <limits>
#include <memory>
#include <set>

#include "core/color.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "core/atomic_file.h"
#include "io/mesh_file.h"
#include "io/plain_io.h"

namespace sdfkit::io {

namespace {

using detail::OutBuffer;

/// Formats items [0, n) (format(i, p) writes at most maxBytes at p and returns the end) in
/// blocks of 2 MiB at most, several blocks at a time in parallel (TBB: --threads applies), each
/// into its own buffer, written in order: the bytes do not depend on the thread count. While one
/// round of blocks is written (one writer thread, in order), the next is formatted into a second
/// set of buffers, so that the copy into the file overlaps the formatting. Text formatting
/// (std::to_chars) is what the text formats spend their time on.
class BlockFormatter {
 public:
  static constexpr size_t kBlocksPerRound = 8;
  explicit BlockFormatter(size_t maxBytes)
      : maxBytes_(maxBytes), blockItems_(std::max<size_t>(1024, (size_t(2) << 20) / maxBytes)) {}
  template <class Format>
  void run(OutBuffer& out, size_t n, const Format& format) {
    if (n <= blockItems_) {  // small: straight into the output buffer
      for (size_t i = 0; i < n; ++i) out.commit(format(i, out.reserve(maxBytes_)));
      progressAdvance(n);
      return;
    }
    const size_t rounds = (n + blockItems_ * kBlocksPerRound - 1) / (blockItems_ * kBlocksPerRound);
    const int sets = rounds > 1 ? 2 : 1;
    for (int s = 0; s < sets; ++s)
      for (auto& b : buffers_[s]) b.reset(new char[blockItems_ * maxBytes_]);  // uninitialised: no page zeroing
    size_t lengths[2][kBlocksPerRound] = {};
    std::future<void> writing;  // the previous round, being written
    for (size_t round = 0; round < rounds; ++round) {
      const size_t first = round * blockItems_ * kBlocksPerRound, set = round % 2;
      const size_t blocks = std::min(kBlocksPerRound, (n - first + blockItems_ - 1) / blockItems_);
      sdfkit::core::parallelForIndex(size_t(0), blocks, [&](size_t b) {
        const size_t begin = first + b * blockItems_, end = std::min(n, begin + blockItems_);
        char* p = buffers_[set][b].get();
        for (size_t i = begin; i < end; ++i) p = format(i, p);
        lengths[set][b] = size_t(p - buffers_[set][b].get());
        progressAdvance(end - begin);  // the "writing" stage counts items formatted (writeWork)
      });
      if (writing.valid()) writing.get();  // the other set is free again (rethrows a write error)
      writing = std::async(std::launch::async, [this, &out, &lengths, set, blocks] {
        for (size_t b = 0; b < blocks; ++b) out.write(buffers_[set][b].get(), lengths[set][b]);
      });
    }
    writing.get();
  }

 private:
  size_t maxBytes_;
  size_t blockItems_;
  std::unique_ptr<char[]> buffers_[2][kBlocksPerRound];
};

int32_t materialOf(const mesh::Mesh& mesh, size_t t) {
  return mesh.triangleMaterial.size() == mesh.triangleCount() ? mesh.triangleMaterial[t] : kDefaultMaterial;
}

bool writesNormals(const mesh::Mesh& mesh, const WriteOptions& options) {
  return options.writeNormals && !mesh.positions.empty() && mesh.normals.size() == mesh.positions.size();
}

/// Every index must name a vertex: a writer never emits a file its own reader rejects.
void checkIndices(const mesh::Mesh& mesh, const std::string& path) {
  const size_t nv = mesh.positions.size();
  for (size_t i = 0; i < mesh.indices.size(); ++i)
    if (mesh.indices[i] >= nv)
      throw Error(ErrorKind::Internal, path + ": triangle " + std::to_string(i / 3) + " refers to vertex " +
                                           std::to_string(mesh.indices[i]) + " of " + std::to_string(nv));
}

/// One line of text: a name without line breaks (PLY comments) or without blanks (OBJ names).
std::string oneLine(const std::string& s, bool noBlanks) {
  std::string out = s;
  for (char& c : out)
    if (c == '\n' || c == '\r' || (noBlanks && (c == ' ' || c == '\t'))) c = '_';
  return out;
}

Vec3f faceNormal(const mesh::Mesh& mesh, size_t t) {
  const Vec3f& a = mesh.positions[mesh.indices[3 * t]];
  const Vec3f& b = mesh.positions[mesh.indices[3 * t + 1]];
  const Vec3f& c = mesh.positions[mesh.indices[3 * t + 2]];
  const Vec3f n = glm::cross(b - a, c - a);
  const float len = std::sqrt(n.x * n.x + n.y * n.y + n.z * n.z);
  return len > 0.0f && std::isfinite(len) ? n / len : Vec3f(0.0f);
}

/// "x y z" with shortest round-trip floats.
char* format3(char* p, const Vec3f& v) {
  p = OutBuffer::formatFloat(p, v.x);
  *p++ = ' ';
  p = OutBuffer::formatFloat(p, v.y);
  *p++ = ' ';
  return OutBuffer::formatFloat(p, v.z);
}

void writeStlBody(const mesh::Mesh& mesh, OutBuffer& out, bool binary, const WriteOptions& options) {
  const size_t nt = mesh.triangleCount();
  if (binary) {
    char header[80] = {};
    // Not "solid...": readers tell ASCII from binary STL by that word.
    const std::string text = "binary STL, " + oneLine(options.generator, false);
    std::memcpy(header, text.data(), std::min<size_t>(80, text.size()));
    out.put(std::string_view(header, 80));
    out.putRaw(uint32_t(nt));
    BlockFormatter(50).run(out, nt, [&](size_t t, char* p) {
      const Vec3f n = faceNormal(mesh, t);
      std::memcpy(p, &n, 12);
      for (int k = 0; k < 3; ++k) std::memcpy(p + 12 + 12 * k, &mesh.positions[mesh.indices[3 * t + size_t(k)]], 12);
      p[48] = p[49] = 0;
      return p + 50;
    });
    return;
  }
  out.put("solid sdfkit\n");
  BlockFormatter(512).run(out, nt, [&](size_t t, char* p) {
    auto text = [&](const char* s) {
      const size_t n = std::strlen(s);
      std::memcpy(p, s, n);
      p += n;
    };
    text("facet normal ");
    p = format3(p, faceNormal(mesh, t));
    text("\n  outer loop\n");
    for (int k = 0; k < 3; ++k) {
      text("    vertex ");
      p = format3(p, mesh.positions[mesh.indices[3 * t + size_t(k)]]);
      *p++ = '\n';
    }
    text("  endloop\nendfacet\n");
    return p;
  });
  out.put("endsolid sdfkit\n");
}

void writePlyBody(const mesh::Mesh& mesh, OutBuffer& out, bool binary, const WriteOptions& options) {
  const size_t nv = mesh.positions.size(), nt = mesh.triangleCount();
  const bool normals = writesNormals(mesh, options);
  // Vertex colours (--vertex-colors): Mesh::colors is linear; PLY's red/green/blue are the
  // display (sRGB) bytes that MeshLab, CloudCompare and Blender show.
  const bool colours = options.vertexColors && nv > 0 && mesh.colors.size() == nv;
  auto rgb = [&](size_t i, uint8_t c[3]) {
    for (int k = 0; k < 3; ++k) c[k] = srgb8FromLinear(double(mesh.colors[i][k]));  // as PLY viewers show vertex colours
  };
  std::string h = "ply\nformat ";
  h += binary ? "binary_little_endian 1.0\n" : "ascii 1.0\n";
  h += "comment generator " + oneLine(options.generator, false) + "\n";
  // The materials, so that sdfkit reads them back: index, linear base colour, metallic,
  // roughness, name. The faces' `material` property indexes this list.
  for (size_t i = 0; i < mesh.materials.size(); ++i) {
    const Material& m = mesh.materials[i];
    char num[40];
    h += "comment material " + std::to_string(i);
    for (double v : {m.baseColor.r, m.baseColor.g, m.baseColor.b, m.metallic, m.roughness})
      h += " " + std::string(num, OutBuffer::formatDouble(num, v));
    h += " " + oneLine(m.name, false) + "\n";
  }
  h += "element vertex " + std::to_string(nv) + "\nproperty float x\nproperty float y\nproperty float z\n";
  if (normals) h += "property float nx\nproperty float ny\nproperty float nz\n";
  if (colours) h += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  h += "element face " + std::to_string(nt) + "\nproperty list uchar int vertex_indices\nproperty int material\nend_header\n";
  out.put(h);
  if (binary) {
    for (size_t i = 0; i < nv; ++i) {
      char* p = out.reserve(27);
      std::memcpy(p, &mesh.positions[i], 12);
      p += 12;
      if (normals) std::memcpy(p, &mesh.normals[i], 12), p += 12;
      if (colours) rgb(i, reinterpret_cast<uint8_t*>(p)), p += 3;
      out.commit(p);
      if ((i & 0xffff) == 0xffff) progressAdvance(0x10000);
    }
    progressAdvance(nv & 0xffff);
    for (size_t t = 0; t < nt; ++t) {
      char* p = out.reserve(17);
      p[0] = 3;
      std::memcpy(p + 1, &mesh.indices[3 * t], 12);
      const int32_t mat = materialOf(mesh, t);
      std::memcpy(p + 13, &mat, 4);
      out.commit(p + 17);
      if ((t & 0xffff) == 0xffff) progressAdvance(0x10000);
    }
    progressAdvance(nt & 0xffff);
    return;
  }
  BlockFormatter(128).run(out, nv, [&](size_t i, char* p) {
    p = format3(p, mesh.positions[i]);
    if (normals) {
      *p++ = ' ';
      p = format3(p, mesh.normals[i]);
    }
    if (colours) {
      uint8_t c[3];
      rgb(i, c);
      for (uint8_t v : c) {
        *p++ = ' ';
        p = OutBuffer::formatUint(p, v);
      }
    }
    *p++ = '\n';
    return p;
  });
  BlockFormatter(96).run(out, nt, [&](size_t t, char* p) {
    *p++ = '3';
    for (int k = 0; k < 3; ++k) {
      *p++ = ' ';
      p = OutBuffer::formatUint(p, mesh.indices[3 * t + size_t(k)]);
    }
    *p++ = ' ';
    p = std::to_chars(p, p + 16, materialOf(mesh, t)).ptr;
    *p++ = '\n';
    return p;
  });
}

/// OBJ names of the materials: blanks replaced, made unique by their index where needed.
std::vector<std::string> objMaterialNames(const mesh::Mesh& mesh) {
  std::vector<std::string> names;
  std::set<std::string> seen;
  for (size_t i = 0; i < mesh.materials.size(); ++i) {
    std::string n = oneLine(mesh.materials[i].name, true);
    if (n.empty()) n = "material";
    if (!seen.insert(n).second) {
      n += "_" + std::to_string(i);
      seen.insert(n);
    }
    names.push_back(n);
  }
  return names;
}

void writeObjBody(const mesh::Mesh& mesh, OutBuffer& out, const WriteOptions& options, const std::string& mtlName,
                  const std::vector<std::string>& materialNames) {
  const size_t nv = mesh.positions.size(), nt = mesh.triangleCount();
  const bool normals = writesNormals(mesh, options);
  out.put("# " + oneLine(options.generator, false) + "\n");
  if (!mtlName.empty()) out.put("mtllib " + mtlName + "\n");
  BlockFormatter(64).run(out, nv, [&](size_t i, char* p) {
    *p++ = 'v';
    *p++ = ' ';
    p = format3(p, mesh.positions[i]);
    *p++ = '\n';
    return p;
  });
  if (normals)
    BlockFormatter(64).run(out, nv, [&](size_t i, char* p) {
      *p++ = 'v';
      *p++ = 'n';
      *p++ = ' ';
      p = format3(p, mesh.normals[i]);
      *p++ = '\n';
      return p;
    });
  // Faces, one material run at a time (a `usemtl` before each).
  BlockFormatter faces(80);
  for (size_t first = 0; first < nt;) {
    const int32_t mat = materialOf(mesh, first);
    size_t end = first + 1;
    while (end < nt && materialOf(mesh, end) == mat) ++end;
    if (!materialNames.empty())
      out.put("usemtl " + (mat >= 0 && size_t(mat) < materialNames.size() ? materialNames[size_t(mat)]
                                                                             : "material_" + std::to_string(mat)) + "\n");
    faces.run(out, end - first, [&](size_t i, char* p) {
      const size_t t = first + i;
      *p++ = 'f';
      for (int k = 0; k < 3; ++k) {
        *p++ = ' ';
        const uint64_t v = uint64_t(mesh.indices[3 * t + size_t(k)]) + 1;
        p = OutBuffer::formatUint(p, v);
        if (normals) {
          *p++ = '/';
          *p++ = '/';
          p = OutBuffer::formatUint(p, v);
        }
      }
      *p++ = '\n';
      return p;
    });
    first = end;
  }
}

void writeMtlBody(const mesh::Mesh& mesh, OutBuffer& out, const WriteOptions& options,
                  const std::vector<std::string>& names) {
  out.put("# " + oneLine(options.generator, false) + "\n");
  for (size_t i = 0; i < mesh.materials.size(); ++i) {
    const Material& m = mesh.materials[i];
    char num[40];
    std::string s = "newmtl " + names[i] + "\nKd";
    for (double v : {m.baseColor.r, m.baseColor.g, m.baseColor.b}) s += " " + std::string(num, OutBuffer::formatDouble(num, v));
    // Pm, Pr: the PBR extension of the MTL format (metallic, roughness).
    s += "\nPm " + std::string(num, OutBuffer::formatDouble(num, m.metallic));
    s += "\nPr " + std::string(num, OutBuffer::formatDouble(num, m.roughness)) + "\n";
    out.put(s);
  }
}

void writeOffBody(const mesh::Mesh& mesh, OutBuffer& out) {
  const size_t nv = mesh.positions.size(), nt = mesh.triangleCount();
  out.put("OFF\n" + std::to_string(nv) + " " + std::to_string(nt) + " 0\n");
  BlockFormatter(64).run(out, nv, [&](size_t i, char* p) {
    p = format3(p, mesh.positions[i]);
    *p++ = '\n';
    return p;
  });
  BlockFormatter(80).run(out, nt, [&](size_t t, char* p) {
    *p++ = '3';
    for (int k = 0; k < 3; ++k) {
      *p++ = ' ';
      p = OutBuffer::formatUint(p, mesh.indices[3 * t + size_t(k)]);
    }
    *p++ = '\n';
    return p;
  });
}

template <class Body>
void writeAtomically(const std::string& path, Body body) {
  writeFileAtomically(path, [&](const std::string& tmp) {
    OutBuffer out(tmp, path);
    body(out);
    out.close();
  });
}

}  // namespace

void writePlainMesh(const mesh::Mesh& mesh, const std::string& path, MeshFormat format, const WriteOptions& options) {
  checkIndices(mesh, path);
  const size_t nt = mesh.triangleCount();
  switch (format) {
    case MeshFormat::Stl:
      if (options.binary && nt > std::numeric_limits<uint32_t>::max())
        throw Error(ErrorKind::InvalidInput, path + ": " + std::to_string(nt) + " triangles do not fit a binary STL (at most 4294967295)");
      writeAtomically(path, [&](OutBuffer& out) { writeStlBody(mesh, out, options.binary, options); });
      return;
    case MeshFormat::Ply:
      if (mesh.positions.size() > size_t(std::numeric_limits<int32_t>::max()))
        throw Error(ErrorKind::InvalidInput, path + ": " + std::to_string(mesh.positions.size()) +
                                                 " vertices do not fit the PLY writer's int indices");
      writeAtomically(path, [&](OutBuffer& out) { writePlyBody(mesh, out, options.binary, options); });
      return;
    case MeshFormat::Obj: {
      // The .mtl next to the .obj (same stem): both temporaries complete before either is
      // renamed (a failed .obj leaves the old .mtl too), the .obj that names the .mtl last.
      const std::vector<std::string> names = objMaterialNames(mesh);
      if (names.empty()) {
        writeAtomically(path, [&](OutBuffer& out) { writeObjBody(mesh, out, options, "", names); });
        return;
      }
      std::filesystem::path mtl(path);
      mtl.replace_extension(".mtl");
      const std::string mtlName = mtl.filename().string();
      writeFilesAtomically({mtl.string(), path}, [&](const std::vector<std::string>& tmp) {
        OutBuffer mtlOut(tmp[0], mtl.string());
        writeMtlBody(mesh, mtlOut, options, names);
        mtlOut.close();
        OutBuffer objOut(tmp[1], path);
        writeObjBody(mesh, objOut, options, mtlName, names);
        objOut.close();
      });
      return;
    }
    case MeshFormat::Off:
      writeAtomically(path, [&](OutBuffer& out) { writeOffBody(mesh, out); });
      return;
    case MeshFormat::Glb:
    case MeshFormat::Gltf:
      break;
  }
  throw Error(ErrorKind::Internal, path + ": writePlainMesh called for a glTF file");
}

}  // namespace sdfkit::io
