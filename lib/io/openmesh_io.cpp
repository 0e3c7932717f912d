// OBJ, PLY, STL and OFF through OpenMesh's readers and writers.
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <mutex>
#include <optional>
#include <sstream>
#include <unordered_map>

#include "core/atomic_file.h"
#include "core/error.h"
#include "io/mesh_file.h"

namespace sdfkit::io {

namespace {
struct Traits : public OpenMesh::DefaultTraits {
  VertexAttributes(OpenMesh::Attributes::Normal);
};
using TriMesh = OpenMesh::TriMesh_ArrayKernelT<Traits>;
}  // namespace

namespace {

/// Element counts that a file's header declares (OFF: "V F E"; PLY: "element vertex V",
/// "element face F"; binary STL: the triangle count, checked against the file size).
struct Declared {
  std::optional<size_t> vertices, faces;
  bool binaryStl = false;  ///< a binary STL whose size matches its triangle count
};

std::string readHead(const std::string& path, size_t bytes, size_t* fileSize) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorKind::Io, path + ": cannot open for reading");
  in.seekg(0, std::ios::end);
  *fileSize = size_t(in.tellg());
  in.seekg(0);
  std::string head(std::min(bytes, *fileSize), '\0');
  in.read(head.data(), std::streamsize(head.size()));
  return head;
}

