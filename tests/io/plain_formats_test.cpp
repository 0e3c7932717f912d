// sdfkit's own STL, PLY, OBJ and OFF writers and readers (lib/io/plain_*.cpp): exact round
// trips, same bytes for the same mesh, atomic failures, and the messages of broken files.
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstring>
#include <filesystem>

#include "core/error.h"
#include "eval/program.h"
#include "grid/level_set.h"
#include "io/mesh_file.h"
#include "mesh/vdb_mesher.h"
#include "sdf/scene.h"
#include "mesh_fixtures.h"
#include "test_util.h"

#include <tbb/global_control.h>

using namespace sdfkit;
namespace fs = std::filesystem;

namespace {

/// materials.json through vdb at 64: several materials, normals, a few thousand triangles.
const mesh::Mesh& sceneMesh() {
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

bool sameBits(const std::vector<Vec3f>& a, const std::vector<Vec3f>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3f)) == 0;
}

struct Case {
  const char* name;  ///< file name in the test's folder
  bool binary;
};
const Case kCases[] = {{"rt.stl", true}, {"rt_ascii.stl", false}, {"rt.ply", true},
                       {"rt_ascii.ply", false}, {"rt.obj", true},       {"rt.off", true}};

std::string messageOf(const std::string& path) {
  try {
    io::readMesh(path);
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::InvalidInput) << e.what();
    return e.what();
  }
  return "(read without error)";
}

}  // namespace

TEST(PlainFormats, RoundTripKeepsEveryBit) {
  const mesh::Mesh& m = sceneMesh();
  ASSERT_GT(m.materials.size(), 2u);
  ASSERT_GT(m.triangleCount(), 1000u);
  for (const Case& c : kCases) {
    const std::string path = test::tmpPath(c.name);
    io::WriteOptions wo;
    wo.binary = c.binary;
    io::writeMesh(m, path, wo);
    const mesh::Mesh back = io::readMesh(path);
    ASSERT_EQ(back.triangleCount(), m.triangleCount()) << c.name;
    const std::string ext = fs::path(path).extension().string();
    if (ext == ".stl") {
      // STL has no vertex list: corners are welded by position; every corner keeps its bits.
      for (size_t i = 0; i < m.indices.size(); ++i)
        ASSERT_EQ(std::memcmp(&back.positions[back.indices[i]], &m.positions[m.indices[i]], 12), 0) << c.name << " corner " << i;
      continue;
    }
    EXPECT_TRUE(sameBits(back.positions, m.positions)) << c.name;
    EXPECT_EQ(back.indices, m.indices) << c.name;
    if (ext == ".off") continue;  // positions and faces only
    EXPECT_TRUE(sameBits(back.normals, m.normals)) << c.name;
    EXPECT_EQ(back.triangleMaterial, m.triangleMaterial) << c.name;
    ASSERT_EQ(back.materials.size(), m.materials.size()) << c.name;
    for (size_t i = 0; i < m.materials.size(); ++i) {
      EXPECT_EQ(back.materials[i].name, m.materials[i].name) << c.name;
      EXPECT_EQ(back.materials[i].baseColor, m.materials[i].baseColor) << c.name;
      EXPECT_EQ(back.materials[i].metallic, m.materials[i].metallic) << c.name;
      EXPECT_EQ(back.materials[i].roughness, m.materials[i].roughness) << c.name;
    }
  }
  // The .mtl next to the .obj.
  EXPECT_NE(test::readFile(test::tmpPath("rt.mtl")).find("newmtl " + m.materials[1].name + "\nKd "), std::string::npos);
}

