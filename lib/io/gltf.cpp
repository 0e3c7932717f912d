// glTF 2.0 through tinygltf: one mesh, one primitive per material run, shared POSITION
// and NORMAL accessors (POSITION with min/max), uint32 indices, PBR metallic-roughness.
// The compact forms (quantize, compress, vertex colours: writeCompactGltf) build their buffer
// in memory; the default form streams it from the mesh arrays.
#include <meshoptimizer.h>
#include <tiny_gltf.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <functional>
#include <map>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <sstream>

#include "core/atomic_file.h"
#include "core/progress.h"
#include "core/error.h"
#include "io/mesh_file.h"

namespace sdfkit::io {

namespace {

/// Where a mesh's primitives find their indices and attributes.
struct PrimitiveLayout {
  int indexView;           // the one index view
  size_t indexStride;      // bytes per index: 2 or 4
  int normalAccessor;      // -1: none
  int colorAccessor;       // -1: none
};

/// One primitive per material run, each with its index accessor into the one index view; a
/// material is added the first time a run uses it. With vertex colours the base colour comes
/// from COLOR_0 (glTF multiplies the two), so the factor is white. Both writers use it.
tinygltf::Mesh materialPrimitives(tinygltf::Model& model, const mesh::Mesh& mesh,
                                  const std::vector<mesh::MaterialRun>& runs, const PrimitiveLayout& layout) {
  tinygltf::Mesh gm;
  gm.name = "sdf";
  std::vector<int> gltfMaterialOf(mesh.materials.size() + 1, -1);
  for (const mesh::MaterialRun& run : runs) {
    size_t mi = run.material >= 0 && size_t(run.material) < mesh.materials.size() ? size_t(run.material) : 0;
    if (gltfMaterialOf[mi] < 0) {
      const Material src = mesh.materials.empty() ? Material{"default"} : mesh.materials[mi];
      tinygltf::Material m;
      m.name = src.name;
      if (layout.colorAccessor >= 0) m.pbrMetallicRoughness.baseColorFactor = {1.0, 1.0, 1.0, 1.0};
      else m.pbrMetallicRoughness.baseColorFactor = {src.baseColor.x, src.baseColor.y, src.baseColor.z, 1.0};
      m.pbrMetallicRoughness.metallicFactor = src.metallic;
      m.pbrMetallicRoughness.roughnessFactor = src.roughness;
      gltfMaterialOf[mi] = int(model.materials.size());
      model.materials.push_back(m);
    }
    tinygltf::Accessor ia;
    ia.bufferView = layout.indexView;
    ia.byteOffset = run.firstTriangle * 3 * layout.indexStride;
    ia.componentType = layout.indexStride == 2 ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT : TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    ia.type = TINYGLTF_TYPE_SCALAR;
    ia.count = run.triangleCount * 3;
    model.accessors.push_back(ia);
    tinygltf::Primitive prim;
    prim.attributes["POSITION"] = 0;
    if (layout.normalAccessor >= 0) prim.attributes["NORMAL"] = layout.normalAccessor;
    if (layout.colorAccessor >= 0) prim.attributes["COLOR_0"] = layout.colorAccessor;
    prim.indices = int(model.accessors.size()) - 1;
    prim.material = gltfMaterialOf[mi];
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    gm.primitives.push_back(prim);
  }
  return gm;
}

/// The plain layout's views and accessors: positions (float32, with their bounds), normals when
/// written, then the index view. Returns the normal accessor (-1: none) and sets the index view.
int addPlainViews(tinygltf::Model& model, const mesh::Mesh& mesh, bool normals, int& indexView) {
  const size_t nv = mesh.positions.size();
  const size_t normalOffset = nv * 12;
  const size_t indexOffset = normalOffset + (normals ? nv * 12 : 0);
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
  indexView = int(model.bufferViews.size()) - 1;
  return normalAccessor;
}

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
  const size_t nv = mesh.positions.size();
  const bool normals = options.writeNormals && mesh.normals.size() == nv;
  *byteLength = nv * 12 * (normals ? 2 : 1) + mesh.indices.size() * 4;
  model.buffers.push_back(tinygltf::Buffer());
  int indexView = -1;
  const int normalAccessor = addPlainViews(model, mesh, normals, indexView);
  model.meshes.push_back(materialPrimitives(model, mesh, mesh::materialRuns(mesh), PrimitiveLayout{indexView, 4, normalAccessor, -1}));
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
  // Progress in the items of writeWork (io/mesh_file.h): vertices, normals, triangles.
  std::fwrite(mesh.positions.data(), sizeof(Vec3f), mesh.positions.size(), f);
  progressAdvance(mesh.positions.size());
  if (normals) std::fwrite(mesh.normals.data(), sizeof(Vec3f), mesh.normals.size(), f);
  if (normals) progressAdvance(mesh.normals.size());
  std::fwrite(mesh.indices.data(), sizeof(uint32_t), mesh.indices.size(), f);
  progressAdvance(mesh.triangleCount());
}

/// The total length of a GLB with a JSON chunk of jsonBytes and, when binBytes > 0, a BIN chunk
/// of binBytes (both padded to 4); refuses (exit 2) what its 32-bit lengths cannot hold.
uint32_t glbTotal(size_t jsonBytes, size_t binBytes, const std::string& path) {
  const uint64_t total64 = 12 + 8 + uint64_t(jsonBytes) + (binBytes ? 8 + uint64_t(binBytes) : 0);
  if (total64 > 0xFFFFFFFFull)
    throw Error(ErrorKind::InvalidInput,
                path + ": the mesh needs " + std::to_string(total64 >> 20) + " MiB, more than a .glb holds (its lengths are 32-bit, " +
                    "4 GiB at most): write .gltf (+ .bin), .ply or .stl, or tiles into a folder of parts (docs/scale-out.md)");
  return uint32_t(total64);
}

/// The GLB container (glTF 2.0 spec, section 4.4) up to the BIN bytes: the 12-byte header, the
/// JSON chunk and, when binBytes > 0, the BIN chunk's header; the caller writes the BIN bytes.
void writeGlbHead(std::FILE* f, uint32_t total, const std::string& json, size_t binBytes) {
  const uint32_t header[3] = {0x46546C67u, 2u, total};
  std::fwrite(header, 4, 3, f);
  const uint32_t jsonChunk[2] = {uint32_t(json.size()), 0x4E4F534Au};
  std::fwrite(jsonChunk, 4, 2, f);
  std::fwrite(json.data(), 1, json.size(), f);
  if (!binBytes) return;
  const uint32_t binChunk[2] = {uint32_t(binBytes), 0x004E4942u};
  std::fwrite(binChunk, 4, 2, f);
}

void writeWithStdio(const std::string& tmp, const std::string& path, const std::function<void(std::FILE*)>& body) {
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw Error(ErrorKind::Io, path + ": cannot open for writing");
  body(f);
  bool bad = std::ferror(f) != 0;
  if (std::fclose(f) != 0 || bad) throw Error(ErrorKind::Io, path + ": write failed (disk full?)");
}

}  // namespace

