#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>

#include "core/error.h"
#include "eval/program.h"
#include "grid/level_set.h"
#include "io/mesh_file.h"
#include "mesh/vdb_mesher.h"
#include "sdf/scene.h"
#include "test_util.h"

using namespace sdfkit;

namespace {
mesh::Mesh materialsMesh() {
  static mesh::Mesh cached;
  if (cached.positions.empty()) {
    sdf::Scene scene = sdf::loadSceneFile(test::scenePath("materials.json"));
    auto p = eval::compile(scene);
    grid::SampleOptions opt = grid::sampleOptionsFor(p, scene.bounds, std::nullopt, 64);
    mesh::VdbMeshOptions mo;
    mo.materials = scene.materials;
    cached = mesh::meshVdb(grid::sample(p, opt), &p, mo);
  }
  return cached;
}
}  // namespace

TEST(Gltf, GlbReadsBackThroughTinygltfWithSameCountsBoundsMaterials) {
  mesh::Mesh m = materialsMesh();
  std::string path = test::tmpPath("materials.glb");
  io::writeMesh(m, path);
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  ASSERT_TRUE(loader.LoadBinaryFromFile(&model, &err, &warn, path)) << err;
  ASSERT_EQ(model.meshes.size(), 1u);
  const auto& prims = model.meshes[0].primitives;
  ASSERT_EQ(prims.size(), 3u);  // one primitive per material
  size_t indexCount = 0;
  for (const auto& pr : prims) {
    indexCount += model.accessors[size_t(pr.indices)].count;
    EXPECT_EQ(pr.mode, TINYGLTF_MODE_TRIANGLES);
    EXPECT_TRUE(pr.attributes.count("NORMAL"));
  }
  EXPECT_EQ(indexCount, m.indices.size());
  const auto& pos = model.accessors[size_t(prims[0].attributes.at("POSITION"))];
  EXPECT_EQ(pos.count, m.positions.size());
  Aabb b = mesh::boundsOf(m);
  ASSERT_EQ(pos.minValues.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_FLOAT_EQ(float(pos.minValues[size_t(k)]), float(b.min[k]));
    EXPECT_FLOAT_EQ(float(pos.maxValues[size_t(k)]), float(b.max[k]));
  }
  ASSERT_EQ(model.materials.size(), 3u);
  EXPECT_EQ(model.materials[0].name, "red");
  EXPECT_DOUBLE_EQ(model.materials[0].pbrMetallicRoughness.baseColorFactor[0], 0.9);
  // Our reader gives the same mesh back.
  mesh::Mesh back = io::readMesh(path);
  EXPECT_EQ(back.positions, m.positions);
  EXPECT_EQ(back.indices, m.indices);
  EXPECT_EQ(back.normals.size(), m.normals.size());
}

TEST(Gltf, GltfWithSeparateBinRoundTrips) {
  mesh::Mesh m = materialsMesh();
  std::string path = test::tmpPath("materials.gltf");
  io::writeMesh(m, path);
  EXPECT_TRUE(std::filesystem::exists(test::tmpPath("materials.bin")));
  mesh::Mesh back = io::readMesh(path);
  EXPECT_EQ(back.positions, m.positions);
  EXPECT_EQ(back.indices, m.indices);
  EXPECT_EQ(mesh::materialRuns(back).size(), 3u);
}

TEST(Gltf, SameMeshSameBytes) {
  mesh::Mesh m = materialsMesh();
  io::writeMesh(m, test::tmpPath("a.glb"));
  io::writeMesh(m, test::tmpPath("b.glb"));
  EXPECT_EQ(test::readFile(test::tmpPath("a.glb")), test::readFile(test::tmpPath("b.glb")));
}

TEST(OpenMeshFormats, RoundTripKeepsTopology) {
  mesh::Mesh m = materialsMesh();
  mesh::Topology ref = mesh::analyzeTopology(m);
  for (const char* ext : {".obj", ".ply", ".stl", ".off"}) {
    std::string path = test::tmpPath(std::string("materials") + ext);
    io::writeMesh(m, path);
    mesh::Mesh back = io::readMesh(path);
    EXPECT_EQ(back.triangleCount(), m.triangleCount()) << ext;
    EXPECT_EQ(back.positions.size(), m.positions.size()) << ext;
    mesh::Topology t = mesh::analyzeTopology(back);
    EXPECT_TRUE(t.closed()) << ext;
    EXPECT_NEAR(t.signedVolume, ref.signedVolume, 1e-4 * ref.signedVolume) << ext;
  }
}

