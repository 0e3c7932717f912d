// glTF 2.0 through tinygltf: one mesh, one primitive per material run, shared POSITION
// and NORMAL accessors (POSITION with min/max), uint32 indices, PBR metallic-roughness.
#include <tiny_gltf.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "io/mesh_file.h"

namespace sdfkit::io {

namespace {

tinygltf::Model buildModel(const mesh::Mesh& mesh, const WriteOptions& options, size_t* byteLength) {
  *byteLength = 0;
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = options.generator;
  tinygltf::Scene scene;
  scene.name = "sdfkit";
  if (mesh.triangleCount() == 0 || mesh.positions.empty()) {
    model.scenes.push_back(scene);
    model.defaultScene = 0;
    return model;
  }
  // The buffer holds positions, normals, indices (in that order). Its bytes are streamed by
  // writeBufferBytes(); here it only needs the right size for the layout.
  tinygltf::Buffer buffer;
  const size_t nv = mesh.positions.size();
  const bool normals = options.writeNormals && mesh.normals.size() == nv;
  const size_t normalOffset = nv * 12;
  const size_t indexOffset = normalOffset + (normals ? nv * 12 : 0);
  *byteLength = indexOffset + mesh.indices.size() * 4;
  model.buffers.push_back(buffer);

  tinygltf::BufferView posView;
  posView.buffer = 0;
  posView.byteOffset = 0;
  posView.byteLength = nv * 12;
  posView.byteStride = 12;
  posView.target = TINYGLTF_TARGET_ARRAY_BUFFER;
  model.bufferViews.push_back(posView);
  tinygltf::Accessor pos;
  pos.bufferView = 0;
  pos.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  pos.type = TINYGLTF_TYPE_VEC3;
  pos.count = nv;
  Vec3f lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  for (const Vec3f& p : mesh.positions) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  pos.minValues = {lo.x, lo.y, lo.z};
  pos.maxValues = {hi.x, hi.y, hi.z};
  model.accessors.push_back(pos);
  int normalAccessor = -1;
  if (normals) {
    tinygltf::BufferView nView = posView;
    nView.byteOffset = normalOffset;
    model.bufferViews.push_back(nView);
    tinygltf::Accessor nacc;
    nacc.bufferView = int(model.bufferViews.size()) - 1;
    nacc.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    nacc.type = TINYGLTF_TYPE_VEC3;
    nacc.count = nv;
    normalAccessor = int(model.accessors.size());
    model.accessors.push_back(nacc);
  }
  tinygltf::BufferView iView;
  iView.buffer = 0;
  iView.byteOffset = indexOffset;
  iView.byteLength = mesh.indices.size() * 4;
  iView.target = TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER;
  model.bufferViews.push_back(iView);
  const int indexView = int(model.bufferViews.size()) - 1;

  tinygltf::Mesh gm;
  gm.name = "sdf";
  std::vector<int> gltfMaterialOf(mesh.materials.size() + 1, -1);
  for (const mesh::MaterialRun& run : mesh::materialRuns(mesh)) {
    size_t mi = run.material >= 0 && size_t(run.material) < mesh.materials.size() ? size_t(run.material) : 0;
    if (gltfMaterialOf[mi] < 0) {
      const Material src = mesh.materials.empty() ? Material{"default"} : mesh.materials[mi];
      tinygltf::Material m;
      m.name = src.name;
      m.pbrMetallicRoughness.baseColorFactor = {src.baseColor.x, src.baseColor.y, src.baseColor.z, 1.0};
      m.pbrMetallicRoughness.metallicFactor = src.metallic;
      m.pbrMetallicRoughness.roughnessFactor = src.roughness;
      gltfMaterialOf[mi] = int(model.materials.size());
      model.materials.push_back(m);
    }
    tinygltf::Accessor idx;
    idx.bufferView = indexView;
    idx.byteOffset = run.firstTriangle * 12;
    idx.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    idx.type = TINYGLTF_TYPE_SCALAR;
    idx.count = run.triangleCount * 3;
    model.accessors.push_back(idx);
    tinygltf::Primitive prim;
    prim.attributes["POSITION"] = 0;
    if (normalAccessor >= 0) prim.attributes["NORMAL"] = normalAccessor;
    prim.indices = int(model.accessors.size()) - 1;
    prim.material = gltfMaterialOf[mi];
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    gm.primitives.push_back(prim);
  }
  model.meshes.push_back(gm);
  tinygltf::Node node;
  node.mesh = 0;
  node.name = "sdf";
  model.nodes.push_back(node);
  scene.nodes.push_back(0);
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  return model;
}

}  // namespace

namespace {

/// Serialises the glTF document (everything but the buffer bytes) through tinygltf and
/// returns it with buffers[0] patched to `byteLength` and, when given, `uri`.
nlohmann::ordered_json documentWithoutBufferBytes(tinygltf::Model& model, size_t byteLength, const std::string& uri,
                                                  const std::string& path) {
  std::ostringstream out;
  tinygltf::TinyGLTF gltf;
  if (!gltf.WriteGltfSceneToStream(&model, out, false, false))
    throw Error(ErrorKind::Internal, path + ": tinygltf failed to serialise the model");
  nlohmann::ordered_json doc = nlohmann::ordered_json::parse(out.str());
  if (doc.contains("buffers")) {
    doc["buffers"][0]["byteLength"] = byteLength;
    if (uri.empty()) doc["buffers"][0].erase("uri");
    else doc["buffers"][0]["uri"] = uri;
  }
  return doc;
}

/// The buffer bytes, in the order buildModel() laid them out, written without copies.
void writeBufferBytes(std::FILE* f, const mesh::Mesh& mesh, bool normals) {
  std::fwrite(mesh.positions.data(), sizeof(Vec3f), mesh.positions.size(), f);
  if (normals) std::fwrite(mesh.normals.data(), sizeof(Vec3f), mesh.normals.size(), f);
  std::fwrite(mesh.indices.data(), sizeof(uint32_t), mesh.indices.size(), f);
}

void writeWithStdio(const std::string& tmp, const std::string& path, const std::function<void(std::FILE*)>& body) {
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw Error(ErrorKind::Io, path + ": cannot open for writing");
  body(f);
  bool bad = std::ferror(f) != 0;
  if (std::fclose(f) != 0 || bad) throw Error(ErrorKind::Io, path + ": write failed (disk full?)");
}

}  // namespace

void writeGltf(const mesh::Mesh& mesh, const std::string& path, bool binary, const WriteOptions& options) {
  size_t byteLength = 0;
  tinygltf::Model model = buildModel(mesh, options, &byteLength);
  const bool normals = options.writeNormals && !mesh.positions.empty() && mesh.normals.size() == mesh.positions.size() &&
                       mesh.triangleCount() > 0;
  if (binary) {
    // GLB container (glTF 2.0 spec, section 4.4): 12-byte header, JSON chunk padded with
    // spaces, BIN chunk padded with zeros; the document itself comes from tinygltf.
    std::string json = documentWithoutBufferBytes(model, byteLength, "", path).dump();
    while (json.size() % 4) json.push_back(' ');
    const size_t binPadded = (byteLength + 3) / 4 * 4;
    const uint64_t total64 = 12 + 8 + uint64_t(json.size()) + (byteLength ? 8 + uint64_t(binPadded) : 0);
    if (total64 > 0xFFFFFFFFull)
      throw Error(ErrorKind::InvalidInput,
                  path + ": the mesh needs " + std::to_string(total64 >> 20) + " MiB, more than a .glb holds (its lengths are 32-bit, " +
                      "4 GiB at most): write .gltf (+ .bin), .ply or .stl, or tiles into a folder of parts (docs/scale-out.md)");
    const uint32_t total = uint32_t(total64);
    writeFileAtomically(path, [&](const std::string& tmp) {
      writeWithStdio(tmp, path, [&](std::FILE* f) {
        const uint32_t header[3] = {0x46546C67u, 2u, total};
        std::fwrite(header, 4, 3, f);
        const uint32_t jsonChunk[2] = {uint32_t(json.size()), 0x4E4F534Au};
        std::fwrite(jsonChunk, 4, 2, f);
        std::fwrite(json.data(), 1, json.size(), f);
        if (byteLength) {
          const uint32_t binChunk[2] = {uint32_t(binPadded), 0x004E4942u};
          std::fwrite(binChunk, 4, 2, f);
          writeBufferBytes(f, mesh, normals);
          const char zeros[4] = {0, 0, 0, 0};
          std::fwrite(zeros, 1, binPadded - byteLength, f);
        }
      });
    });
    return;
  }
  // .gltf + .bin: the .bin first, then the document that points at it.
  std::filesystem::path p(path);
  std::string binName = p.stem().string() + ".bin";
  nlohmann::ordered_json doc = documentWithoutBufferBytes(model, byteLength, binName, path);
  if (byteLength) {
    std::string binPath = (p.has_parent_path() ? (p.parent_path() / binName) : std::filesystem::path(binName)).string();
    writeFileAtomically(binPath, [&](const std::string& tmp) {
      writeWithStdio(tmp, binPath, [&](std::FILE* f) { writeBufferBytes(f, mesh, normals); });
    });
  }
  writeBytesAtomically(path, doc.dump(2) + "\n");
}

namespace {

/// Reads accessor element i component c as double (float and integer component types).
struct AccessorView {
  const tinygltf::Model& model;
  const tinygltf::Accessor& acc;
  const unsigned char* base = nullptr;
  size_t stride = 0;
  int components = 1;
  AccessorView(const tinygltf::Model& m, const tinygltf::Accessor& a, const std::string& path, const std::string& what)
      : model(m), acc(a) {
    if (a.bufferView < 0 || size_t(a.bufferView) >= m.bufferViews.size())
      throw Error(ErrorKind::InvalidInput, path + ": " + what + ": accessor has no valid bufferView");
    const auto& view = m.bufferViews[size_t(a.bufferView)];
    if (view.buffer < 0 || size_t(view.buffer) >= m.buffers.size())
      throw Error(ErrorKind::InvalidInput, path + ": " + what + ": bufferView has no valid buffer");
    const auto& buf = m.buffers[size_t(view.buffer)];
    components = tinygltf::GetNumComponentsInType(uint32_t(a.type));
    int csize = tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType));
    if (components <= 0 || csize <= 0) throw Error(ErrorKind::InvalidInput, path + ": " + what + ": bad accessor type");
    const int byteStride = a.ByteStride(view);
    if (byteStride <= 0) throw Error(ErrorKind::InvalidInput, path + ": " + what + ": bad byteStride");
    stride = size_t(byteStride);
    // Every term is checked against the buffer's size first, so the sum cannot overflow.
    const size_t size = buf.data.size();
    if (view.byteOffset > size || a.byteOffset > size || a.count > size || stride > size ||
        view.byteOffset + a.byteOffset +
                (a.count ? (a.count - 1) * stride + size_t(components * csize) : 0) > size)
      throw Error(ErrorKind::InvalidInput, path + ": " + what + ": accessor reads past the end of its buffer");
    base = buf.data.data() + view.byteOffset + a.byteOffset;
  }
  double get(size_t i, int c) const {
    const unsigned char* p = base + i * stride;
    switch (acc.componentType) {
      case TINYGLTF_COMPONENT_TYPE_FLOAT: { float v; std::memcpy(&v, p + 4 * c, 4); return v; }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t v; std::memcpy(&v, p + 4 * c, 4); return v; }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t v; std::memcpy(&v, p + 2 * c, 2); return v; }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return p[c];
      case TINYGLTF_COMPONENT_TYPE_SHORT: { int16_t v; std::memcpy(&v, p + 2 * c, 2); return v; }
      case TINYGLTF_COMPONENT_TYPE_BYTE: return static_cast<int8_t>(p[c]);
      default: return 0;
    }
  }
};