namespace {

// ---- compact glTF: KHR_mesh_quantization, EXT_meshopt_compression, COLOR_0 ----------------

/// One bufferView of the compact layout: its bytes (uncompressed), stride and element count.
struct CompactView {
  std::vector<unsigned char> bytes;
  size_t stride = 0;      ///< vertex attributes: the element size; indices: the index size
  size_t count = 0;       ///< elements (vertices or indices)
  bool indices = false;
};

void putPadded(std::vector<unsigned char>& out, const unsigned char* data, size_t n) {
  out.insert(out.end(), data, data + n);
  while (out.size() % 4) out.push_back(0);
}

int16_t snorm16(double v) { return int16_t(std::lround(std::clamp(v, -1.0, 1.0) * 32767.0)); }
int8_t snorm8(double v) { return int8_t(std::lround(std::clamp(v, -1.0, 1.0) * 127.0)); }

/// The int8 vector nearest in direction to unit n among the roundings of n * 127 (each
/// component rounded down or up): keeps the decoded length within the validator's unit tolerance.
std::array<int8_t, 3> octant8(const Vec3f& n) {
  std::array<int8_t, 3> best{snorm8(n.x), snorm8(n.y), snorm8(n.z)};
  double bestErr = 1e9;
  const double s[3] = {double(n.x) * 127.0, double(n.y) * 127.0, double(n.z) * 127.0};
  for (int mask = 0; mask < 8; ++mask) {
    double c[3];
    for (int k = 0; k < 3; ++k) c[k] = std::clamp((mask >> k & 1) ? std::ceil(s[k]) : std::floor(s[k]), -127.0, 127.0);
    const double len = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    if (len == 0) continue;
    // Unit-length error of the decoded vector, then the angle to n.
    const double lenErr = std::abs(len / 127.0 - 1.0);
    const double cosAngle = (c[0] * n.x + c[1] * n.y + c[2] * n.z) / len;
    const double err = lenErr + (1.0 - cosAngle);
    if (err < bestErr) {
      bestErr = err;
      best = {int8_t(c[0]), int8_t(c[1]), int8_t(c[2])};
    }
  }
  return best;
}

/// The vertex order of the compact layout: remap[old] is a vertex's new number (~0u when no
/// triangle uses it), indices the renumbered triangles.
struct CompactOrder {
  std::vector<uint32_t> indices;
  std::vector<unsigned int> remap;
  size_t vertexCount = 0;

  /// body(new index, old index) for every kept vertex, in the old order.
  template <class Body>
  void forVertices(Body&& body) const {
    for (size_t i = 0; i < remap.size(); ++i)
      if (remap[i] != ~0u) body(size_t(remap[i]), i);
  }
};

/// compress: the lossless reordering the codecs need to compress well (triangles per material
/// run in vertex-cache order, then vertices in first-use order, unused ones dropped); else the
/// mesh's own order.
CompactOrder compactOrder(const mesh::Mesh& input, const std::vector<mesh::MaterialRun>& runs, bool compress) {
  const size_t nv0 = input.positions.size();
  CompactOrder order;
  order.indices = input.indices;
  order.remap.resize(nv0);
  order.vertexCount = nv0;
  if (!compress) {
    for (size_t i = 0; i < nv0; ++i) order.remap[i] = unsigned(i);
    return order;
  }
  uint32_t* idx = order.indices.data();
  for (const mesh::MaterialRun& run : runs)
    meshopt_optimizeVertexCache(idx + run.firstTriangle * 3, idx + run.firstTriangle * 3, run.triangleCount * 3, nv0);
  order.vertexCount = meshopt_optimizeVertexFetchRemap(order.remap.data(), idx, order.indices.size(), nv0);
  meshopt_remapIndexBuffer(idx, idx, order.indices.size(), order.remap.data());
  return order;
}

/// KHR_mesh_quantization's frame: world = centerWorld + scale * decoded. The scale is uniform,
/// so the node transform is a similarity and the normals need no correction.
struct QuantFrame {
  Vec3 centerWorld;
  double scale = 1.0;
};

QuantFrame quantFrame(const mesh::Mesh& input) {
  const Aabb box = mesh::boundsOf(input);
  const Vec3 extent = box.max - box.min;
  QuantFrame frame;
  frame.centerWorld = (box.min + box.max) * 0.5;
  frame.scale = std::max({extent.x, extent.y, extent.z}) * 0.5;
  if (!(frame.scale > 0)) frame.scale = 1.0;
  return frame;
}

/// The bufferViews of the compact layout, in file order (POSITION, NORMAL, COLOR_0, indices),
/// with the index of each in `views` (-1: absent) and POSITION's accessor min/max.
struct CompactViews {
  std::vector<CompactView> views;
  int normal = -1, color = -1, index = -1;
  std::vector<double> positionMin, positionMax;
};

/// POSITION: int16 normalized in the quantization frame (min/max in the stored integers, as
/// glTF 2.0 section 3.6.2.5 has it), or float32 world coordinates.
void addPositionView(CompactViews& out, const mesh::Mesh& input, const CompactOrder& order, bool quantize,
                     const QuantFrame& frame) {
  CompactView pos;
  pos.count = order.vertexCount;
  pos.stride = quantize ? 8 : 12;
  pos.bytes.assign(pos.count * pos.stride, 0);
  if (quantize) {
    int16_t lo[3] = {32767, 32767, 32767}, hi[3] = {-32767, -32767, -32767};
    const Vec3& c = frame.centerWorld;
    order.forVertices([&](size_t to, size_t from) {
      const Vec3f& p = input.positions[from];
      int16_t q[4] = {snorm16((double(p.x) - c.x) / frame.scale), snorm16((double(p.y) - c.y) / frame.scale),
                      snorm16((double(p.z) - c.z) / frame.scale), 0};
      for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], q[k]), hi[k] = std::max(hi[k], q[k]);
      std::memcpy(pos.bytes.data() + to * 8, q, 8);
    });
    out.positionMin = {double(lo[0]), double(lo[1]), double(lo[2])};
    out.positionMax = {double(hi[0]), double(hi[1]), double(hi[2])};
  } else {
    Vec3f lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
    order.forVertices([&](size_t to, size_t from) {
      const Vec3f& p = input.positions[from];
      lo = glm::min(lo, p);
      hi = glm::max(hi, p);
      std::memcpy(pos.bytes.data() + to * 12, &p, 12);
    });
    out.positionMin = {lo.x, lo.y, lo.z};
    out.positionMax = {hi.x, hi.y, hi.z};
  }
  out.views.push_back(std::move(pos));
}