TEST(MeshFiles, ErrorsNameTheFileAndTheProblem) {
  try {
    io::writeMesh(materialsMesh(), test::tmpPath("out.xyz"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), test::tmpPath("out.xyz") +
                                         ": unknown mesh extension '.xyz'; expected one of .glb, .gltf, .obj, .ply, .stl, .off");
  }
  test::writeFile(test::tmpPath("broken.glb"), "glTF but not really");
  try {
    io::readMesh(test::tmpPath("broken.glb"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind(test::tmpPath("broken.glb") + ": not a readable glTF file: ", 0), 0u) << e.what();
  }
  EXPECT_THROW(io::readMesh(test::tmpPath("missing.obj")), Error);
}

namespace {
/// A small glTF written with tinygltf directly (not through our writer): one mesh with two
/// triangle primitives sharing a POSITION accessor, instanced by three nodes with a
/// translated parent, a scale, a rotation and a mirror.
std::string writeTransformedGltf(const std::string& path) {
  tinygltf::Model model;
  model.asset.version = "2.0";
  const float pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 0, 1, 0, 1, 1};
  const uint16_t idx[] = {0, 1, 2, 3, 4, 5};
  tinygltf::Buffer buf;
  buf.data.resize(sizeof pos + sizeof idx);
  std::memcpy(buf.data.data(), pos, sizeof pos);
  std::memcpy(buf.data.data() + sizeof pos, idx, sizeof idx);
  model.buffers.push_back(buf);
  tinygltf::BufferView pv;
  pv.buffer = 0;
  pv.byteLength = sizeof pos;
  tinygltf::BufferView iv;
  iv.buffer = 0;
  iv.byteOffset = sizeof pos;
  iv.byteLength = sizeof idx;
  model.bufferViews = {pv, iv};
  tinygltf::Accessor pa;
  pa.bufferView = 0;
  pa.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  pa.type = TINYGLTF_TYPE_VEC3;
  pa.count = 6;
  pa.minValues = {0, 0, 0};
  pa.maxValues = {1, 1, 1};
  tinygltf::Accessor ia0;
  ia0.bufferView = 1;
  ia0.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
  ia0.type = TINYGLTF_TYPE_SCALAR;
  ia0.count = 3;
  tinygltf::Accessor ia1 = ia0;
  ia1.byteOffset = 6;
  model.accessors = {pa, ia0, ia1};
  tinygltf::Mesh m;
  for (int k = 0; k < 2; ++k) {
    tinygltf::Primitive p;
    p.attributes["POSITION"] = 0;
    p.indices = 1 + k;
    p.mode = TINYGLTF_MODE_TRIANGLES;
    m.primitives.push_back(p);
  }
  model.meshes.push_back(m);
  tinygltf::Node parent, scaled, rotated, mirrored;
  parent.translation = {10, 0, 0};
  parent.children = {1};
  scaled.scale = {2, 2, 2};
  scaled.mesh = 0;
  rotated.rotation = {0, 0, std::sin(M_PI / 4), std::cos(M_PI / 4)};  // 90 degrees about z
  rotated.mesh = 0;
  mirrored.scale = {-1, 1, 1};
  mirrored.translation = {0, 0, 5};
  mirrored.mesh = 0;
  model.nodes = {parent, scaled, rotated, mirrored};
  tinygltf::Scene scene;
  scene.nodes = {0, 2, 3};
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  tinygltf::TinyGLTF gltf;
  bool binary = path.size() > 4 && path.substr(path.size() - 4) == ".glb";
  EXPECT_TRUE(gltf.WriteGltfSceneToFile(&model, path, true, true, true, binary));
  return path;
}

Vec3 normalOf(const mesh::Mesh& m, size_t t) {
  Vec3 a(m.positions[m.indices[t * 3]]), b(m.positions[m.indices[t * 3 + 1]]), c(m.positions[m.indices[t * 3 + 2]]);
  return glm::normalize(glm::cross(b - a, c - a));
}
}  // namespace

TEST(Gltf, ReaderAppliesNodeTransformsToEveryPrimitive) {
  for (const char* name : {"transformed.gltf", "transformed.glb"}) {
    mesh::Mesh m = io::readMesh(writeTransformedGltf(test::tmpPath(name)));
    ASSERT_EQ(m.triangleCount(), 6u) << name;  // 2 primitives x 3 nodes
    ASSERT_EQ(m.positions.size(), 18u) << name;  // the shared accessor is loaded once per node
    auto at = [&](size_t i) { return Vec3(m.positions[i]); };
    // Node 1: translate(10) * scale(2): (1,0,0) -> (12,0,0), (0,0,1) -> (10,0,2).
    EXPECT_NEAR(glm::length(at(1) - Vec3(12, 0, 0)), 0.0, 1e-6) << name;
    EXPECT_NEAR(glm::length(at(3) - Vec3(10, 0, 2)), 0.0, 1e-6) << name;
    // Node 2: 90 degrees about z: (1,0,0) -> (0,1,0).
    EXPECT_NEAR(glm::length(at(7) - Vec3(0, 1, 0)), 0.0, 1e-6) << name;
    // Node 3: mirrored in x and moved up: (1,0,0) -> (-1,0,5); winding flipped, so the
    // triangle still faces +z as in the file.
    EXPECT_NEAR(glm::length(at(13) - Vec3(-1, 0, 5)), 0.0, 1e-6) << name;
    for (size_t t = 0; t < m.triangleCount(); ++t) EXPECT_NEAR(normalOf(m, t).z, 1.0, 1e-6) << name << " " << t;
  }
}