Declared declaredCounts(const std::string& path, MeshFormat format) {
  Declared d;
  size_t size = 0;
  std::string head = readHead(path, format == MeshFormat::Ply ? 65536 : 4096, &size);
  if (size == 0) throw Error(ErrorKind::InvalidInput, path + ": the file is empty");
  if (format == MeshFormat::Off) {
    std::istringstream ss(head);
    std::string line, magic;
    // Skip comments; the magic may carry the counts on the same line ("OFF 8 12 0").
    std::vector<long long> numbers;
    bool sawMagic = false;
    while (numbers.size() < 2 && std::getline(ss, line)) {
      auto hash = line.find('#');
      if (hash != std::string::npos) line.resize(hash);
      std::istringstream ls(line);
      std::string tok;
      while (ls >> tok) {
        if (!sawMagic && tok.find("OFF") != std::string::npos) {
          sawMagic = true;
          if (tok.find("BINARY") != std::string::npos || line.find("BINARY") != std::string::npos) return d;
          continue;
        }
        char* end = nullptr;
        long long v = std::strtoll(tok.c_str(), &end, 10);
        if (end && *end == 0) numbers.push_back(v);
        else if (sawMagic) return d;
      }
    }
    if (!sawMagic) throw Error(ErrorKind::InvalidInput, path + ": expected an OFF header (the file does not start with OFF)");
    if (numbers.size() >= 2 && (numbers[0] < 0 || numbers[1] < 0))
      throw Error(ErrorKind::InvalidInput, path + ": the OFF header declares " + std::to_string(numbers[0]) + " vertices and " +
                                               std::to_string(numbers[1]) + " faces; expected non-negative counts");
    if (numbers.size() >= 2) {
      d.vertices = size_t(numbers[0]);
      d.faces = size_t(numbers[1]);
      // At least "0 0 0\n" per vertex and "3 0 1 2\n" per face.
      const long double need = 6.0L * (long double)numbers[0] + 8.0L * (long double)numbers[1];
      if (need > (long double)size)
        throw Error(ErrorKind::InvalidInput, path + ": the counts do not fit the file: the header declares " +
                                                 std::to_string(numbers[0]) + " vertices and " + std::to_string(numbers[1]) +
                                                 " faces, which need at least " + std::to_string((unsigned long long)need) +
                                                 " bytes; the file has " + std::to_string(size));
    }
  } else if (format == MeshFormat::Ply) {
    if (head.rfind("ply", 0) != 0) throw Error(ErrorKind::InvalidInput, path + ": expected a PLY header (the file does not start with ply)");
    // The header, up to end_header (read further than the first 4 KiB if needed).
    std::string header = readHead(path, 1 << 16, &size);
    const size_t endAt = header.find("end_header");
    if (endAt == std::string::npos)
      throw Error(ErrorKind::InvalidInput, path + ": the PLY header has no end_header line (in its first 64 KiB)");
    const size_t bodyAt = std::min(header.find('\n', endAt) == std::string::npos ? size : header.find('\n', endAt) + 1, size);
    header.resize(endAt);
    std::istringstream ss(header);
    std::string line;
    bool binary = false;
    size_t lineNo = 0;
    // Each element's smallest size in bytes: binary, the sizes of its scalars and of its lists'
    // counts (a list may be empty); ASCII, two characters per property (a digit and a space).
    struct Element { std::string name; long double count = 0; size_t minBytes = 0; };
    std::vector<Element> elements;
    auto scalarSize = [](const std::string& t) -> size_t {
      if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
      if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
      if (t == "double" || t == "float64") return 8;
      return 4;
    };
    while (std::getline(ss, line)) {
      ++lineNo;
      // OpenMesh's PLY header parser never returns on some damaged headers (found by fuzzing):
      // the header must be text (no control bytes; UTF-8 comments are fine) and end within the
      // first 64 KiB.
      for (char c : line)
        if ((static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\r') || c == 0x7f)
          throw Error(ErrorKind::InvalidInput, path + ": PLY header line " + std::to_string(lineNo) +
                                                   " holds bytes that are not text (is the header damaged?)");
      std::istringstream ls(line);
      std::string kw, what, countText;
      ls >> kw;
      if (kw == "format") {
        ls >> what;
        binary = what != "ascii";
      } else if (kw == "element") {
        ls >> what >> countText;
        char* end = nullptr;
        const long double n = std::strtold(countText.c_str(), &end);
        if (countText.empty() || *end != 0 || !(n >= 0) || n != std::floor(n))
          throw Error(ErrorKind::InvalidInput, path + ": the PLY header declares element " + what + " with count '" +
                                                   countText + "'; expected a non-negative integer");
        elements.push_back(Element{what, n, 0});
        if (n <= 1e18) {
          if (what == "vertex") d.vertices = size_t(n);
          if (what == "face") d.faces = size_t(n);
        }
      } else if (kw == "property" && !elements.empty()) {
        ls >> what;
        if (what == "list") ls >> what;  // "property list uchar int vertex_indices": the count's type
        elements.back().minBytes += binary ? scalarSize(what) : 2;
      }
    }
    long double need = 0;
    std::string counts;
    for (const Element& e : elements) {
      need += e.count * (long double)std::max<size_t>(1, e.minBytes);
      counts += (counts.empty() ? "" : ", ") + std::to_string((unsigned long long)std::min<long double>(e.count, 1.8e19L)) + " " + e.name;
    }
    if (need > (long double)(size - bodyAt))
      throw Error(ErrorKind::InvalidInput, path + ": the counts do not fit the file: the header declares " + counts +
                                               " elements, which need at least " +
                                               std::to_string((unsigned long long)std::min<long double>(need, 1.8e19L)) +
                                               " bytes; the file holds " + std::to_string(size - bodyAt) +
                                               " bytes after its header");
  } else if (format == MeshFormat::Stl) {
    bool ascii = head.rfind("solid", 0) == 0 && head.find("facet") != std::string::npos;
    if (!ascii) {
      if (size < 84) throw Error(ErrorKind::InvalidInput, path + ": truncated binary STL (shorter than its 84-byte header)");
      uint32_t n = 0;
      std::memcpy(&n, head.data() + 80, 4);
      if (84 + 50 * uint64_t(n) != size)
        throw Error(ErrorKind::InvalidInput, path + ": broken binary STL: the header declares " + std::to_string(n) +
                                                 " triangles (" + std::to_string(84 + 50 * uint64_t(n)) +
                                                 " bytes) but the file has " + std::to_string(size) + " bytes");
      d.faces = n;
      d.binaryStl = true;
    }
  }
  return d;
}

/// Routes OpenMesh's omerr/omlog/omout chatter into a string for the duration of a read, so
/// that its complaints become part of our error messages instead of stray lines on stderr.
/// OpenMesh's streams are connected once, to switchable buffers that forward to
/// std::cerr/clog/cout outside a capture: mostream::disconnect() leaks the holder that
/// connect() allocated (LeakSanitizer, found by fuzzing), so reconnecting per read leaked
/// 64 bytes per file.
class CaptureOpenMeshLog {
 public:
  CaptureOpenMeshLog() : lock_(mutex()) {
    static Streams& s = streams();
    for (SwitchBuf* b : {&s.err, &s.log, &s.out}) b->capture = &text_;
  }
  ~CaptureOpenMeshLog() {
    flush();
    static Streams& s = streams();
    for (SwitchBuf* b : {&s.err, &s.log, &s.out}) b->capture = nullptr;
  }
  std::string text() {
    flush();
    return text_;
  }

 private:
  /// Writes to *capture while it is set, else to the stream OpenMesh had.
  struct SwitchBuf : std::streambuf {
    explicit SwitchBuf(std::ostream& fallback) : fallback(fallback) {}
    std::ostream& fallback;
    std::string* capture = nullptr;
    int overflow(int c) override {
      if (c == traits_type::eof()) return traits_type::not_eof(c);
      if (capture) capture->push_back(char(c));
      else fallback.put(char(c));
      return c;
    }
    std::streamsize xsputn(const char* p, std::streamsize n) override {
      if (capture) capture->append(p, size_t(n));
      else fallback.write(p, n);
      return n;
    }
  };
  struct Streams {
    SwitchBuf err{std::cerr}, log{std::clog}, out{std::cout};
    std::ostream errStream{&err}, logStream{&log}, outStream{&out};
    Streams() {
      // OpenMesh connects omerr to std::cerr, omlog to std::clog and omout to std::cout.
      omerr().disconnect(std::cerr);
      omlog().disconnect(std::clog);
      omout().disconnect(std::cout);
      omerr().connect(errStream);
      omlog().connect(logStream);
      omout().connect(outStream);
    }
  };
  static Streams& streams() {
    static Streams* s = new Streams;  // never destroyed: OpenMesh's streams outlive static destructors
    return *s;
  }
  static void flush() {
    omerr().flush();
    omlog().flush();
    omout().flush();
  }
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  std::lock_guard<std::mutex> lock_;
  std::string text_;
};

/// Lines holding something other than a comment (OFF), for the truncation hint.
size_t countLines(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  size_t n = 0;
  while (std::getline(in, line)) {
    auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    if (line.find_first_not_of(" \t\r") != std::string::npos) ++n;
  }
  return n;
}

size_t countOccurrences(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

/// A binary STL, read here rather than by OpenMesh, which drops the triangles whose corners
/// coincide after welding (zero-area triangles are common in meshes from other tools; the file
/// is complete): every triangle is kept, corners welded by exact position in order of first
/// appearance. Zero-area triangles are counted and skipped where a measurement needs it
/// (validate::TopologyReport::degenerateTriangles).
mesh::Mesh readBinaryStl(const std::string& path, size_t triangles) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorKind::Io, path + ": cannot open for reading");
  in.seekg(84);
  mesh::Mesh out;
  out.materials.push_back(Material{"default"});
  out.indices.reserve(triangles * 3);
  std::unordered_map<std::string, uint32_t> index;
  std::vector<char> block(50 * 4096);
  for (size_t done = 0; done < triangles;) {
    const size_t n = std::min<size_t>(4096, triangles - done);
    in.read(block.data(), std::streamsize(50 * n));
    if (size_t(in.gcount()) != 50 * n)
      throw Error(ErrorKind::InvalidInput, path + ": truncated binary STL: triangle " + std::to_string(done + size_t(in.gcount()) / 50) +
                                               " of " + std::to_string(triangles) + " ends past the end of the file");
    for (size_t t = 0; t < n; ++t) {
      const char* rec = block.data() + 50 * t + 12;  // after the facet normal
      for (int c = 0; c < 3; ++c) {
        float p[3];
        std::memcpy(p, rec + 12 * c, 12);
        if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
          throw Error(ErrorKind::InvalidInput, path + ": triangle " + std::to_string(done + t) + " has a corner that is not a finite number");
        auto [it, fresh] = index.emplace(std::string(rec + 12 * c, 12), uint32_t(out.positions.size()));
        if (fresh) out.positions.emplace_back(p[0], p[1], p[2]);
        out.indices.push_back(it->second);
      }
    }
    done += n;
  }
  out.triangleMaterial.assign(out.triangleCount(), kDefaultMaterial);
  return out;
}

}  // namespace