/// NORMAL: int8 normalized (the octant rounding nearest in direction, padded to 4 bytes) or float32.
void addNormalView(CompactViews& out, const mesh::Mesh& input, const CompactOrder& order, bool quantize) {
  CompactView nrm;
  nrm.count = order.vertexCount;
  nrm.stride = quantize ? 4 : 12;
  nrm.bytes.assign(nrm.count * nrm.stride, 0);
  order.forVertices([&](size_t to, size_t from) {
    const Vec3f& n = input.normals[from];
    if (quantize) {
      std::array<int8_t, 3> q = octant8(n);
      std::memcpy(nrm.bytes.data() + to * 4, q.data(), 3);
    } else {
      std::memcpy(nrm.bytes.data() + to * 12, &n, 12);
    }
  });
  out.normal = int(out.views.size());
  out.views.push_back(std::move(nrm));
}

/// COLOR_0: linear RGB as normalized uint8 (core glTF), padded to 4 bytes.
void addColorView(CompactViews& out, const mesh::Mesh& input, const CompactOrder& order) {
  CompactView col;
  col.count = order.vertexCount;
  col.stride = 4;
  col.bytes.assign(col.count * 4, 0);
  order.forVertices([&](size_t to, size_t from) {
    const Vec3f& c = input.colors[from];
    for (int k = 0; k < 3; ++k)
      col.bytes[to * 4 + size_t(k)] = (unsigned char)std::lround(std::clamp(double(c[k]), 0.0, 1.0) * 255.0);
    col.bytes[to * 4 + 3] = 255;
  });
  out.color = int(out.views.size());
  out.views.push_back(std::move(col));
}

/// The indices: uint16 when every vertex number fits, else uint32.
void addIndexView(CompactViews& out, const CompactOrder& order) {
  CompactView idx;
  idx.indices = true;
  idx.count = order.indices.size();
  idx.stride = order.vertexCount <= 65535 ? 2 : 4;
  idx.bytes.resize(idx.count * idx.stride);
  if (idx.stride == 2) {
    for (size_t i = 0; i < idx.count; ++i) {
      const uint16_t v = uint16_t(order.indices[i]);
      std::memcpy(idx.bytes.data() + i * 2, &v, 2);
    }
  } else {
    std::memcpy(idx.bytes.data(), order.indices.data(), idx.count * 4);
  }
  out.index = int(out.views.size());
  out.views.push_back(std::move(idx));
}

/// Buffer 0 holds what the file stores: the views themselves, or their meshopt encodings (then
/// buffer 1 is the fallback buffer of the decoded size, without data). `stored[v]` and
/// `decoded[v]` are view v's (offset, length) in buffer 0 and in the fallback buffer.
struct StoredViews {
  std::vector<unsigned char> bytes;
  std::vector<std::pair<size_t, size_t>> stored, decoded;
  size_t decodedSize = 0;
};

StoredViews storeViews(const std::vector<CompactView>& views, const CompactOrder& order, bool compress,
                       const std::string& path) {
  StoredViews out;
  out.stored.resize(views.size());
  out.decoded.resize(views.size());
  for (size_t v = 0; v < views.size(); ++v) {
    const CompactView& view = views[v];
    out.decoded[v] = {out.decodedSize, view.bytes.size()};
    out.decodedSize += (view.bytes.size() + 3) / 4 * 4;
    const size_t at = out.bytes.size();
    if (!compress) {
      putPadded(out.bytes, view.bytes.data(), view.bytes.size());
      out.stored[v] = {at, view.bytes.size()};
      continue;
    }
    std::vector<unsigned char> enc;
    if (view.indices) {
      enc.resize(meshopt_encodeIndexBufferBound(view.count, order.vertexCount));
      enc.resize(meshopt_encodeIndexBuffer(enc.data(), enc.size(), order.indices.data(), view.count));
    } else {
      enc.resize(meshopt_encodeVertexBufferBound(view.count, view.stride));
      enc.resize(meshopt_encodeVertexBuffer(enc.data(), enc.size(), view.bytes.data(), view.count, view.stride));
    }
    if (enc.empty()) throw Error(ErrorKind::Internal, path + ": meshoptimizer failed to encode a buffer view");
    putPadded(out.bytes, enc.data(), enc.size());
    out.stored[v] = {at, enc.size()};
  }
  return out;
}