TEST(MeshFiles, BrokenFilesOfEveryFormatAreRejectedWithTheirName) {
  mesh::Mesh m = materialsMesh();
  auto expectBroken = [](const std::string& path, const std::string& what) {
    try {
      io::readMesh(path);
      ADD_FAILURE() << path << " was read";
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::InvalidInput) << e.what();
      EXPECT_EQ(std::string(e.what()).rfind(path + ": ", 0), 0u) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  // Truncated to half their size.
  std::map<std::string, std::string> expected = {{".ply", "the counts do not fit the file"},
                                                 {".stl", "the header declares"},
                                                 {".glb", "not a readable glTF file"},
                                                 {".off", "refer to vertices that the file does not define"}};
  for (const auto& [ext, what] : expected) {
    std::string good = test::tmpPath("whole" + ext), bad = test::tmpPath("half" + ext);
    io::writeMesh(m, good);
    std::string bytes = test::readFile(good);
    test::writeFile(bad, bytes.substr(0, bytes.size() / 2));
    expectBroken(bad, what);
  }
  // Faces that name vertices the file does not have.
  test::writeFile(test::tmpPath("badindex.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n");
  expectBroken(test::tmpPath("badindex.obj"), "1 face(s) refer to vertices");
  test::writeFile(test::tmpPath("badindex.off"), "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
  expectBroken(test::tmpPath("badindex.off"), "1 face(s) refer to vertices");
  // Not the format the extension promises, or empty.
  test::writeFile(test::tmpPath("notply.ply"), "hello");
  expectBroken(test::tmpPath("notply.ply"), "expected a PLY header");
  test::writeFile(test::tmpPath("notoff.off"), "hello 1 2");
  expectBroken(test::tmpPath("notoff.off"), "expected an OFF header");
  test::writeFile(test::tmpPath("empty.stl"), "");
  expectBroken(test::tmpPath("empty.stl"), "the file is empty");
  // A .gltf whose .bin is missing.
  io::writeMesh(m, test::tmpPath("nobin.gltf"));
  std::filesystem::remove(test::tmpPath("nobin.bin"));
  expectBroken(test::tmpPath("nobin.gltf"), "not a readable glTF file");
}

TEST(OpenMeshFormats, NonManifoldAndMisorientedFacesAreReadAsInTheFile) {
  // A tetrahedron with one face flipped, and a fin (three faces on one edge). OpenMesh's
  // importer splits such faces onto duplicated vertices; the reader maps them back.
  test::writeFile(test::tmpPath("flipped.off"),
                  "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n");
  mesh::Mesh ok = io::readMesh(test::tmpPath("flipped.off"));
  mesh::Topology t = mesh::analyzeTopology(ok);
  EXPECT_TRUE(t.closed());
  EXPECT_TRUE(t.oriented());
  test::writeFile(test::tmpPath("flipped2.off"),
                  "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 3 2\n3 0 3 2\n");
  mesh::Mesh bad = io::readMesh(test::tmpPath("flipped2.off"));
  EXPECT_EQ(bad.positions.size(), 4u);
  EXPECT_EQ(bad.triangleCount(), 4u);
  mesh::Topology tb = mesh::analyzeTopology(bad);
  EXPECT_TRUE(tb.closed());
  EXPECT_FALSE(tb.oriented());
  EXPECT_EQ(tb.misorientedEdges, 3u);  // the flipped face's three edges
  test::writeFile(test::tmpPath("fin.obj"), "v 0 0 0\nv 0 0 1\nv 1 0 0\nv 0 1 0\nv -1 -1 0\nf 1 2 3\nf 2 1 4\nf 1 2 5\n");
  mesh::Mesh fin = io::readMesh(test::tmpPath("fin.obj"));
  EXPECT_EQ(fin.positions.size(), 5u);
  EXPECT_EQ(mesh::analyzeTopology(fin).nonManifoldEdges, 1u);
}
