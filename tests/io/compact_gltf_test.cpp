// Compact glTF (io::WriteOptions quantize / compress / vertexColors): read back through
// tinygltf (the document) and through readMesh (meshoptimizer's decoder), compared with the
// mesh that was written.
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <tuple>

#include "core/error.h"
#include "eval/program.h"
#include "grid/level_set.h"
#include "io/mesh_file.h"
#include "mesh/vdb_mesher.h"
#include "sdf/scene.h"
#include "test_util.h"

using namespace sdfkit;

namespace {

mesh::Mesh sceneMesh() {
  static mesh::Mesh cached;
  if (cached.positions.empty()) {
    sdf::Scene scene = sdf::loadSceneFile(test::scenePath("materials.json"));
    auto p = eval::compile(scene);
    grid::SampleOptions opt = grid::sampleOptionsFor(p, scene.bounds, std::nullopt, 64);
    mesh::VdbMeshOptions mo;
    mo.materials = scene.materials;
    cached = mesh::meshVdb(grid::sample(p, opt), &p, mo);
    mesh::sortByMaterial(cached);
  }
  return cached;
}

tinygltf::Model loadModel(const std::string& path) {
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  EXPECT_TRUE(loader.LoadBinaryFromFile(&model, &err, &warn, path)) << err;
  return model;
}

using Tri = std::tuple<int32_t, std::array<float, 9>>;
/// Triangles as (material, corner positions), each rotated to start at its smallest corner
/// (orientation kept), sorted: equal lists mean the same surface whatever the vertex order.
std::vector<Tri> triangleSet(const mesh::Mesh& m) {
  std::vector<Tri> out;
  for (size_t t = 0; t < m.triangleCount(); ++t) {
    std::array<std::array<float, 3>, 3> c;
    for (int k = 0; k < 3; ++k) {
      const Vec3f& p = m.positions[m.indices[t * 3 + size_t(k)]];
      c[size_t(k)] = {p.x, p.y, p.z};
    }
    const size_t first = size_t(std::min_element(c.begin(), c.end()) - c.begin());
    std::array<float, 9> flat;
    for (size_t k = 0; k < 3; ++k)
      for (size_t a = 0; a < 3; ++a) flat[k * 3 + a] = c[(first + k) % 3][a];
    out.emplace_back(m.triangleMaterial.empty() ? 0 : m.triangleMaterial[t], flat);
  }
  std::sort(out.begin(), out.end());
  return out;
}

bool listed(const std::vector<std::string>& list, const std::string& name) {
  return std::find(list.begin(), list.end(), name) != list.end();
}

}  // namespace