/// The buffers, bufferViews and vertex accessors (POSITION first, then NORMAL and COLOR_0);
/// returns the accessor numbers of NORMAL and COLOR_0 (-1: absent).
std::pair<int, int> addCompactAccessors(tinygltf::Model& model, const CompactViews& cv, const StoredViews& sv,
                                        size_t vertexCount, const WriteOptions& options) {
  model.buffers.emplace_back();
  if (options.compress) model.buffers.emplace_back();
  for (size_t v = 0; v < cv.views.size(); ++v) {
    tinygltf::BufferView bv;
    bv.buffer = options.compress ? 1 : 0;
    bv.byteOffset = options.compress ? sv.decoded[v].first : sv.stored[v].first;
    bv.byteLength = sv.decoded[v].second;
    if (!cv.views[v].indices) bv.byteStride = cv.views[v].stride;
    bv.target = cv.views[v].indices ? TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER : TINYGLTF_TARGET_ARRAY_BUFFER;
    model.bufferViews.push_back(bv);
  }
  tinygltf::Accessor pacc;
  pacc.bufferView = 0;
  pacc.type = TINYGLTF_TYPE_VEC3;
  pacc.count = vertexCount;
  pacc.componentType = options.quantize ? TINYGLTF_COMPONENT_TYPE_SHORT : TINYGLTF_COMPONENT_TYPE_FLOAT;
  pacc.normalized = options.quantize;
  pacc.minValues = cv.positionMin;
  pacc.maxValues = cv.positionMax;
  model.accessors.push_back(pacc);
  auto addVec3 = [&](int view, int componentType, bool normalized) {
    if (view < 0) return -1;
    tinygltf::Accessor a;
    a.bufferView = view;
    a.type = TINYGLTF_TYPE_VEC3;
    a.count = vertexCount;
    a.componentType = componentType;
    a.normalized = normalized;
    model.accessors.push_back(a);
    return int(model.accessors.size()) - 1;
  };
  const int normal = addVec3(cv.normal, options.quantize ? TINYGLTF_COMPONENT_TYPE_BYTE : TINYGLTF_COMPONENT_TYPE_FLOAT,
                             options.quantize);
  const int color = addVec3(cv.color, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, true);
  return {normal, color};
}

tinygltf::Mesh compactPrimitives(tinygltf::Model& model, const mesh::Mesh& input,
                                 const std::vector<mesh::MaterialRun>& runs, const CompactViews& cv, int normalAccessor,
                                 int colorAccessor) {
  return materialPrimitives(model, input, runs,
                            PrimitiveLayout{cv.index, cv.views[size_t(cv.index)].stride, normalAccessor, colorAccessor});
}

/// The whole compact model: buffers, views, accessors, materials, the mesh, and one node that
/// (when quantized) restores world units: world = translation + scale * decoded.
tinygltf::Model compactModel(const mesh::Mesh& input, const std::vector<mesh::MaterialRun>& runs,
                             const CompactViews& cv, const StoredViews& sv, size_t vertexCount,
                             const WriteOptions& options, const QuantFrame& frame) {
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = options.generator;
  const auto [normalAccessor, colorAccessor] = addCompactAccessors(model, cv, sv, vertexCount, options);
  model.meshes.push_back(compactPrimitives(model, input, runs, cv, normalAccessor, colorAccessor));
  tinygltf::Node node;
  node.mesh = 0;
  node.name = "sdf";
  if (options.quantize) {
    node.translation = {frame.centerWorld.x, frame.centerWorld.y, frame.centerWorld.z};
    node.scale = {frame.scale, frame.scale, frame.scale};
  }
  model.nodes.push_back(node);
  tinygltf::Scene scene;
  scene.name = "sdfkit";
  scene.nodes.push_back(0);
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  return model;
}

/// Adds what tinygltf does not write: the required extensions and, with compression, the
/// fallback buffer (the decoded size, no data: the extension is required, so no loader reads
/// it; glTF requires one for EXT_meshopt_compression) and each view's meshopt object.
void addCompactExtensions(nlohmann::ordered_json& doc, const std::vector<CompactView>& views, const StoredViews& sv,
                          const WriteOptions& options) {
  std::vector<std::string> required;
  if (options.quantize) required.push_back("KHR_mesh_quantization");
  if (options.compress) {
    required.push_back("EXT_meshopt_compression");
    doc["buffers"][1] = {{"byteLength", sv.decodedSize},
                         {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}};
    for (size_t v = 0; v < views.size(); ++v) {
      nlohmann::ordered_json ext = {{"buffer", 0},
                                    {"byteOffset", sv.stored[v].first},
                                    {"byteLength", sv.stored[v].second},
                                    {"byteStride", views[v].stride},
                                    {"count", views[v].count},
                                    {"mode", views[v].indices ? "TRIANGLES" : "ATTRIBUTES"}};
      doc["bufferViews"][v]["extensions"]["EXT_meshopt_compression"] = ext;
    }
  }
  if (!required.empty()) {
    doc["extensionsUsed"] = required;
    doc["extensionsRequired"] = required;
  }
}

/// A .gltf document and its .bin, atomically together: both complete before either is renamed,
/// the document that names the .bin last.
template <class BinBody>
void writeGltfAndBin(const std::string& path, const std::string& document, const std::string& binPath, BinBody bin) {
  writeFilesAtomically({binPath, path}, [&](const std::vector<std::string>& tmp) {
    writeWithStdio(tmp[0], binPath, bin);
    writeWithStdio(tmp[1], path, [&](std::FILE* f) { std::fwrite(document.data(), 1, document.size(), f); });
  });
}

/// A GLB of the document and the stored buffer, to `memory` when given, else atomically to path.
void writeCompactGlb(const nlohmann::ordered_json& doc, const std::vector<unsigned char>& stored,
                     const std::string& path, std::FILE* memory) {
  std::string json = doc.dump();
  while (json.size() % 4) json.push_back(' ');
  const uint32_t total = glbTotal(json.size(), stored.size(), path);  // stored holds POSITION: never empty
  auto body = [&](std::FILE* f) {
    writeGlbHead(f, total, json, stored.size());
    std::fwrite(stored.data(), 1, stored.size(), f);
  };
  if (memory) body(memory);
  else writeFileAtomically(path, [&](const std::string& tmp) { writeWithStdio(tmp, path, body); });
}

}  // namespace

static void writeGltfTo(const mesh::Mesh& mesh, const std::string& path, bool binary, const WriteOptions& options,
                        std::FILE* memory);

