#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <filesystem>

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
    grid::SampleOptions opt;
    double h = 0;
    opt.boundsWS = grid::samplingBounds(p, scene.bounds, std::nullopt, 64, 3.0, &h);
    opt.voxelSize = h;
    mesh::VdbMeshOptions mo;
    mo.materials = scene.materials;
    cached = mesh::meshLevelSet(grid::sample(p, opt), &p, mo);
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