TEST(PlainFormats, PlyKeepsVertexColoursAsSrgbBytes) {
  // --vertex-colors: Mesh::colors (linear) written as red/green/blue sRGB bytes, binary and ASCII,
  // and read back as linear values: those of the bytes, by the IEC 61966-2-1 formulas here.
  mesh::Mesh m = sceneMesh();
  const size_t nv = m.positions.size();
  m.colors.resize(nv);
  for (size_t i = 0; i < nv; ++i)  // every byte value, the toe of the curve, and out-of-range values (clamped)
    m.colors[i] = Vec3f(float(i % 256) / 255.0f, float(i % 97) * 1e-4f, i % 5 == 0 ? 1.5f : -0.25f * float(i % 3));
  auto srgbByte = [](double linear) {
    const double c = std::clamp(linear, 0.0, 1.0);
    return int(std::lround(255.0 * (c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1 / 2.4) - 0.055)));
  };
  auto fromByte = [](int b) {
    const double s = b / 255.0;
    return s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4);
  };
  EXPECT_EQ(srgbByte(0.5), 188);
  for (bool binary : {true, false}) {
    SCOPED_TRACE(binary ? "binary" : "ascii");
    const std::string path = test::tmpPath(binary ? "colours_bin.ply" : "colours_ascii.ply");
    io::WriteOptions wo;
    wo.binary = binary;
    wo.vertexColors = true;
    io::writeMesh(m, path, wo);
    EXPECT_NE(test::readFile(path).find("property float nz\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
                                        "element face"),
              std::string::npos);
    const mesh::Mesh back = io::readMesh(path);
    ASSERT_EQ(back.colors.size(), nv);
    EXPECT_TRUE(sameBits(back.positions, m.positions));
    EXPECT_TRUE(sameBits(back.normals, m.normals));
    for (size_t i = 0; i < nv; ++i)
      for (int k = 0; k < 3; ++k)
        ASSERT_NEAR(back.colors[i][k], fromByte(srgbByte(m.colors[i][k])), 1e-6) << "vertex " << i << " channel " << k;
  }
  // Without the option, no colour properties (and none read back).
  io::writeMesh(m, test::tmpPath("no_colours.ply"));
  EXPECT_EQ(test::readFile(test::tmpPath("no_colours.ply")).find("property uchar red"), std::string::npos);
  EXPECT_TRUE(io::readMesh(test::tmpPath("no_colours.ply")).colors.empty());
}

TEST(PlainFormats, SameMeshSameBytes) {
  const mesh::Mesh& m = sceneMesh();
  for (const Case& c : kCases) {
    io::WriteOptions wo;
    wo.binary = c.binary;
    // Same name in two folders (an .obj names its .mtl).
    fs::create_directories(test::tmpPath("a"));
    fs::create_directories(test::tmpPath("b"));
    const std::string a = test::tmpPath(std::string("a/") + c.name), b = test::tmpPath(std::string("b/") + c.name);
    io::writeMesh(m, a, wo);
    io::writeMesh(m, b, wo);
    const std::string bytes = test::readFile(a);
    EXPECT_GT(bytes.size(), 1000u) << c.name;
    EXPECT_TRUE(bytes == test::readFile(b)) << c.name;
  }
  EXPECT_EQ(test::readFile(test::tmpPath("a/rt.mtl")), test::readFile(test::tmpPath("b/rt.mtl")));
}

TEST(PlainFormats, LargeMeshSameBytesWhateverTheThreadCountAndExactRoundTrip) {
  // 81,920 triangles: more than one block of the parallel formatter (plain_writers.cpp).
  mesh::Mesh m = test::icosphere(1.0, 6);
  m.normals = m.positions;
  m.triangleMaterial.assign(m.triangleCount(), 0);
  for (size_t t = m.triangleCount() / 2; t < m.triangleCount(); ++t) m.triangleMaterial[t] = 1;
  m.materials = {Material{"default"}, Material{"second", {0.25, 0.5, 1}, 1.0, 0.125}};
  for (const Case& c : kCases) {
    io::WriteOptions wo;
    wo.binary = c.binary;
    fs::create_directories(test::tmpPath("one"));
    fs::create_directories(test::tmpPath("all"));
    const std::string one = test::tmpPath(std::string("one/") + c.name), all = test::tmpPath(std::string("all/") + c.name);
    {
      tbb::global_control single(tbb::global_control::max_allowed_parallelism, 1);
      io::writeMesh(m, one, wo);
    }
    io::writeMesh(m, all, wo);
    EXPECT_TRUE(test::readFile(one) == test::readFile(all)) << c.name;
    const mesh::Mesh back = io::readMesh(all);
    ASSERT_EQ(back.triangleCount(), m.triangleCount()) << c.name;
    if (fs::path(all).extension() == ".stl") continue;
    EXPECT_TRUE(sameBits(back.positions, m.positions)) << c.name;
    EXPECT_EQ(back.indices, m.indices) << c.name;
    if (fs::path(all).extension() == ".off") continue;
    EXPECT_TRUE(sameBits(back.normals, m.normals)) << c.name;
    EXPECT_EQ(back.triangleMaterial, m.triangleMaterial) << c.name;
  }
}