/// memory: write the GLB there instead of to path (glbBytes).
static void writeCompactGltf(const mesh::Mesh& input, const std::string& path, bool binary, const WriteOptions& options,
                             std::FILE* memory) {
  const size_t nv0 = input.positions.size();
  if (input.triangleCount() == 0 || nv0 == 0) {
    WriteOptions plain = options;
    plain.quantize = plain.compress = plain.vertexColors = false;
    writeGltfTo(input, path, binary, plain, memory);
    return;
  }
  // Material runs (the mesh arrives sorted by material, as writeMesh sorts it).
  const std::vector<mesh::MaterialRun> runs = mesh::materialRuns(input);
  const CompactOrder order = compactOrder(input, runs, options.compress);
  const QuantFrame frame = quantFrame(input);
  CompactViews cv;
  addPositionView(cv, input, order, options.quantize, frame);
  if (options.writeNormals && input.normals.size() == nv0) addNormalView(cv, input, order, options.quantize);
  if (options.vertexColors && input.colors.size() == nv0) addColorView(cv, input, order);
  addIndexView(cv, order);
  const StoredViews sv = storeViews(cv.views, order, options.compress, path);
  // The encoding is the work here: all of writeWork's items at once (the bar is clamped).
  progressAdvance(2 * uint64_t(nv0) + input.triangleCount());

  // The document: tinygltf's model, then the extension objects added to its JSON.
  tinygltf::Model model = compactModel(input, runs, cv, sv, order.vertexCount, options, frame);
  std::filesystem::path p(path);
  const std::string binName = p.stem().string() + ".bin";
  nlohmann::ordered_json doc = documentWithoutBufferBytes(model, sv.bytes.size(), binary ? "" : binName, path);
  addCompactExtensions(doc, cv.views, sv, options);
  if (binary) {
    writeCompactGlb(doc, sv.bytes, path, memory);
    return;
  }
  std::string binPath = (p.has_parent_path() ? (p.parent_path() / binName) : std::filesystem::path(binName)).string();
  writeGltfAndBin(path, doc.dump(2) + "\n", binPath,
                  [&](std::FILE* f) { std::fwrite(sv.bytes.data(), 1, sv.bytes.size(), f); });
}

void writeGltf(const mesh::Mesh& mesh, const std::string& path, bool binary, const WriteOptions& options) {
  writeGltfTo(mesh, path, binary, options, nullptr);
}

std::string glbBytes(const mesh::Mesh& mesh, const WriteOptions& options) {
  char* data = nullptr;
  size_t size = 0;
  std::FILE* f = open_memstream(&data, &size);
  if (!f) throw Error(ErrorKind::Internal, "glTF in memory: open_memstream failed");
  try {
    writeGltfTo(mesh, "(memory)", true, options, f);
  } catch (...) {
    std::fclose(f);
    std::free(data);
    throw;
  }
  std::fclose(f);
  std::string out(data, size);
  std::free(data);
  return out;
}