glm::dmat4 localMatrix(const tinygltf::Node& n) {
  if (n.matrix.size() == 16) return glm::make_mat4(n.matrix.data());
  glm::dmat4 m(1.0);
  if (n.translation.size() == 3) m = glm::translate(m, glm::dvec3(n.translation[0], n.translation[1], n.translation[2]));
  if (n.rotation.size() == 4) m = m * glm::mat4_cast(glm::dquat(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]));
  if (n.scale.size() == 3) m = glm::scale(m, glm::dvec3(n.scale[0], n.scale[1], n.scale[2]));
  return m;
}

}  // namespace

mesh::Mesh readGltf(const std::string& path) {
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  bool binary = meshFormatFromPath(path) == MeshFormat::Glb;
  bool ok = binary ? loader.LoadBinaryFromFile(&model, &err, &warn, path)
                   : loader.LoadASCIIFromFile(&model, &err, &warn, path);
  if (!ok) {
    // tinygltf's text may hold several lines and a JSON library's prefix; keep its first line.
    std::string what = err.empty() ? warn : err;
    what = what.substr(0, what.find('\n'));
    if (what.rfind("[json.exception.", 0) == 0 && what.find("] ") != std::string::npos) what = what.substr(what.find("] ") + 2);
    if (what.size() > 300) what = what.substr(0, 300) + "...";
    throw Error(ErrorKind::InvalidInput, path + ": not a readable glTF file: " + what);
  }
  mesh::Mesh out;
  out.materials.push_back(Material{"default"});
  for (const auto& m : model.materials) {
    Material mat;
    mat.name = m.name;
    const auto& f = m.pbrMetallicRoughness.baseColorFactor;
    if (f.size() >= 3) mat.baseColor = Vec3(f[0], f[1], f[2]);
    mat.metallic = m.pbrMetallicRoughness.metallicFactor;
    mat.roughness = m.pbrMetallicRoughness.roughnessFactor;
    out.materials.push_back(mat);
  }
  bool hasNormals = true;
  std::vector<Vec3f> normals;
  // Primitives of one mesh instance often share POSITION/NORMAL accessors: load each
  // (node, POSITION accessor) once and let the primitives index into it.
  std::map<std::pair<int, int>, uint32_t> loadedBase;
  auto accessor = [&](int index, const std::string& where) -> const tinygltf::Accessor& {
    if (index < 0 || size_t(index) >= model.accessors.size())
      throw Error(ErrorKind::InvalidInput, path + ": " + where + ": invalid accessor index " + std::to_string(index));
    return model.accessors[size_t(index)];
  };
  std::function<void(int, const glm::dmat4&, int)> visit = [&](int ni, const glm::dmat4& parent, int depth) {
    if (ni < 0 || size_t(ni) >= model.nodes.size() || depth > 64)
      throw Error(ErrorKind::InvalidInput, path + ": /nodes/" + std::to_string(ni) + ": invalid node reference");
    const auto& node = model.nodes[size_t(ni)];
    glm::dmat4 world = parent * localMatrix(node);
    glm::dmat3 normalMat = glm::transpose(glm::inverse(glm::dmat3(world)));
    const bool identity = normalMat == glm::dmat3(1.0);
    if (node.mesh >= 0) {
      if (size_t(node.mesh) >= model.meshes.size())
        throw Error(ErrorKind::InvalidInput, path + ": /nodes/" + std::to_string(ni) + "/mesh: invalid mesh index");
      const auto& gm = model.meshes[size_t(node.mesh)];
      for (size_t pi = 0; pi < gm.primitives.size(); ++pi) {
        const auto& prim = gm.primitives[pi];
        std::string where = "/meshes/" + std::to_string(node.mesh) + "/primitives/" + std::to_string(pi);
        if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1) continue;  // points and lines carry no surface
        auto it = prim.attributes.find("POSITION");
        if (it == prim.attributes.end())
          throw Error(ErrorKind::InvalidInput, path + ": " + where + ": primitive has no POSITION attribute");
        const auto& pacc = accessor(it->second, where + "/attributes/POSITION");
        auto key = std::make_pair(ni, it->second);
        auto found = loadedBase.find(key);
        const uint32_t base = found != loadedBase.end() ? found->second : uint32_t(out.positions.size());
        if (found == loadedBase.end()) {
          loadedBase.emplace(key, base);
          AccessorView pv(model, pacc, path, where + "/attributes/POSITION");
          if (pv.components != 3) throw Error(ErrorKind::InvalidInput, path + ": " + where + ": POSITION must be VEC3");
          for (size_t i = 0; i < pacc.count; ++i) {
            glm::dvec4 p = world * glm::dvec4(pv.get(i, 0), pv.get(i, 1), pv.get(i, 2), 1.0);
            out.positions.emplace_back(float(p.x), float(p.y), float(p.z));
          }
          auto nit = prim.attributes.find("NORMAL");
          if (nit != prim.attributes.end()) {
            const auto& nacc = accessor(nit->second, where + "/attributes/NORMAL");
            AccessorView nv(model, nacc, path, where + "/attributes/NORMAL");
            if (nacc.count != pacc.count)
              throw Error(ErrorKind::InvalidInput, path + ": " + where + ": NORMAL and POSITION counts differ");
            for (size_t i = 0; i < nacc.count; ++i) {
              const Vec3 stored(nv.get(i, 0), nv.get(i, 1), nv.get(i, 2));
              Vec3 n = normalMat * stored;
              double l = glm::length(n);
              // Unit normals under an identity transform are kept bit for bit (tile parts merge
              // into the bytes of the in-memory merge); others are renormalised.
              if (identity && std::abs(l - 1.0) < 1e-6) normals.push_back(Vec3f(stored));
              else normals.push_back(l > 0 ? Vec3f(n / l) : Vec3f(0, 1, 0));
            }
          } else {
            hasNormals = false;
          }
        }
        if (prim.material >= 0 && size_t(prim.material) >= model.materials.size())
          throw Error(ErrorKind::InvalidInput, path + ": " + where + "/material: invalid material index");
        const int32_t material = prim.material >= 0 ? prim.material + 1 : 0;
        bool flip = glm::determinant(glm::dmat3(world)) < 0;
        std::vector<uint32_t> idx;
        if (prim.indices >= 0) {
          const auto& iacc = accessor(prim.indices, where + "/indices");
          AccessorView iv(model, iacc, path, where + "/indices");
          for (size_t i = 0; i < iacc.count; ++i) {
            double v = iv.get(i, 0);
            if (!(v >= 0.0) || v != std::floor(v))  // float or signed index accessors
              throw Error(ErrorKind::InvalidInput, path + ": " + where + "/indices: index " + std::to_string(v) +
                                                       " is not a vertex number");
            if (v >= double(pacc.count))
              throw Error(ErrorKind::InvalidInput, path + ": " + where + "/indices: index " +
                                                       std::to_string(v) + " out of range");
            idx.push_back(uint32_t(v));
          }
        } else {
          for (size_t i = 0; i < pacc.count; ++i) idx.push_back(uint32_t(i));
        }
        if (idx.size() % 3 != 0)
          throw Error(ErrorKind::InvalidInput, path + ": " + where + ": index count is not a multiple of 3");
        for (size_t t = 0; t + 2 < idx.size(); t += 3) {
          if (flip) out.indices.insert(out.indices.end(), {base + idx[t], base + idx[t + 2], base + idx[t + 1]});
          else out.indices.insert(out.indices.end(), {base + idx[t], base + idx[t + 1], base + idx[t + 2]});
          out.triangleMaterial.push_back(material);
        }
      }
    }
    for (int c : node.children) visit(c, world, depth + 1);
  };
  if (!model.scenes.empty()) {
    int s = model.defaultScene >= 0 ? model.defaultScene : 0;
    if (size_t(s) >= model.scenes.size())
      throw Error(ErrorKind::InvalidInput, path + ": /scene: invalid scene index " + std::to_string(s));
    for (int n : model.scenes[size_t(s)].nodes) visit(n, glm::dmat4(1.0), 0);
  } else {
    for (size_t n = 0; n < model.nodes.size(); ++n) visit(int(n), glm::dmat4(1.0), 0);
  }
  if (hasNormals && normals.size() == out.positions.size()) out.normals = std::move(normals);
  return out;
}

std::vector<LibraryVersion> libraryVersions() { return {{"tinygltf", SDFKIT_TINYGLTF_VERSION}}; }

}  // namespace sdfkit::io