TEST(PlainFormats, FixedLayoutOfASmallMesh) {
  // One triangle, materials 0 and 1: the exact text of each ASCII format.
  mesh::Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 0.1f, 0}};
  m.indices = {0, 1, 2};
  m.triangleMaterial = {1};
  m.materials = {Material{"default"}, Material{"red", {1, 0, 0}, 0.0, 0.25}};
  io::WriteOptions wo;
  wo.writeNormals = false;
  wo.generator = "sdfkit test";
  io::writeMesh(m, test::tmpPath("small.off"), wo);
  EXPECT_EQ(test::readFile(test::tmpPath("small.off")), "OFF\n3 1 0\n0 0 0\n1 0 0\n0 0.1 0\n3 0 1 2\n");
  io::writeMesh(m, test::tmpPath("small.obj"), wo);
  EXPECT_EQ(test::readFile(test::tmpPath("small.obj")),
            "# sdfkit test\nmtllib small.mtl\nv 0 0 0\nv 1 0 0\nv 0 0.1 0\nusemtl red\nf 1 2 3\n");
  EXPECT_EQ(test::readFile(test::tmpPath("small.mtl")),
            "# sdfkit test\nnewmtl default\nKd 0.8 0.8 0.8\nPm 0\nPr 0.5\nnewmtl red\nKd 1 0 0\nPm 0\nPr 0.25\n");
  wo.binary = false;
  io::writeMesh(m, test::tmpPath("small.ply"), wo);
  EXPECT_EQ(test::readFile(test::tmpPath("small.ply")),
            "ply\nformat ascii 1.0\ncomment generator sdfkit test\n"
            "comment material 0 0.8 0.8 0.8 0 0.5 default\ncomment material 1 1 0 0 0 0.25 red\n"
            "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            "element face 1\nproperty list uchar int vertex_indices\nproperty int material\nend_header\n"
            "0 0 0\n1 0 0\n0 0.1 0\n3 0 1 2 1\n");
  io::writeMesh(m, test::tmpPath("small.stl"), wo);
  EXPECT_EQ(test::readFile(test::tmpPath("small.stl")),
            "solid sdfkit\nfacet normal 0 0 1\n  outer loop\n    vertex 0 0 0\n    vertex 1 0 0\n    vertex 0 0.1 0\n"
            "  endloop\nendfacet\nendsolid sdfkit\n");
  wo.binary = true;
  io::writeMesh(m, test::tmpPath("small_bin.stl"), wo);
  EXPECT_EQ(test::readFile(test::tmpPath("small_bin.stl")).size(), 84u + 50u);
}