static void writeGltfTo(const mesh::Mesh& mesh, const std::string& path, bool binary, const WriteOptions& options,
                        std::FILE* memory) {
  if (options.quantize || options.compress || options.vertexColors) {
    writeCompactGltf(mesh, path, binary, options, memory);
    return;
  }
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
    const uint32_t total = glbTotal(json.size(), byteLength ? binPadded : 0, path);
    auto body = [&](std::FILE* f) {
      writeGlbHead(f, total, json, byteLength ? binPadded : 0);
      if (byteLength) {
        writeBufferBytes(f, mesh, normals);
        const char zeros[4] = {0, 0, 0, 0};
        std::fwrite(zeros, 1, binPadded - byteLength, f);
      }
    };
    if (memory) body(memory);
    else writeFileAtomically(path, [&](const std::string& tmp) { writeWithStdio(tmp, path, body); });
    return;
  }
  // .gltf + .bin: the .bin first, then the document that points at it.
  std::filesystem::path p(path);
  std::string binName = p.stem().string() + ".bin";
  nlohmann::ordered_json doc = documentWithoutBufferBytes(model, byteLength, binName, path);
  if (!byteLength) {
    writeBytesAtomically(path, doc.dump(2) + "\n");
    return;
  }
  std::string binPath = (p.has_parent_path() ? (p.parent_path() / binName) : std::filesystem::path(binName)).string();
  writeGltfAndBin(path, doc.dump(2) + "\n", binPath, [&](std::FILE* f) { writeBufferBytes(f, mesh, normals); });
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
    const double v = raw(i, c);
    if (!acc.normalized) return v;
    // Normalized integers (KHR_mesh_quantization, COLOR_0): glTF 2.0 section 3.11.
    switch (acc.componentType) {
      case TINYGLTF_COMPONENT_TYPE_SHORT: return std::max(v / 32767.0, -1.0);
      case TINYGLTF_COMPONENT_TYPE_BYTE: return std::max(v / 127.0, -1.0);
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return v / 65535.0;
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return v / 255.0;
      default: return v;
    }
  }
  double raw(size_t i, int c) const {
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


[[noreturn]] void failAt(const std::string& path, const std::string& where, const std::string& what) {
  throw Error(ErrorKind::InvalidInput, path + ": " + where + ": " + what);
}

/// A .glb's JSON chunk and BIN chunk (empty when it has none), or a .gltf's whole text as JSON.
/// False when a .glb's header or JSON chunk is broken (tinygltf then reports it).
bool splitGltfContainer(const std::vector<unsigned char>& file, bool binary, std::string& jsonText,
                        std::vector<unsigned char>& bin) {
  if (!binary) {
    jsonText.assign(file.begin(), file.end());
    return true;
  }
  auto u32 = [&](size_t at) {
    uint32_t v = 0;
    std::memcpy(&v, file.data() + at, 4);
    return v;
  };
  if (file.size() < 20 || u32(0) != 0x46546C67u) return false;
  const size_t jsonLength = u32(12);
  if (u32(16) != 0x4E4F534Au || 20 + jsonLength > file.size()) return false;
  jsonText.assign(reinterpret_cast<const char*>(file.data()) + 20, jsonLength);
  const size_t binAt = 20 + (jsonLength + 3) / 4 * 4;
  if (binAt + 8 <= file.size() && u32(binAt + 4) == 0x004E4942u) {
    const size_t binLength = std::min<size_t>(u32(binAt), file.size() - binAt - 8);
    bin.assign(file.begin() + long(binAt + 8), file.begin() + long(binAt + 8 + binLength));
  }
  return true;
}

/// The data of every buffer that has some (the GLB chunk, or its .bin file).
std::vector<std::vector<unsigned char>> gltfBufferData(const nlohmann::json& doc, const std::string& path, bool binary,
                                                       const std::vector<unsigned char>& bin) {
  std::vector<std::vector<unsigned char>> buffers;
  const auto& jbuffers = doc.value("buffers", nlohmann::json::array());
  for (size_t b = 0; b < jbuffers.size(); ++b) {
    const auto& jb = jbuffers[b];
    std::vector<unsigned char> data;
    if (jb.contains("uri") && jb["uri"].is_string()) {
      const std::string uri = jb["uri"];
      if (uri.rfind("data:", 0) == 0) failAt(path, "/buffers/" + std::to_string(b), "data: URIs are not read with EXT_meshopt_compression");
      std::filesystem::path bp = std::filesystem::path(path).parent_path() / uri;
      std::ifstream bf(bp, std::ios::binary);
      if (!bf) failAt(path, "/buffers/" + std::to_string(b), "cannot read " + bp.string());
      data.assign(std::istreambuf_iterator<char>(bf), std::istreambuf_iterator<char>());
    } else if (b == 0 && binary) {
      data = bin;
    }
    buffers.push_back(std::move(data));
  }
  return buffers;
}

/// Appends one compressed bufferView's bytes, decoded, to `out` (at `at`) and removes the
/// extension from the view. The extension's own rules are checked first: meshoptimizer's
/// decoders assert them (an abort, not an error).
void decodeMeshoptView(nlohmann::json& view, const std::vector<std::vector<unsigned char>>& buffers, const std::string& path,
                       const std::string& where, size_t at, std::vector<unsigned char>& out) {
  const auto& ext = view["extensions"]["EXT_meshopt_compression"];
  const size_t b = ext.value("buffer", size_t(0)), off = ext.value("byteOffset", size_t(0));
  const size_t len = ext.value("byteLength", size_t(0)), stride = ext.value("byteStride", size_t(0));
  const size_t count = ext.value("count", size_t(0));
  const std::string mode = ext.value("mode", std::string());
  if (b >= buffers.size() || off > buffers[b].size() || len > buffers[b].size() - off)
    failAt(path, where, "EXT_meshopt_compression data lies outside its buffer");
  if (stride == 0 || stride > 256 || count > (size_t(1) << 32) / stride)
    failAt(path, where, "EXT_meshopt_compression: bad byteStride or count");
  if (ext.value("filter", std::string("NONE")) != "NONE")
    failAt(path, where, "EXT_meshopt_compression filters are not supported by this reader");
  if (mode == "ATTRIBUTES" && stride % 4 != 0)
    failAt(path, where, "EXT_meshopt_compression: ATTRIBUTES need a byteStride divisible by 4, got " + std::to_string(stride));
  if ((mode == "TRIANGLES" || mode == "INDICES") && stride != 2 && stride != 4)
    failAt(path, where, "EXT_meshopt_compression: " + mode + " need a byteStride of 2 or 4, got " + std::to_string(stride));
  if (mode == "TRIANGLES" && count % 3 != 0)
    failAt(path, where, "EXT_meshopt_compression: TRIANGLES need a count divisible by 3, got " + std::to_string(count));
  out.resize(at + count * stride);
  const unsigned char* src = buffers[b].data() + off;
  int rc = -1;
  if (mode == "ATTRIBUTES") rc = meshopt_decodeVertexBuffer(out.data() + at, count, stride, src, len);
  else if (mode == "TRIANGLES") rc = meshopt_decodeIndexBuffer(out.data() + at, count, stride, src, len);
  else if (mode == "INDICES") rc = meshopt_decodeIndexSequence(out.data() + at, count, stride, src, len);
  else failAt(path, where, "EXT_meshopt_compression: unknown mode '" + mode + "'");
  if (rc != 0) failAt(path, where, "EXT_meshopt_compression data does not decode");
  view["extensions"].erase("EXT_meshopt_compression");
  if (view["extensions"].empty()) view.erase("extensions");
}

/// A GLB in memory: the document (4-byte padded with blanks) and one BIN chunk.
void assembleGlb(const nlohmann::json& doc, const std::vector<unsigned char>& bin, std::vector<unsigned char>* glb) {
  std::string json = doc.dump();
  while (json.size() % 4) json.push_back(' ');
  glb->clear();
  auto put = [&](uint32_t v) { glb->insert(glb->end(), reinterpret_cast<unsigned char*>(&v), reinterpret_cast<unsigned char*>(&v) + 4); };
  put(0x46546C67u);
  put(2u);
  put(uint32_t(12 + 8 + json.size() + 8 + bin.size()));
  put(uint32_t(json.size()));
  put(0x4E4F534Au);
  glb->insert(glb->end(), json.begin(), json.end());
  put(uint32_t(bin.size()));
  put(0x004E4942u);
  glb->insert(glb->end(), bin.begin(), bin.end());
}

/// EXT_meshopt_compression (docs/output.md): a file using it is rewritten in memory into a
/// plain GLB (every compressed bufferView decoded by meshoptimizer into one buffer) before
/// tinygltf reads it. Returns false when the file does not use the extension.
bool decodeMeshopt(const std::string& path, bool binary, std::vector<unsigned char>* glb) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  const std::vector<unsigned char> file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string jsonText;
  std::vector<unsigned char> bin;
  if (!splitGltfContainer(file, binary, jsonText, bin)) return false;  // tinygltf reports it
  nlohmann::json doc = nlohmann::json::parse(jsonText, nullptr, false);
  if (doc.is_discarded() || !doc.is_object() || !doc.contains("extensionsUsed") || !doc["extensionsUsed"].is_array())
    return false;
  bool uses = false;
  for (const auto& e : doc["extensionsUsed"])
    if (e == "EXT_meshopt_compression") uses = true;
  if (!uses) return false;
  const std::vector<std::vector<unsigned char>> buffers = gltfBufferData(doc, path, binary, bin);
  // One new buffer: each bufferView's bytes, decoded where compressed, 4-byte aligned.
  std::vector<unsigned char> out;
  auto& views = doc["bufferViews"];
  for (size_t v = 0; views.is_array() && v < views.size(); ++v) {
    auto& view = views[v];
    const std::string where = "/bufferViews/" + std::to_string(v);
    while (out.size() % 4) out.push_back(0);
    const size_t at = out.size();
    if (view.contains("extensions") && view["extensions"].contains("EXT_meshopt_compression")) {
      decodeMeshoptView(view, buffers, path, where, at, out);
    } else {
      const size_t b = view.value("buffer", size_t(0)), off = view.value("byteOffset", size_t(0));
      const size_t len = view.value("byteLength", size_t(0));
      if (b >= buffers.size() || off > buffers[b].size() || len > buffers[b].size() - off)
        failAt(path, where, "bufferView lies outside its buffer");
      out.insert(out.end(), buffers[b].begin() + long(off), buffers[b].begin() + long(off + len));
    }
    view["buffer"] = 0;
    view["byteOffset"] = at;
    view["byteLength"] = out.size() - at;
  }
  while (out.size() % 4) out.push_back(0);
  doc["buffers"] = nlohmann::json::array({{{"byteLength", out.size()}}});
  for (const char* list : {"extensionsUsed", "extensionsRequired"}) {
    if (!doc.contains(list)) continue;
    nlohmann::json kept = nlohmann::json::array();
    for (const auto& e : doc[list])
      if (e != "EXT_meshopt_compression") kept.push_back(e);
    doc[list] = kept;
  }
  assembleGlb(doc, out, glb);
  return true;
}