TEST(CompactGltf, QuantizedPositionsAreWithinHalfAStepOfTheWrittenOnesAndTheNodeRestoresUnits) {
  const mesh::Mesh m = sceneMesh();
  const std::string path = test::tmpPath("quantized.glb");
  io::WriteOptions o;
  o.quantize = true;
  io::writeMesh(m, path, o);
  tinygltf::Model model = loadModel(path);
  EXPECT_TRUE(listed(model.extensionsUsed, "KHR_mesh_quantization"));
  EXPECT_TRUE(listed(model.extensionsRequired, "KHR_mesh_quantization"));
  const auto& prim = model.meshes.at(0).primitives.at(0);
  const auto& pos = model.accessors.at(size_t(prim.attributes.at("POSITION")));
  EXPECT_EQ(pos.componentType, TINYGLTF_COMPONENT_TYPE_SHORT);
  EXPECT_TRUE(pos.normalized);
  const auto& nrm = model.accessors.at(size_t(prim.attributes.at("NORMAL")));
  EXPECT_EQ(nrm.componentType, TINYGLTF_COMPONENT_TYPE_BYTE);
  EXPECT_TRUE(nrm.normalized);
  // The node's transform: the box centre and half its longest side.
  const Aabb box = mesh::boundsOf(m);
  const Vec3 ext = box.max - box.min;
  const double scale = std::max({ext.x, ext.y, ext.z}) / 2;
  const auto& node = model.nodes.at(0);
  ASSERT_EQ(node.scale.size(), 3u);
  ASSERT_EQ(node.translation.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_DOUBLE_EQ(node.scale[size_t(k)], scale);
    EXPECT_NEAR(node.translation[size_t(k)], (box.min[k] + box.max[k]) / 2, 1e-12);
  }
  // Read back (node transform applied): every position within half a quantization step
  // (scale / 32767 / 2, plus float rounding), every normal within 1 degree; same triangles.
  const mesh::Mesh back = io::readMesh(path);
  ASSERT_EQ(back.positions.size(), m.positions.size());
  ASSERT_EQ(back.indices, m.indices);
  ASSERT_EQ(back.normals.size(), m.normals.size());
  const double step = scale / 32767.0;
  double worst = 0, worstAngle = 0;
  for (size_t i = 0; i < m.positions.size(); ++i) {
    for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(double(back.positions[i][k]) - m.positions[i][k]));
    const double c = std::clamp(double(glm::dot(back.normals[i], m.normals[i])), -1.0, 1.0);
    worstAngle = std::max(worstAngle, std::acos(c) * 180 / M_PI);
  }
  EXPECT_LE(worst, step * 0.5 + 4 * scale * 1.2e-7) << "step " << step;
  EXPECT_GT(worst, 0.0);  // quantized, not copied
  EXPECT_LT(worstAngle, 1.0);
  EXPECT_EQ(back.triangleMaterial, m.triangleMaterial);
}

TEST(CompactGltf, CompressionIsLosslessUpToVertexAndTriangleOrder) {
  const mesh::Mesh m = sceneMesh();
  const std::string plain = test::tmpPath("plain.glb"), packed = test::tmpPath("packed.glb");
  io::writeMesh(m, plain);
  io::WriteOptions o;
  o.compress = true;
  io::writeMesh(m, packed, o);
  EXPECT_LT(std::filesystem::file_size(packed), std::filesystem::file_size(plain));
  tinygltf::Model doc;
  {
    // The document (tinygltf cannot load the data: the fallback buffer has none).
    const std::string bytes = test::readFile(packed);
    uint32_t jsonLength = 0;
    std::memcpy(&jsonLength, bytes.data() + 12, 4);
    const std::string json = bytes.substr(20, jsonLength);
    EXPECT_NE(json.find("\"extensionsRequired\":[\"EXT_meshopt_compression\"]"), std::string::npos);
    EXPECT_NE(json.find("\"fallback\":true"), std::string::npos);
  }
  const mesh::Mesh back = io::readMesh(packed);
  EXPECT_EQ(back.positions.size(), m.positions.size());
  EXPECT_EQ(triangleSet(back), triangleSet(m));
  // Normals travel with their vertices: the normal at each position is the written one.
  std::map<std::array<float, 3>, Vec3f> normalAt;
  for (size_t i = 0; i < m.positions.size(); ++i) normalAt[{m.positions[i].x, m.positions[i].y, m.positions[i].z}] = m.normals[i];
  ASSERT_EQ(back.normals.size(), back.positions.size());
  size_t same = 0;
  for (size_t i = 0; i < back.positions.size(); ++i) {
    auto it = normalAt.find({back.positions[i].x, back.positions[i].y, back.positions[i].z});
    ASSERT_NE(it, normalAt.end());
    same += glm::length(it->second - back.normals[i]) < 1e-6f;
  }
  EXPECT_EQ(same, back.positions.size());
}