void writeOpenMesh(const mesh::Mesh& mesh, const std::string& path, MeshFormat format, const WriteOptions& options) {
  TriMesh om;
  std::vector<TriMesh::VertexHandle> vh(mesh.positions.size());
  const bool normals = options.writeNormals && mesh.normals.size() == mesh.positions.size() &&
                       (format == MeshFormat::Obj || format == MeshFormat::Ply || format == MeshFormat::Off);
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    const Vec3f& p = mesh.positions[i];
    vh[i] = om.add_vertex(TriMesh::Point(p.x, p.y, p.z));
    if (normals) om.set_normal(vh[i], TriMesh::Normal(mesh.normals[i].x, mesh.normals[i].y, mesh.normals[i].z));
  }
  size_t rejected = 0;
  for (size_t t = 0; t < mesh.triangleCount(); ++t) {
    const uint32_t* v = &mesh.indices[t * 3];
    if (!om.add_face(vh[v[0]], vh[v[1]], vh[v[2]]).is_valid()) ++rejected;
  }
  if (rejected)
    throw Error(ErrorKind::Internal, path + ": " + std::to_string(rejected) +
                                         " triangles are not 2-manifold and cannot be written through OpenMesh");
  OpenMesh::IO::Options opt;
  if (normals) opt += OpenMesh::IO::Options::VertexNormal;
  if (options.binary && (format == MeshFormat::Ply || format == MeshFormat::Stl)) opt += OpenMesh::IO::Options::Binary;
  writeFileAtomically(path, [&](const std::string& tmp) {
    bool ok = false;
    std::string log;
    {
      CaptureOpenMeshLog capture;  // OpenMesh's writers chat on omlog ("[STLWriter] : write binary file")
      ok = OpenMesh::IO::write_mesh(om, tmp, opt, 9);
      log = capture.text();
    }
    if (!ok)
      throw Error(ErrorKind::Io, path + ": OpenMesh could not write the " + std::string(formatName(format)) + " file" +
                                     (log.empty() ? std::string() : " (" + log.substr(0, log.find('\n')) + ")"));
  });
}