/// tinygltf's model of a .glb or .gltf (meshopt-compressed views decoded first); a file it
/// cannot read is Error(InvalidInput) with the first line of tinygltf's message.
tinygltf::Model loadGltfModel(const std::string& path) {
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  bool binary = meshFormatFromPath(path) == MeshFormat::Glb;
  std::vector<unsigned char> decoded;
  bool ok = decodeMeshopt(path, binary, &decoded)
                ? loader.LoadBinaryFromMemory(&model, &err, &warn, decoded.data(), unsigned(decoded.size()),
                                              std::filesystem::path(path).parent_path().string())
                : binary ? loader.LoadBinaryFromFile(&model, &err, &warn, path)
                         : loader.LoadASCIIFromFile(&model, &err, &warn, path);
  if (!ok) {
    // tinygltf's text may hold several lines and a JSON library's prefix; keep its first line.
    std::string what = err.empty() ? warn : err;
    what = what.substr(0, what.find('\n'));
    if (what.rfind("[json.exception.", 0) == 0 && what.find("] ") != std::string::npos) what = what.substr(what.find("] ") + 2);
    if (what.size() > 300) what = what.substr(0, 300) + "...";
    throw Error(ErrorKind::InvalidInput, path + ": not a readable glTF file: " + what);
  }
  return model;
}

/// The triangles of a glTF scene in world space: every node of the default scene (else every
/// node), its primitives' positions (and normals, colours where every primitive has them)
/// transformed by the node's world matrix, one material per primitive (0: none, else the glTF
/// material's index + 1).
class GltfMeshReader {
 public:
  GltfMeshReader(const std::string& path, const tinygltf::Model& model) : path_(path), model_(model) {}

  mesh::Mesh read() {
    out_.materials.push_back(Material{"default"});
    for (const auto& m : model_.materials) {
      Material mat;
      mat.name = m.name;
      const auto& f = m.pbrMetallicRoughness.baseColorFactor;
      if (f.size() >= 3) mat.baseColor = Vec3(f[0], f[1], f[2]);
      mat.metallic = m.pbrMetallicRoughness.metallicFactor;
      mat.roughness = m.pbrMetallicRoughness.roughnessFactor;
      out_.materials.push_back(mat);
    }
    if (!model_.scenes.empty()) {
      int s = model_.defaultScene >= 0 ? model_.defaultScene : 0;
      if (size_t(s) >= model_.scenes.size())
        throw Error(ErrorKind::InvalidInput, path_ + ": /scene: invalid scene index " + std::to_string(s));
      for (int n : model_.scenes[size_t(s)].nodes) visit(n, glm::dmat4(1.0), 0);
    } else {
      for (size_t n = 0; n < model_.nodes.size(); ++n) visit(int(n), glm::dmat4(1.0), 0);
    }
    if (hasNormals_ && normals_.size() == out_.positions.size()) out_.normals = std::move(normals_);
    if (hasColors_ && colors_.size() == out_.positions.size()) out_.colors = std::move(colors_);
    return std::move(out_);
  }

 private:
  /// A node's transform, for its positions and (inverse transpose) its normals.
  struct NodeFrame {
    int node;
    glm::dmat4 world;
    glm::dmat3 normalMat;
    bool identity;  ///< normalMat is the identity
  };

  const tinygltf::Accessor& accessor(int index, const std::string& where) const {
    if (index < 0 || size_t(index) >= model_.accessors.size())
      throw Error(ErrorKind::InvalidInput, path_ + ": " + where + ": invalid accessor index " + std::to_string(index));
    return model_.accessors[size_t(index)];
  }

  void visit(int ni, const glm::dmat4& parent, int depth) {
    if (ni < 0 || size_t(ni) >= model_.nodes.size() || depth > 64)
      throw Error(ErrorKind::InvalidInput, path_ + ": /nodes/" + std::to_string(ni) + ": invalid node reference");
    const auto& node = model_.nodes[size_t(ni)];
    NodeFrame nf;
    nf.node = ni;
    nf.world = parent * localMatrix(node);
    nf.normalMat = glm::transpose(glm::inverse(glm::dmat3(nf.world)));
    nf.identity = nf.normalMat == glm::dmat3(1.0);
    if (node.mesh >= 0) {
      if (size_t(node.mesh) >= model_.meshes.size())
        throw Error(ErrorKind::InvalidInput, path_ + ": /nodes/" + std::to_string(ni) + "/mesh: invalid mesh index");
      const auto& gm = model_.meshes[size_t(node.mesh)];
      for (size_t pi = 0; pi < gm.primitives.size(); ++pi)
        addPrimitive(nf, gm.primitives[pi], "/meshes/" + std::to_string(node.mesh) + "/primitives/" + std::to_string(pi));
    }
    for (int c : node.children) visit(c, nf.world, depth + 1);
  }