TEST(CompactGltf, QuantizedAndCompressedDecodesToTheQuantizedSurface) {
  const mesh::Mesh m = sceneMesh();
  const std::string q = test::tmpPath("q.glb"), qc = test::tmpPath("qc.glb"), qcText = test::tmpPath("qc.gltf");
  io::WriteOptions o;
  o.quantize = true;
  io::writeMesh(m, q, o);
  o.compress = true;
  io::writeMesh(m, qc, o);
  io::writeMesh(m, qcText, o);  // .gltf + qc.bin
  EXPECT_TRUE(std::filesystem::exists(test::tmpPath("qc.bin")));
  EXPECT_LT(std::filesystem::file_size(qc), std::filesystem::file_size(q));
  const std::vector<Tri> quantized = triangleSet(io::readMesh(q));
  EXPECT_EQ(triangleSet(io::readMesh(qc)), quantized);
  EXPECT_EQ(triangleSet(io::readMesh(qcText)), quantized);
}

TEST(CompactGltf, VertexColoursAreStoredAsNormalizedBytesAndReplaceTheBaseColour) {
  mesh::Mesh m = sceneMesh();
  m.colors.resize(m.positions.size());
  for (size_t i = 0; i < m.colors.size(); ++i) m.colors[i] = Vec3f(float(i % 256) / 255.0f, 0.5f, 1.0f);
  const std::string path = test::tmpPath("colours.glb");
  io::WriteOptions o;
  o.vertexColors = true;
  io::writeMesh(m, path, o);
  tinygltf::Model model = loadModel(path);
  const auto& prim = model.meshes.at(0).primitives.at(0);
  ASSERT_TRUE(prim.attributes.count("COLOR_0"));
  const auto& acc = model.accessors.at(size_t(prim.attributes.at("COLOR_0")));
  EXPECT_EQ(acc.componentType, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE);
  EXPECT_TRUE(acc.normalized);
  const auto& view = model.bufferViews.at(size_t(acc.bufferView));
  const unsigned char* data = model.buffers.at(0).data.data() + view.byteOffset + acc.byteOffset;
  for (size_t i = 0; i < m.colors.size(); ++i) {
    ASSERT_EQ(int(data[i * 4 + 0]), int(i % 256));
    ASSERT_EQ(int(data[i * 4 + 1]), 128);  // round(0.5 * 255)
    ASSERT_EQ(int(data[i * 4 + 2]), 255);
  }
  for (const auto& mat : model.materials) EXPECT_EQ(mat.pbrMetallicRoughness.baseColorFactor, (std::vector<double>{1, 1, 1, 1}));
}

TEST(CompactGltf, DefaultOutputIgnoresColoursAndKeepsItsBytes) {
  mesh::Mesh m = sceneMesh();
  const std::string a = test::tmpPath("a.glb"), b = test::tmpPath("b.glb");
  io::writeMesh(m, a);
  m.colors.assign(m.positions.size(), Vec3f(1.0f));
  io::writeMesh(m, b);
  EXPECT_EQ(test::readFile(a), test::readFile(b));
}

TEST(CompactGltf, DamagedCompressedDataIsAnInvalidInputNamingTheBufferView) {
  const mesh::Mesh m = sceneMesh();
  const std::string good = test::tmpPath("good.glb"), bad = test::tmpPath("bad.glb");
  io::WriteOptions o;
  o.quantize = true;
  o.compress = true;
  io::writeMesh(m, good, o);
  std::string bytes = test::readFile(good);
  uint32_t jsonLength = 0;
  std::memcpy(&jsonLength, bytes.data() + 12, 4);
  const size_t bin = 20 + jsonLength + 8;
  // Every 7th byte of the compressed streams inverted: the decoder must refuse, not read past.
  for (size_t i = bin; i < bytes.size(); i += 7) bytes[i] = char(~bytes[i]);
  test::writeFile(bad, bytes);
  try {
    io::readMesh(bad);
    FAIL() << "damaged data was read";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::InvalidInput);
    EXPECT_NE(std::string(e.what()).find("/bufferViews/"), std::string::npos) << e.what();
  }
  // Cut in the middle of the BIN chunk: an error too.
  test::writeFile(bad, test::readFile(good).substr(0, bin + (bytes.size() - bin) / 2));
  EXPECT_THROW(io::readMesh(bad), Error);
}