mesh::Mesh readOpenMesh(const std::string& path) {
  const MeshFormat format = meshFormatFromPath(path);
  const Declared declared = declaredCounts(path, format);
  if (declared.binaryStl) return readBinaryStl(path, *declared.faces);
  TriMesh om;
  om.request_vertex_status();  // OpenMesh marks the vertices it duplicates for non-manifold faces
  OpenMesh::IO::Options opt;
  std::string log;
  bool ok = false;
  {
    CaptureOpenMeshLog capture;
    ok = OpenMesh::IO::read_mesh(om, path, opt);
    log = capture.text();
  }
  auto firstLine = [&] { return libraryMessage(log.substr(0, log.find('\n'))); };
  if (!ok)
    throw Error(ErrorKind::InvalidInput, path + ": OpenMesh could not read this file as " + std::string(formatName(format)) +
                                             (log.empty() ? std::string() : " (" + firstLine() + ")"));
  const size_t badIndex = countOccurrences(log, "invalid vertex index");
  if (badIndex) {
    std::string hint;
    if (declared.vertices && declared.faces && countLines(path) < 1 + *declared.vertices + *declared.faces)
      hint = " (is it truncated? its header declares " + std::to_string(*declared.vertices) + " vertices and " +
             std::to_string(*declared.faces) + " faces)";
    throw Error(ErrorKind::InvalidInput, path + ": " + std::to_string(badIndex) +
                                             " face(s) refer to vertices that the file does not define" + hint);
  }
  const size_t repeated = countOccurrences(log, "equal vertices");  // degenerate faces OpenMesh skips

  // Undo OpenMesh's splitting of non-manifold faces: a duplicated vertex maps back to the
  // first original vertex at the same position, so that topology is measured as in the file.
  std::vector<uint32_t> remap(om.n_vertices());
  std::unordered_map<std::string, uint32_t> originalAt;
  std::vector<Vec3f> positions;
  size_t originals = 0;
  auto key = [](const TriMesh::Point& p) { return std::string(reinterpret_cast<const char*>(p.data()), sizeof(float) * 3); };
  for (auto v : om.vertices()) {
    if (om.status(v).fixed_nonmanifold()) continue;
    auto p = om.point(v);
    remap[size_t(v.idx())] = uint32_t(positions.size());
    positions.emplace_back(p[0], p[1], p[2]);
    originalAt.emplace(key(p), uint32_t(positions.size() - 1));
    ++originals;
  }
  for (auto v : om.vertices()) {
    if (!om.status(v).fixed_nonmanifold()) continue;
    auto it = originalAt.find(key(om.point(v)));
    if (it != originalAt.end()) {
      remap[size_t(v.idx())] = it->second;
    } else {
      auto p = om.point(v);
      remap[size_t(v.idx())] = uint32_t(positions.size());
      positions.emplace_back(p[0], p[1], p[2]);
    }
  }
  if (declared.vertices && originals < *declared.vertices)
    throw Error(ErrorKind::InvalidInput, path + ": truncated: the header declares " + std::to_string(*declared.vertices) +
                                             " vertices, the file holds " + std::to_string(originals));
  if (declared.faces && om.n_faces() + repeated < *declared.faces)
    throw Error(ErrorKind::InvalidInput, path + ": truncated: the header declares " + std::to_string(*declared.faces) +
                                             " faces, the file holds " + std::to_string(om.n_faces() + repeated));
  mesh::Mesh out;
  out.materials.push_back(Material{"default"});
  out.positions = std::move(positions);
  for (auto f : om.faces()) {
    std::vector<uint32_t> poly;
    for (auto v : om.fv_range(f)) poly.push_back(remap[size_t(v.idx())]);
    for (size_t k = 1; k + 1 < poly.size(); ++k) out.indices.insert(out.indices.end(), {poly[0], poly[k], poly[k + 1]});
  }
  out.triangleMaterial.assign(out.triangleCount(), kDefaultMaterial);
  return out;
}

}  // namespace sdfkit::io