  void addPrimitive(const NodeFrame& nf, const tinygltf::Primitive& prim, const std::string& where) {
    if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1) return;  // points and lines carry no surface
    auto it = prim.attributes.find("POSITION");
    if (it == prim.attributes.end())
      throw Error(ErrorKind::InvalidInput, path_ + ": " + where + ": primitive has no POSITION attribute");
    const auto& pacc = accessor(it->second, where + "/attributes/POSITION");
    // Primitives of one mesh instance often share POSITION/NORMAL accessors: load each
    // (node, POSITION accessor) once and let the primitives index into it.
    auto key = std::make_pair(nf.node, it->second);
    auto found = loadedBase_.find(key);
    const uint32_t base = found != loadedBase_.end() ? found->second : uint32_t(out_.positions.size());
    if (found == loadedBase_.end()) {
      loadedBase_.emplace(key, base);
      addVertices(nf, prim, pacc, where);
    }
    if (prim.material >= 0 && size_t(prim.material) >= model_.materials.size())
      throw Error(ErrorKind::InvalidInput, path_ + ": " + where + "/material: invalid material index");
    const int32_t material = prim.material >= 0 ? prim.material + 1 : 0;
    bool flip = glm::determinant(glm::dmat3(nf.world)) < 0;
    const std::vector<uint32_t> idx = primitiveIndices(prim, pacc, where);
    for (size_t t = 0; t + 2 < idx.size(); t += 3) {
      if (flip) out_.indices.insert(out_.indices.end(), {base + idx[t], base + idx[t + 2], base + idx[t + 1]});
      else out_.indices.insert(out_.indices.end(), {base + idx[t], base + idx[t + 1], base + idx[t + 2]});
      out_.triangleMaterial.push_back(material);
    }
  }

  /// The primitive's positions in world space, and its normals and colours (or the note that
  /// some primitive has none).
  void addVertices(const NodeFrame& nf, const tinygltf::Primitive& prim, const tinygltf::Accessor& pacc, const std::string& where) {
    AccessorView pv(model_, pacc, path_, where + "/attributes/POSITION");
    if (pv.components != 3) throw Error(ErrorKind::InvalidInput, path_ + ": " + where + ": POSITION must be VEC3");
    for (size_t i = 0; i < pacc.count; ++i) {
      glm::dvec4 p = nf.world * glm::dvec4(pv.get(i, 0), pv.get(i, 1), pv.get(i, 2), 1.0);
      out_.positions.emplace_back(float(p.x), float(p.y), float(p.z));
    }
    auto nit = prim.attributes.find("NORMAL");
    if (nit != prim.attributes.end()) {
      const auto& nacc = accessor(nit->second, where + "/attributes/NORMAL");
      AccessorView nv(model_, nacc, path_, where + "/attributes/NORMAL");
      if (nacc.count != pacc.count)
        throw Error(ErrorKind::InvalidInput, path_ + ": " + where + ": NORMAL and POSITION counts differ");
      for (size_t i = 0; i < nacc.count; ++i) {
        const Vec3 stored(nv.get(i, 0), nv.get(i, 1), nv.get(i, 2));
        Vec3 n = nf.normalMat * stored;
        double l = glm::length(n);
        // Unit normals under an identity transform are kept bit for bit (tile parts merge
        // into the bytes of the in-memory merge); others are renormalised.
        if (nf.identity && std::abs(l - 1.0) < 1e-6) normals_.push_back(Vec3f(stored));
        else normals_.push_back(l > 0 ? Vec3f(n / l) : Vec3f(0, 1, 0));
      }
    } else {
      hasNormals_ = false;
    }
    auto cit = prim.attributes.find("COLOR_0");
    if (cit != prim.attributes.end()) {
      const auto& cacc = accessor(cit->second, where + "/attributes/COLOR_0");
      AccessorView cv(model_, cacc, path_, where + "/attributes/COLOR_0");
      if (cacc.count != pacc.count || cv.components < 3)
        throw Error(ErrorKind::InvalidInput, path_ + ": " + where + ": COLOR_0 must be VEC3 or VEC4, one per POSITION");
      for (size_t i = 0; i < cacc.count; ++i) colors_.emplace_back(float(cv.get(i, 0)), float(cv.get(i, 1)), float(cv.get(i, 2)));
    } else {
      hasColors_ = false;
    }
  }

  /// The primitive's vertex numbers (its own, before the base), three per triangle.
  std::vector<uint32_t> primitiveIndices(const tinygltf::Primitive& prim, const tinygltf::Accessor& pacc,
                                         const std::string& where) const {
    std::vector<uint32_t> idx;
    if (prim.indices >= 0) {
      const auto& iacc = accessor(prim.indices, where + "/indices");
      AccessorView iv(model_, iacc, path_, where + "/indices");
      for (size_t i = 0; i < iacc.count; ++i) {
        double v = iv.get(i, 0);
        if (!(v >= 0.0) || v != std::floor(v))  // float or signed index accessors
          throw Error(ErrorKind::InvalidInput, path_ + ": " + where + "/indices: index " + std::to_string(v) +
                                                   " is not a vertex number");
        if (v >= double(pacc.count))
          throw Error(ErrorKind::InvalidInput, path_ + ": " + where + "/indices: index " +
                                                   std::to_string(v) + " out of range");
        idx.push_back(uint32_t(v));
      }
    } else {
      for (size_t i = 0; i < pacc.count; ++i) idx.push_back(uint32_t(i));
    }
    if (idx.size() % 3 != 0)
      throw Error(ErrorKind::InvalidInput, path_ + ": " + where + ": index count is not a multiple of 3");
    return idx;
  }

  const std::string& path_;
  const tinygltf::Model& model_;
  mesh::Mesh out_;
  bool hasNormals_ = true, hasColors_ = true;
  std::vector<Vec3f> normals_, colors_;
  std::map<std::pair<int, int>, uint32_t> loadedBase_;
};

}  // namespace

mesh::Mesh readGltf(const std::string& path) {
  const tinygltf::Model model = loadGltfModel(path);
  return GltfMeshReader(path, model).read();
}

std::vector<LibraryVersion> libraryVersions() {
  return {{"tinygltf", SDFKIT_TINYGLTF_VERSION},
          {"meshoptimizer", std::to_string(MESHOPTIMIZER_VERSION / 1000) + "." + std::to_string(MESHOPTIMIZER_VERSION % 1000 / 10)}};
}

}  // namespace sdfkit::io