TEST(PlainFormats, FailedWriteLeavesNoFileAndKeepsTheOldOne) {
  // A write that fails half-way (the file size limit: fwrite fails with EFBIG) in a child
  // process: the error names the target, the old file is untouched, no temporary is left.
  const std::string dir = test::tmpPath("failed_write");
  fs::create_directories(dir);
  // The .obj's .mtl (written first, a few hundred bytes) is kept or not made either.
  for (const char* name : {"old.stl", "old.ply", "old.obj", "old.off", "new.ply", "new.obj"}) {
    const std::string path = dir + "/" + name;
    const std::string mtl = fs::path(path).replace_extension(".mtl").string();
    const bool existing = std::string(name).rfind("old", 0) == 0, obj = fs::path(path).extension() == ".obj";
    if (existing) test::writeFile(path, "the old file");
    if (existing && obj) test::writeFile(mtl, "the old mtl");
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      std::signal(SIGXFSZ, SIG_IGN);
      rlimit lim{64 << 10, 64 << 10};
      ::setrlimit(RLIMIT_FSIZE, &lim);
      try {
        io::writeMesh(sceneMesh(), path);
      } catch (const Error& e) {
        const bool ok = e.kind() == ErrorKind::Io && std::string(e.what()) == path + ": write failed (disk full?)";
        ::_exit(ok ? 0 : 3);
      }
      ::_exit(4);
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << name << " status " << status;
    if (existing) EXPECT_EQ(test::readFile(path), "the old file") << name;
    else EXPECT_FALSE(fs::exists(path)) << name;
    if (existing && obj) {
      EXPECT_EQ(test::readFile(mtl), "the old mtl") << name;
    } else if (obj) {
      EXPECT_FALSE(fs::exists(mtl)) << name;
    }
  }
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".sdfkit-tmp-"), std::string::npos) << e.path();
}

TEST(PlainFormats, ReadsTheVariantsOtherToolsWrite) {
  // OBJ: v/vt/vn, v//vn, v/vt, negative indices, a quad (fan-triangulated), comments, groups.
  test::writeFile(test::tmpPath("forms.obj"),
                  "# other tool\no thing\nv 0 0 0\nv 1 0 0 1.0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\ng side\ns off\n"
                  "f 1/1/1 2/1/1 3/1/1 4/1/1\nf -4//1 -2//1 -1//1 # a comment\nf 1/1 2/1 3/1\nl 1 2\n");
  mesh::Mesh obj = io::readMesh(test::tmpPath("forms.obj"));
  EXPECT_EQ(obj.positions.size(), 4u);
  EXPECT_EQ(obj.indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3, 0, 2, 3, 0, 1, 2}));
  EXPECT_TRUE(obj.normals.empty());  // normals are per corner here, not per vertex
  // OFF: comments, blank lines, counts on the magic line, colour columns, a quad.
  test::writeFile(test::tmpPath("colours.off"),
                  "# header comment\nCOFF 4 1 0\n\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255 # red\n1 1 0 1 1 1 1\n"
                  "0 1 0 0 0 0 1\n4 0 1 2 3 200 10 10\n");
  mesh::Mesh off = io::readMesh(test::tmpPath("colours.off"));
  EXPECT_EQ(off.positions.size(), 4u);
  EXPECT_EQ(off.indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3}));
  // PLY, big endian: double coordinates, an extra vertex property, int counts, an extra element.
  std::string ply =
      "ply\nformat binary_big_endian 1.0\ncomment from elsewhere\nelement vertex 3\nproperty double x\n"
      "property double y\nproperty double z\nproperty uchar quality\nelement face 1\n"
      "property list int uint vertex_indices\nproperty float weight\nelement edge 1\nproperty int vertex1\n"
      "property int vertex2\nend_header\n";
  auto be = [&](const void* p, size_t n) {
    for (size_t i = 0; i < n; ++i) ply.push_back(static_cast<const char*>(p)[n - 1 - i]);
  };
  const double coords[3][3] = {{0, 0, 0}, {2, 0, 0}, {0, 0.5, 0}};
  for (const auto& v : coords) {
    for (double x : v) be(&x, 8);
    ply.push_back('\x07');
  }
  const int32_t three = 3;
  be(&three, 4);
  for (uint32_t i : {0u, 1u, 2u}) be(&i, 4);
  const float w = 1.5f;
  be(&w, 4);
  for (int32_t i : {0, 1}) be(&i, 4);
  test::writeFile(test::tmpPath("big.ply"), ply);
  mesh::Mesh big = io::readMesh(test::tmpPath("big.ply"));
  ASSERT_EQ(big.positions.size(), 3u);
  EXPECT_EQ(big.positions[1], Vec3f(2, 0, 0));
  EXPECT_EQ(big.positions[2], Vec3f(0, 0.5f, 0));
  EXPECT_EQ(big.indices, (std::vector<uint32_t>{0, 1, 2}));
  // ASCII STL with two solids; corners welded.
  test::writeFile(test::tmpPath("two.stl"),
                  "solid a\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 1 0\n  endloop\n"
                  " endfacet\nendsolid a\nsolid b\nfacet normal 0 0 1\nouter loop\nvertex 1 0 0\nvertex 1 1 0\nvertex 0 1 0\n"
                  "endloop\nendfacet\nendsolid b\n");
  mesh::Mesh stl = io::readMesh(test::tmpPath("two.stl"));
  EXPECT_EQ(stl.positions.size(), 4u);
  EXPECT_EQ(stl.indices, (std::vector<uint32_t>{0, 1, 2, 1, 3, 2}));
  // The same without line breaks.
  test::writeFile(test::tmpPath("oneline.stl"),
                  "solid a facet normal 0 0 1 outer loop vertex 0 0 0 vertex 1 0 0 vertex 0 1 0 endloop endfacet endsolid a "
                  "solid b facet normal 0 0 1 outer loop vertex 1 0 0 vertex 1 1 0 vertex 0 1 0 endloop endfacet endsolid b");
  mesh::Mesh oneLine = io::readMesh(test::tmpPath("oneline.stl"));
  EXPECT_EQ(oneLine.positions, stl.positions);
  EXPECT_EQ(oneLine.indices, stl.indices);
}

TEST(PlainFormats, BrokenFilesGetTheLineOrByteAndWhatWasExpected) {
  struct Bad {
    const char* name;
    std::string bytes;
    const char* message;  ///< after "PATH: "
  };
  std::string lyingStl(84, '\0');
  lyingStl[80] = 100;  // 100 triangles declared, none present
  std::string nanStl(84 + 50, '\0');
  nanStl[80] = 1;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(&nanStl[84 + 12 + 12], &nan, 4);  // the second corner's x
  const std::string plyHead =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  std::string plyBadIndex = plyHead;
  for (int i = 0; i < 9; ++i) plyBadIndex.append("\0\0\0\0", 4);
  plyBadIndex.push_back('\x03');
  for (int32_t i : {0, 1, 5}) plyBadIndex.append(reinterpret_cast<const char*>(&i), 4);
  const std::string plyTruncated = plyBadIndex.substr(0, plyBadIndex.size() - 6);
  const std::vector<Bad> cases = {
      {"lying.stl", lyingStl, "byte 80: broken binary STL: the header declares 100 triangles (5084 bytes) but the file has 84 bytes"},
      {"short.stl", "abc", "byte 0: truncated binary STL: the file has 3 bytes, less than its 84-byte header"},
      {"nan.stl", nanStl, "byte 108: triangle 0 has a corner that is not a finite number"},
      {"cut.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0", "line 5: expected z (a finite number), got the end of the file"},
      {"noloop.stl", "solid x\nfacet normal 0 0 1\nvertex 0 0 0\n", "line 3: expected 'outer', got 'vertex'"},
      {"huge.ply", "ply\nformat ascii 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n",
       "line 3: the counts do not fit the file: the header declares 4000000000 vertex elements, which need at least "
       "24000000000 bytes; the file holds 6 bytes after its header"},
      {"noend.ply", "ply\nformat ascii 1.0\nelement vertex 0\n", "line 4: expected end_header, found the end of the file"},
      {"badtype.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n",
       "line 4: expected a property type (char, uchar, short, ushort, int, uint, float, double), got 'float128'"},
      {"badindex.ply", plyBadIndex, "byte 214: face 0 refers to vertex 5; expected an index below 3"},
      {"truncated.ply", plyTruncated, "byte 205: truncated: face 0 declares 3 vertex indices, more than the file holds"},
      {"nan.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 nan 0\n",
       "line 8: expected a finite number for vertex 0, got 'nan'"},
      {"badindex.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n", "line 5: expected a vertex index from 1 to 3 (or -3 to -1), got '9'"},
      {"zero.obj", "v 0 0 0\nf 0 1 1\n", "line 2: expected a vertex index from 1 to 1 (or -1 to -1), got '0'"},
      {"inf.obj", "v 0 0 0\nv 1e39 0 0\n", "line 2: expected x y z (finite numbers), got '1e39'"},
      {"line.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n", "line 3: expected a face of at least 3 vertices, got 2"},
      {"badindex.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "line 6: expected a vertex index from 0 to 2, got '7'"},
      {"notoff.off", "hello 1 2", "line 1: expected an OFF header (OFF, COFF, NOFF, CNOFF or STOFF), got 'hello'"},
      {"huge.off", "OFF\n4000000000 1 0\n0 0 0\n", "line 2: the counts do not fit the file: the header declares 4000000000 vertices and 1 faces, "
                                              "which need at least 24000000008 bytes; the file holds 6 bytes after its header"},
      {"short.off", "OFF\n2 0 0\n0 0 0\n# only a comment follows\n\n", "line 6: expected vertex 1 of 2, found the end of the file"},
      {"empty.ply", "", "the file is empty"},
  };
  for (const Bad& b : cases) {
    const std::string path = test::tmpPath(b.name);
    test::writeFile(path, b.bytes);
    EXPECT_EQ(messageOf(path), path + ": " + b.message) << b.name;
  }
}

TEST(PlainFormats, FuzzFindingsOfOpenMeshAreOrdinaryErrorsNow) {
  // The three inputs on which OpenMesh's readers aborted, took > 20 s, or never returned
  // (tests/fuzz/regressions/{obj,off,ply}/openmesh-*): each is read or rejected at once.
  for (const char* rel : {"tests/fuzz/regressions/obj/openmesh-assert-vhandles-empty.obj",
                          "tests/fuzz/regressions/off/openmesh-read-ascii-timeout.off",
                          "tests/fuzz/regressions/ply/binary-ply-openmesh-never-returns.ply"}) {
    const auto start = std::chrono::steady_clock::now();
    try {
      io::readMesh(test::sourcePath(rel));
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::InvalidInput) << rel;
      EXPECT_EQ(std::string(e.what()).rfind(test::sourcePath(rel) + ": ", 0), 0u) << e.what();
    }
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 2.0) << rel;
  }
}

namespace {
struct OmTraits : public OpenMesh::DefaultTraits {};
using OmMesh = OpenMesh::TriMesh_ArrayKernelT<OmTraits>;
}  // namespace

TEST(PlainFormats, OpenMeshReadsWhatTheWritersWrite) {
  // A second, independent reader (OpenMesh's, which sdfkit used until issue 18) on every format:
  // the same vertex and triangle counts, the same corners.
  const mesh::Mesh m = test::icosphere(1.0, 3);
  for (const Case& c : kCases) {
    const std::string path = test::tmpPath(std::string("om_") + c.name);
    io::WriteOptions wo;
    wo.binary = c.binary;
    io::writeMesh(m, path, wo);
    OmMesh om;
    OpenMesh::IO::Options opt;
    ASSERT_TRUE(OpenMesh::IO::read_mesh(om, path, opt)) << c.name;
    EXPECT_EQ(om.n_vertices(), m.positions.size()) << c.name;
    ASSERT_EQ(om.n_faces(), m.triangleCount()) << c.name;
    size_t t = 0;
    for (auto f : om.faces()) {
      auto v = om.fv_range(f).begin();
      const auto p = om.point(*v);
      // OpenMesh may start a face at another corner: find the first corner among the three.
      bool found = false;
      for (int k = 0; k < 3; ++k) {
        const Vec3f& q = m.positions[m.indices[3 * t + size_t(k)]];
        found = found || (p[0] == q.x && p[1] == q.y && p[2] == q.z);
      }
      EXPECT_TRUE(found) << c.name << " face " << t;
      ++t;
    }
  }
}
