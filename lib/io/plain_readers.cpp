// STL (binary and ASCII), PLY (ascii, binary little and big endian), OBJ (+ .mtl) and OFF,
// read in one pass over the mapped file (io/plain_io.h). Every count a header declares is
// checked against the file's size before anything is allocated; every index against the
// vertices; every coordinate must be finite. Errors: "PATH: line N: expected ..." for text,
// "PATH: byte OFFSET: ..." for binary data, ErrorKind::InvalidInput.
#include <algorithm>
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <optional>
#include <limits>
#include <unordered_map>

#include "core/color.h"
#include "io/mesh_file.h"
#include "io/plain_io.h"

namespace sdfkit::io {

namespace {

using detail::failAtByte;
using detail::failAtLine;
using detail::MappedFile;
using detail::quote;
using detail::TextCursor;

std::string str(size_t v) { return std::to_string(v); }

/// Materials a reader may create for indices no table names ("material N"); more is a corrupt file.
constexpr size_t kMaxMaterials = 65536;

void finish(mesh::Mesh& m) {
  if (m.materials.empty()) m.materials.push_back(Material{"default"});
  if (m.triangleMaterial.size() != m.triangleCount()) m.triangleMaterial.assign(m.triangleCount(), kDefaultMaterial);
  if (m.normals.size() != m.positions.size()) m.normals.clear();
}

/// A token for a message; an empty one is the end of the line, or of the file (a cut file).
std::string describe(std::string_view token, const TextCursor& c) {
  if (!token.empty()) return quote(token);
  return c.atEnd() ? "the end of the file" : "the end of the line";
}

// ------------------------------------------------------------------------------------------ STL

/// Every triangle is kept (zero-area ones too), corners welded by exact position in order of
/// first appearance.
mesh::Mesh readBinaryStl(const std::string& path, const char* data, size_t triangles) {
  mesh::Mesh out;
  out.indices.reserve(triangles * 3);
  detail::PositionWelder weld(out.positions, triangles / 2 + 16);
  for (size_t t = 0; t < triangles; ++t) {
    const char* rec = data + 84 + 50 * t + 12;  // after the facet normal
    for (int c = 0; c < 3; ++c) {
      Vec3f p;
      std::memcpy(&p, rec + 12 * c, 12);
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
        failAtByte(path, size_t(rec + 12 * c - data), "triangle " + str(t) + " has a corner that is not a finite number");
      out.indices.push_back(weld.index(p));
    }
  }
  finish(out);
  return out;
}

void expectWord(const std::string& path, TextCursor& c, const char* word) {
  const size_t line = c.line;
  const std::string_view t = c.tokenAcrossLines();
  if (t != word)
    failAtLine(path, t.empty() ? line : c.line,
               "expected '" + std::string(word) + "', " + (t.empty() ? std::string("found the end of the file") : "got " + quote(t)));
}

float expectFloat(const std::string& path, TextCursor& c, const char* what) {
  const std::string_view t = c.token();
  float v = 0;
  if (!detail::parseFloat(t, &v)) failAtLine(path, c.line, "expected " + std::string(what) + " (a finite number), got " + describe(t, c));
  return v;
}

/// Skips a solid's name: the rest of its line, up to a "facet" or "endsolid" on the same line
/// (files without line breaks).
void skipSolidName(TextCursor& c) {
  for (;;) {
    const std::string_view t = c.token();
    if (t.empty()) {
      c.nextLine();
      return;
    }
    if (t == "facet" || t == "endsolid") {
      c.p = t.data();
      return;
    }
  }
}

mesh::Mesh readAsciiStl(const std::string& path, const MappedFile& f) {
  mesh::Mesh out;
  TextCursor c{f.data(), f.data() + f.size()};
  detail::PositionWelder weld(out.positions, f.size() / 256 + 16);
  std::vector<uint32_t> loop;
  expectWord(path, c, "solid");
  skipSolidName(c);
  for (;;) {
    const size_t line = c.line;
    const std::string_view t = c.tokenAcrossLines();
    if (t == "endsolid") {
      // The name after endsolid: the rest of the line, up to a following "solid".
      for (std::string_view n = c.token(); !n.empty(); n = c.token())
        if (n == "solid") {
          c.p = n.data();
          break;
        }
      const std::string_view next = c.tokenAcrossLines();
      if (next.empty()) break;
      if (next == "solid") {  // several solids in one file
        skipSolidName(c);
        continue;
      }
      failAtLine(path, c.line, "expected 'solid' or the end of the file after 'endsolid', got " + quote(next));
    }
    if (t != "facet")
      failAtLine(path, t.empty() ? line : c.line,
                 "expected 'facet' or 'endsolid', " + (t.empty() ? std::string("found the end of the file") : "got " + quote(t)));
    // "normal nx ny nz": read past (recomputed from the corners where needed); tokens, not the
    // rest of the line, so that files without line breaks read too.
    expectWord(path, c, "normal");
    for (int k = 0; k < 3; ++k) c.tokenAcrossLines();
    expectWord(path, c, "outer");
    expectWord(path, c, "loop");
    loop.clear();
    for (;;) {
      const size_t at = c.line;
      const std::string_view v = c.tokenAcrossLines();
      if (v != "vertex") {
        if (v != "endloop")
          failAtLine(path, v.empty() ? at : c.line,
                     "expected 'vertex' or 'endloop', " + (v.empty() ? std::string("found the end of the file") : "got " + quote(v)));
        break;
      }
      Vec3f p;
      p.x = expectFloat(path, c, "x");
      p.y = expectFloat(path, c, "y");
      p.z = expectFloat(path, c, "z");
      loop.push_back(weld.index(p));
    }
    if (loop.size() < 3) failAtLine(path, c.line, "expected at least 3 vertices in a facet's loop, got " + str(loop.size()));
    for (size_t k = 1; k + 1 < loop.size(); ++k) out.indices.insert(out.indices.end(), {loop[0], loop[k], loop[k + 1]});
    expectWord(path, c, "endfacet");
  }
  finish(out);
  return out;
}

// ------------------------------------------------------------------------------------------ PLY

enum class PlyType { Int8, Uint8, Int16, Uint16, Int32, Uint32, Float32, Float64 };

bool plyType(std::string_view t, PlyType* out) {
  static const std::pair<const char*, PlyType> names[] = {
      {"char", PlyType::Int8},     {"int8", PlyType::Int8},     {"uchar", PlyType::Uint8},     {"uint8", PlyType::Uint8},
      {"short", PlyType::Int16},   {"int16", PlyType::Int16},   {"ushort", PlyType::Uint16},   {"uint16", PlyType::Uint16},
      {"int", PlyType::Int32},     {"int32", PlyType::Int32},   {"uint", PlyType::Uint32},     {"uint32", PlyType::Uint32},
      {"float", PlyType::Float32}, {"float32", PlyType::Float32}, {"double", PlyType::Float64}, {"float64", PlyType::Float64}};
  for (const auto& [name, type] : names)
    if (t == name) return *out = type, true;
  return false;
}

size_t plySize(PlyType t) {
  switch (t) {
    case PlyType::Int8: case PlyType::Uint8: return 1;
    case PlyType::Int16: case PlyType::Uint16: return 2;
    case PlyType::Int32: case PlyType::Uint32: case PlyType::Float32: return 4;
    case PlyType::Float64: return 8;
  }
  return 4;
}

bool plyInteger(PlyType t) { return t != PlyType::Float32 && t != PlyType::Float64; }

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::Float32;
  bool list = false;
  PlyType countType = PlyType::Uint8;
};

struct PlyElement {
  std::string name;
  size_t count = 0;
  size_t line = 0;
  std::vector<PlyProperty> properties;
};

enum class PlyFormat { Ascii, BinaryLittle, BinaryBig };

/// One value of a binary PLY body as double (exact for every PLY integer type).
double readBinaryValue(const char* p, PlyType t, bool bigEndian) {
  unsigned char b[8];
  const size_t n = plySize(t);
  std::memcpy(b, p, n);
  if (bigEndian) std::reverse(b, b + n);
  switch (t) {
    case PlyType::Int8: return double(int8_t(b[0]));
    case PlyType::Uint8: return double(b[0]);
    case PlyType::Int16: { int16_t v; std::memcpy(&v, b, 2); return v; }
    case PlyType::Uint16: { uint16_t v; std::memcpy(&v, b, 2); return v; }
    case PlyType::Int32: { int32_t v; std::memcpy(&v, b, 4); return v; }
    case PlyType::Uint32: { uint32_t v; std::memcpy(&v, b, 4); return v; }
    case PlyType::Float32: { float v; std::memcpy(&v, b, 4); return double(v); }
    case PlyType::Float64: { double v; std::memcpy(&v, b, 8); return v; }
  }
  return 0;
}

/// The body of a PLY file, value by value: binary (with byte offsets) or ASCII (with lines).
class PlyBody {
 public:
  PlyBody(const std::string& path, const char* base, const char* begin, const char* end, PlyFormat format)
      : path_(path), base_(base), p_(begin), end_(end), format_(format), text_{begin, end} {
    text_.line = 0;
  }
  void setLine(size_t line) { text_.line = line; }
  size_t offset() const { return size_t((format_ == PlyFormat::Ascii ? text_.p : p_) - base_); }
  size_t line() const { return text_.line; }
  bool ascii() const { return format_ == PlyFormat::Ascii; }
  size_t remaining() const { return size_t(end_ - (ascii() ? text_.p : p_)); }

  /// The next value of element `kind` number `index` (named in messages). Floats of a float property are
  /// read as float (exact round trip); everything else as double.
  double value(PlyType t, const std::string& kind, size_t index) {
    if (ascii()) {
      auto what = [&] { return kind + " " + str(index); };
      const std::string_view tok = text_.tokenAcrossLines();
      if (tok.empty()) failAtLine(path_, text_.line, "expected a value of " + what() + ", found the end of the file");
      if (plyInteger(t)) {
        long long v = 0;
        if (!detail::parseInt(tok, &v)) failAtLine(path_, text_.line, "expected an integer for " + what() + ", got " + quote(tok));
        return double(v);
      }
      if (t == PlyType::Float32) {
        float v = 0;
        if (!detail::parseFloat(tok, &v)) failAtLine(path_, text_.line, "expected a finite number for " + what() + ", got " + quote(tok));
        return double(v);
      }
      double v = 0;
      if (!detail::parseDouble(tok, &v)) failAtLine(path_, text_.line, "expected a finite number for " + what() + ", got " + quote(tok));
      return v;
    }
    const size_t n = plySize(t);
    if (size_t(end_ - p_) < n) failAtByte(path_, offset(), "truncated: " + kind + " " + str(index) + " ends past the end of the file");
    const double v = readBinaryValue(p_, t, format_ == PlyFormat::BinaryBig);
    p_ += n;
    return v;
  }
  /// Skips a list's items (a bounds check first: a count may claim more than the file holds).
  void skip(PlyType t, size_t count, const std::string& kind, size_t index) {
    if (ascii()) {
      for (size_t i = 0; i < count; ++i) value(t, kind, index);
      return;
    }
    if (size_t(end_ - p_) / plySize(t) < count)
      failAtByte(path_, offset(), "truncated: " + kind + " " + str(index) + " ends past the end of the file");
    p_ += count * plySize(t);
  }
  [[noreturn]] void fail(const std::string& what) const { failAt(offset(), what); }
  /// Binary: at `byteOffset` (where the value began); ASCII: at the current line.
  [[noreturn]] void failAt(size_t byteOffset, const std::string& what) const {
    if (ascii()) failAtLine(path_, text_.line, what);
    failAtByte(path_, byteOffset, what);
  }

 private:
  const std::string& path_;
  const char* base_;
  const char* p_;
  const char* end_;
  PlyFormat format_;
  TextCursor text_;
};

/// A non-negative whole number held in a long double, in full digits (counts beyond 2^64 included:
/// a cast to an integer type would be undefined there).
std::string wholeNumber(long double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.0Lf", v);
  return buf;
}

/// A PLY header: the body's format and its elements in order.
struct PlyHeader {
  PlyFormat format = PlyFormat::Ascii;
  std::vector<PlyElement> elements;
};

/// "comment material I R G B METALLIC ROUGHNESS NAME" (sdfkit's writer): one row of the material
/// table, appended to `materials` when I is its next number. The cursor is after "comment".
void readPlyMaterialComment(TextCursor& c, std::vector<Material>& materials) {
  if (c.token() != "material") return;
  long long index = -1;
  double v[5];
  bool ok = detail::parseInt(c.token(), &index) && index == (long long)materials.size();
  for (double& x : v) ok = ok && detail::parseDouble(c.token(), &x);
  c.skipBlanks();
  const char* nameAt = c.p;
  while (c.p < c.end && *c.p != '\n') ++c.p;
  std::string name(nameAt, size_t(c.p - nameAt));
  while (!name.empty() && TextCursor::isBlank(name.back())) name.pop_back();
  if (ok && materials.size() < kMaxMaterials) materials.push_back(Material{name, {v[0], v[1], v[2]}, v[3], v[4]});
}

/// "property TYPE NAME" or "property list COUNT_TYPE TYPE NAME"; the cursor is after "property".
PlyProperty readPlyProperty(const std::string& path, TextCursor& c) {
  PlyProperty prop;
  std::string_view t = c.token();
  if (t == "list") {
    prop.list = true;
    const std::string_view ct = c.token();
    if (!plyType(ct, &prop.countType) || !plyInteger(prop.countType))
      failAtLine(path, c.line, "expected an integer type for the list's count, got " + describe(ct, c));
    t = c.token();
  }
  if (!plyType(t, &prop.type))
    failAtLine(path, c.line, "expected a property type (char, uchar, short, ushort, int, uint, float, double), got " + describe(t, c));
  prop.name = std::string(c.token());
  if (prop.name.empty()) failAtLine(path, c.line, "expected the property's name");
  return prop;
}

/// The header up to and including end_header (the cursor is left at the body); sdfkit's
/// material comments go to `materials`.
PlyHeader readPlyHeader(const std::string& path, TextCursor& c, std::vector<Material>& materials) {
  if (c.token() != "ply" || !c.atLineEnd()) failAtLine(path, 1, "expected a PLY header (the file does not start with \"ply\")");
  c.nextLine();
  std::optional<PlyFormat> format;
  PlyHeader header;
  for (;;) {
    if (c.atEnd()) failAtLine(path, c.line, "expected end_header, found the end of the file");
    const std::string_view kw = c.token();
    if (kw == "end_header") {
      c.nextLine();
      break;
    }
    if (kw == "format") {
      const std::string_view what = c.token();
      if (what == "ascii") format = PlyFormat::Ascii;
      else if (what == "binary_little_endian") format = PlyFormat::BinaryLittle;
      else if (what == "binary_big_endian") format = PlyFormat::BinaryBig;
      else failAtLine(path, c.line, "expected format ascii, binary_little_endian or binary_big_endian, got " + describe(what, c));
    } else if (kw == "comment") {
      readPlyMaterialComment(c, materials);
    } else if (kw == "obj_info" || kw.empty()) {
      // ignored
    } else if (kw == "element") {
      PlyElement e;
      e.name = std::string(c.token());
      e.line = c.line;
      const std::string_view count = c.token();
      long long n = -1;
      if (e.name.empty() || !detail::parseInt(count, &n) || n < 0)
        failAtLine(path, c.line, "expected 'element NAME COUNT' with a non-negative integer count, got " + describe(count, c));
      e.count = size_t(n);
      header.elements.push_back(std::move(e));
    } else if (kw == "property") {
      if (header.elements.empty()) failAtLine(path, c.line, "expected an element line before the first property");
      header.elements.back().properties.push_back(readPlyProperty(path, c));
    } else {
      failAtLine(path, c.line, "expected format, element, property, comment, obj_info or end_header, got " + quote(kw));
    }
    c.nextLine();
  }
  if (!format) failAtLine(path, c.line - 1, "expected a format line before end_header");
  header.format = *format;
  return header;
}

/// The counts must fit the bytes after the header, before anything is allocated: binary, each
/// element needs at least its scalars and its lists' counts; ASCII, two characters per property
/// (a digit and a separator).
void checkPlyCountsFit(const std::string& path, const PlyHeader& header, size_t bodyBytes) {
  const bool binary = header.format != PlyFormat::Ascii;
  long double need = 0;
  size_t firstOver = 0;  // the line of the element from which the counts exceed the file
  std::string counts;
  for (const PlyElement& e : header.elements) {
    counts += (counts.empty() ? "" : ", ") + str(e.count) + " " + e.name;
    size_t minBytes = 0;
    for (const PlyProperty& p : e.properties) minBytes += binary ? plySize(p.list ? p.countType : p.type) : 2;
    need += (long double)e.count * (long double)std::max<size_t>(1, minBytes);
    if (need > (long double)bodyBytes && !firstOver) firstOver = e.line;
  }
  if (firstOver)
    failAtLine(path, firstOver, "the counts do not fit the file: the header declares " + counts +
                                    " elements, which need at least " + wholeNumber(need) +
                                    " bytes; the file holds " + str(bodyBytes) + " bytes after its header");
}

/// Which property of an element sdfkit reads, by number (-1: absent): a vertex's x y z and
/// nx ny nz scalars, a face's index list and material scalar.
struct PlyRoles {
  int x = -1, y = -1, z = -1, nx = -1, ny = -1, nz = -1, red = -1, green = -1, blue = -1, indices = -1, material = -1;
  bool normals() const { return nx >= 0 && ny >= 0 && nz >= 0; }
  bool colours() const { return red >= 0 && green >= 0 && blue >= 0; }
};

PlyRoles plyRoles(const PlyElement& e) {
  const bool isVertex = e.name == "vertex", isFace = e.name == "face";
  PlyRoles r;
  for (size_t i = 0; i < e.properties.size(); ++i) {
    const PlyProperty& p = e.properties[i];
    const int k = int(i);
    if (isVertex && !p.list) {
      if (p.name == "x") r.x = k;
      if (p.name == "y") r.y = k;
      if (p.name == "z") r.z = k;
      if (p.name == "nx") r.nx = k;
      if (p.name == "ny") r.ny = k;
      if (p.name == "nz") r.nz = k;
      if (p.name == "red") r.red = k;
      if (p.name == "green") r.green = k;
      if (p.name == "blue") r.blue = k;
    }
    if (isFace && p.list && plyInteger(p.type) && (p.name == "vertex_indices" || p.name == "vertex_index")) r.indices = k;
    if (isFace && !p.list && plyInteger(p.type) && p.name == "material") r.material = k;
  }
  return r;
}

/// Reads the list property `p` of element e's item i into `poly` when it is the face's index list
/// (`wanted`), else skips it; every index is checked against the vertex count nv.
void readPlyList(PlyBody& body, const PlyElement& e, const PlyProperty& p, size_t i, bool wanted, size_t nv,
                 std::vector<uint32_t>& poly) {
  const bool binary = !body.ascii();
  const size_t countAt = body.offset();
  const double n = body.value(p.countType, e.name, i);
  if (n < 0) body.fail(e.name + " " + str(i) + ": expected a non-negative list count, got " + std::to_string((long long)n));
  const size_t count = size_t(n);
  if (!wanted) {
    body.skip(p.type, count, e.name, i);
    return;
  }
  if (count < 3) body.fail("face " + str(i) + " has " + str(count) + " vertex indices; expected at least 3");
  if (binary ? count > body.remaining() / plySize(p.type) : count > body.remaining() / 2 + 1)
    body.failAt(countAt, "truncated: face " + str(i) + " declares " + str(count) + " vertex indices, more than the file holds");
  poly.clear();
  for (size_t j = 0; j < count; ++j) {
    const size_t at = body.offset();
    const double v = body.value(p.type, e.name, i);
    if (!(v >= 0 && v < double(nv)))
      body.failAt(at, "face " + str(i) + " refers to vertex " + std::to_string((long long)v) + "; expected an index below " + str(nv));
    poly.push_back(uint32_t(v));
  }
}

/// Reads every item of element e into `out`: vertices (positions, normals when all three are
/// there), faces (fanned into triangles, with their material), anything else skipped.
void readPlyElement(const std::string& path, PlyBody& body, const PlyElement& e, const PlyRoles& roles,
                    mesh::Mesh& out) {
  const bool isVertex = e.name == "vertex", isFace = e.name == "face";
  const size_t nv = out.positions.size();
  double vals[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  const int valueOf[9] = {roles.x, roles.y, roles.z, roles.nx, roles.ny, roles.nz, roles.red, roles.green, roles.blue};
  // Colours: integer properties are bytes (0-255), float ones fractions; both display (sRGB)
  // values, read back to Mesh::colors' linear values.
  float colourScale[3] = {1.0f, 1.0f, 1.0f};
  for (int j = 0; j < 3 && roles.colours(); ++j)
    colourScale[j] = plyInteger(e.properties[size_t(valueOf[6 + j])].type) ? 1.0f / 255.0f : 1.0f;
  auto linear = [](double srgb) { return float(linearFromSrgb(srgb)); };
  std::vector<uint32_t> poly;
  for (size_t i = 0; i < e.count; ++i) {
    const size_t startOffset = body.offset();
    int32_t material = kDefaultMaterial;
    for (size_t k = 0; k < e.properties.size(); ++k) {
      const PlyProperty& p = e.properties[k];
      const int ki = int(k);
      if (p.list) {
        readPlyList(body, e, p, i, ki == roles.indices, nv, poly);
        continue;
      }
      const size_t at = body.offset();
      const double v = body.value(p.type, e.name, i);
      if (isVertex) {
        for (int j = 0; j < 9; ++j)
          if (ki == valueOf[j]) {
            vals[j] = v;
            break;
          }
      } else if (ki == roles.material) {
        if (!(v >= 0 && v < double(kMaxMaterials)))
          body.failAt(at, "face " + str(i) + " has material " + std::to_string((long long)v) + "; expected 0 to " + str(kMaxMaterials - 1));
        material = int32_t(v);
      }
    }
    if (isVertex) {
      const Vec3f p{float(vals[0]), float(vals[1]), float(vals[2])};
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
        char text[160];
        std::snprintf(text, sizeof text, "vertex %zu is not a finite point (%g, %g, %g)", i, vals[0], vals[1], vals[2]);
        if (!body.ascii()) failAtByte(path, startOffset, text);
        body.fail(text);
      }
      out.positions[i] = p;
      if (!out.normals.empty()) out.normals[i] = Vec3f(float(vals[3]), float(vals[4]), float(vals[5]));
      if (!out.colors.empty())
        out.colors[i] = Vec3f(linear(vals[6] * colourScale[0]), linear(vals[7] * colourScale[1]), linear(vals[8] * colourScale[2]));
    } else if (isFace) {
      for (size_t k = 1; k + 1 < poly.size(); ++k) {
        out.indices.insert(out.indices.end(), {poly[0], poly[k], poly[k + 1]});
        if (roles.material >= 0) out.triangleMaterial.push_back(material);
      }
    }
  }
}

mesh::Mesh readPly(const std::string& path) {
  MappedFile f(path);
  TextCursor c{f.data(), f.data() + f.size()};
  mesh::Mesh out;
  const PlyHeader header = readPlyHeader(path, c, out.materials);
  checkPlyCountsFit(path, header, size_t(f.data() + f.size() - c.p));

  PlyBody body(path, f.data(), c.p, f.data() + f.size(), header.format);
  body.setLine(c.line);
  bool sawVertices = false;
  for (const PlyElement& e : header.elements) {
    const PlyRoles roles = plyRoles(e);
    if (e.name == "vertex") {
      if (roles.x < 0 || roles.y < 0 || roles.z < 0)
        failAtLine(path, e.line, "expected float or double properties x, y and z of element vertex");
      sawVertices = true;
      out.positions.resize(e.count);
      if (roles.normals()) out.normals.resize(e.count);
      if (roles.colours()) out.colors.resize(e.count);
    }
    if (e.name == "face") {
      if (roles.indices < 0) failAtLine(path, e.line, "expected a list property vertex_indices of element face");
      if (!sawVertices && e.count) failAtLine(path, e.line, "expected element vertex before element face");
      if (uint64_t(e.count) * 12 <= uint64_t(f.size()) * 4) out.indices.reserve(e.count * 3);
      if (roles.material >= 0) out.triangleMaterial.reserve(e.count);
    }
    readPlyElement(path, body, e, roles, out);
  }
  if (out.materials.empty()) out.materials.push_back(Material{"default"});
  for (int32_t m : out.triangleMaterial)
    while (size_t(m) >= out.materials.size()) out.materials.push_back(Material{"material " + str(out.materials.size())});
  finish(out);
  return out;
}

// ------------------------------------------------------------------------------------------ OBJ

/// The materials of an .mtl file in order (newmtl, Kd, Pm, Pr; everything else ignored). A
/// missing or unreadable file gives none: the .obj's geometry does not depend on it.
std::vector<Material> readMtl(const std::string& path) {
  std::vector<Material> out;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return out;
  try {
    MappedFile f(path);
    TextCursor c{f.data(), f.data() + f.size()};
    while (!c.atEnd() && out.size() < kMaxMaterials) {
      const std::string_view kw = c.token();
      if (kw == "newmtl") {
        c.skipBlanks();
        const char* at = c.p;
        while (c.p < c.end && *c.p != '\n') ++c.p;
        std::string name(at, size_t(c.p - at));
        while (!name.empty() && TextCursor::isBlank(name.back())) name.pop_back();
        out.push_back(Material{name});
      } else if (!out.empty() && (kw == "Kd" || kw == "Pm" || kw == "Pr")) {
        double v[3] = {0, 0, 0};
        const int n = kw == "Kd" ? 3 : 1;
        bool ok = true;
        for (int i = 0; i < n; ++i) ok = ok && detail::parseDouble(c.token(), &v[i]);
        if (ok && kw == "Kd") out.back().baseColor = {v[0], v[1], v[2]};
        if (ok && kw == "Pm") out.back().metallic = v[0];
        if (ok && kw == "Pr") out.back().roughness = v[0];
      }
      c.nextLine();
    }
  } catch (const Error&) {
    out.clear();
  }
  return out;
}

std::string restOfLine(TextCursor& c) {
  c.skipBlanks();
  const char* at = c.p;
  while (c.p < c.end && *c.p != '\n' && *c.p != '#') ++c.p;
  std::string s(at, size_t(c.p - at));
  while (!s.empty() && TextCursor::isBlank(s.back())) s.pop_back();
  return s;
}

mesh::Mesh readObj(const std::string& path) {
  MappedFile f(path);
  TextCursor c{f.data(), f.data() + f.size()};
  mesh::Mesh out;
  out.materials.push_back(Material{"default"});
  std::unordered_map<std::string, int32_t> materialByName{{"default", 0}};
  bool mtlRead = false;
  std::vector<Vec3f> normals;
  bool normalsPerVertex = true;  // every corner's normal index equals its vertex index
  int32_t material = kDefaultMaterial;
  std::vector<uint32_t> poly;
  auto resolve = [&](std::string_view t, size_t count, const char* what) -> size_t {
    long long n = 0;
    if (!detail::parseInt(t, &n) || n == 0 || (n > 0 && size_t(n) > count) || (n < 0 && size_t(-n) > count))
      failAtLine(path, c.line, "expected a " + std::string(what) + " index from 1 to " + str(count) + " (or -" + str(count) +
                                   " to -1), got " + quote(t));
    return n > 0 ? size_t(n - 1) : count - size_t(-n);
  };
  while (!c.atEnd()) {
    const std::string_view kw = c.token();
    if (kw == "v" || kw == "vn") {
      Vec3f p;
      for (int k = 0; k < 3; ++k) {
        const std::string_view t = c.token();
        if (!detail::parseFloat(t, &p[k]))
          failAtLine(path, c.line, std::string("expected ") + (kw == "v" ? "x y z" : "a normal's x y z") +
                                       " (finite numbers), got " + describe(t, c));
      }
      if (kw == "v") out.positions.push_back(p);
      else normals.push_back(p);
    } else if (kw == "f") {
      poly.clear();
      for (;;) {
        const std::string_view t = c.token();
        if (t.empty() || t[0] == '#') break;
        const size_t slash = t.find('/');
        poly.push_back(uint32_t(resolve(t.substr(0, slash), out.positions.size(), "vertex")));
        bool normal = false;
        if (slash != std::string_view::npos) {
          const std::string_view rest = t.substr(slash + 1);
          const size_t slash2 = rest.find('/');
          if (slash2 != std::string_view::npos && slash2 + 1 < rest.size()) {
            normal = true;
            if (resolve(rest.substr(slash2 + 1), normals.size(), "normal") != poly.back()) normalsPerVertex = false;
          }
        }
        if (!normal) normalsPerVertex = false;
      }
      if (poly.size() < 3) failAtLine(path, c.line, "expected a face of at least 3 vertices, got " + str(poly.size()));
      for (size_t k = 1; k + 1 < poly.size(); ++k) {
        out.indices.insert(out.indices.end(), {poly[0], poly[k], poly[k + 1]});
        out.triangleMaterial.push_back(material);
      }
    } else if (kw == "mtllib" && !mtlRead) {
      mtlRead = true;
      const std::string name = restOfLine(c);
      const std::vector<Material> mtl = readMtl((std::filesystem::path(path).parent_path() / name).string());
      // The first material of the .mtl is material 0 (sdfkit writes the default material first).
      for (size_t i = 0; i < mtl.size(); ++i) {
        if (materialByName.count(mtl[i].name)) continue;
        if (i == 0 && out.materials.size() == 1 && out.triangleMaterial.empty()) {
          materialByName.erase(out.materials[0].name);
          out.materials[0] = mtl[0];
          materialByName[mtl[0].name] = 0;
        } else {
          materialByName[mtl[i].name] = int32_t(out.materials.size());
          out.materials.push_back(mtl[i]);
        }
      }
    } else if (kw == "usemtl") {
      const std::string name = restOfLine(c);
      auto it = materialByName.find(name);
      if (it == materialByName.end()) {
        if (out.materials.size() >= kMaxMaterials) failAtLine(path, c.line, "expected at most " + str(kMaxMaterials) + " materials");
        it = materialByName.emplace(name, int32_t(out.materials.size())).first;
        out.materials.push_back(Material{name});
      }
      material = it->second;
    }
    // Everything else (comments, vt, g, o, s, l, unknown statements) is ignored.
    c.nextLine();
  }
  if (normalsPerVertex && !out.indices.empty() && normals.size() == out.positions.size()) out.normals = std::move(normals);
  finish(out);
  return out;
}

// ------------------------------------------------------------------------------------------ OFF

/// Moves to the next line holding data (blank lines and '#' comments skipped); false at the end.
bool nextDataLine(TextCursor& c) {
  for (;;) {
    c.skipBlanks();
    if (c.atEnd()) return false;
    if (*c.p == '\n' || *c.p == '#') {
      c.nextLine();
      continue;
    }
    return true;
  }
}

/// The next token of this line, "" at its end or at a comment.
std::string_view offToken(TextCursor& c) {
  const std::string_view t = c.token();
  if (!t.empty() && t[0] == '#') {
    c.p = t.data();
    return {};
  }
  return t;
}


mesh::Mesh readOff(const std::string& path) {
  MappedFile f(path);
  TextCursor c{f.data(), f.data() + f.size()};
  if (!nextDataLine(c)) failAtLine(path, c.line, "expected an OFF header, found only comments");
  const std::string_view magic = offToken(c);
  // [ST][C][N][4][n]OFF: texture coordinates, colours and normals follow the coordinates on a
  // vertex line and are skipped; 4OFF and nOFF are not 3D.
  bool ok = magic.size() >= 3 && magic.substr(magic.size() - 3) == "OFF";
  if (ok) {
    std::string_view prefix = magic.substr(0, magic.size() - 3);
    if (prefix.substr(0, 2) == "ST") prefix.remove_prefix(2);
    if (!prefix.empty() && prefix[0] == 'C') prefix.remove_prefix(1);
    if (!prefix.empty() && prefix[0] == 'N') prefix.remove_prefix(1);
    if (!prefix.empty() && (prefix[0] == '4' || prefix[0] == 'n'))
      failAtLine(path, c.line, "expected a 3D OFF file, got " + quote(magic));
    ok = prefix.empty();
  }
  if (!ok) failAtLine(path, c.line, "expected an OFF header (OFF, COFF, NOFF, CNOFF or STOFF), got " + quote(magic));
  std::string_view t = offToken(c);
  if (t == "BINARY") failAtLine(path, c.line, "expected an ASCII OFF file; binary OFF is not supported");
  if (t.empty()) {
    c.nextLine();
    if (!nextDataLine(c)) failAtLine(path, c.line, "expected the vertex, face and edge counts, found the end of the file");
    t = offToken(c);
  }
  const size_t countsLine = c.line;
  long long nv = -1, nf = -1;
  const std::string_view t2 = offToken(c);
  if (!detail::parseInt(t, &nv) || !detail::parseInt(t2, &nf) || nv < 0 || nf < 0)
    failAtLine(path, countsLine, "expected the vertex, face and edge counts (non-negative integers), got " + describe(t, c) + " " + describe(t2, c));
  c.nextLine();
  // At least "0 0 0\n" per vertex and "3 0 1 2\n" per face.
  const size_t bodyBytes = size_t(c.end - c.p);
  const long double need = 6.0L * (long double)nv + 8.0L * (long double)nf;
  if (need > (long double)bodyBytes)
    failAtLine(path, countsLine, "the counts do not fit the file: the header declares " + std::to_string(nv) + " vertices and " +
                                     std::to_string(nf) + " faces, which need at least " +
                                     wholeNumber(need) + " bytes; the file holds " + str(bodyBytes) +
                                     " bytes after its header");
  mesh::Mesh out;
  out.positions.resize(size_t(nv));
  out.indices.reserve(size_t(nf) * 3);
  for (size_t i = 0; i < size_t(nv); ++i) {
    if (!nextDataLine(c)) failAtLine(path, c.line, "expected vertex " + str(i) + " of " + str(size_t(nv)) + ", found the end of the file");
    for (int k = 0; k < 3; ++k) {
      const std::string_view v = offToken(c);
      if (!detail::parseFloat(v, &out.positions[i][k]))
        failAtLine(path, c.line, "expected vertex " + str(i) + "'s x y z (finite numbers), got " + describe(v, c));
    }
    c.nextLine();  // colours, normals, texture coordinates
  }
  std::vector<uint32_t> poly;
  for (size_t i = 0; i < size_t(nf); ++i) {
    if (!nextDataLine(c)) failAtLine(path, c.line, "expected face " + str(i) + " of " + str(size_t(nf)) + ", found the end of the file");
    const std::string_view nt = offToken(c);
    long long n = 0;
    if (!detail::parseInt(nt, &n) || n < 3 || size_t(n) > size_t(c.end - c.p) / 2 + 1)
      failAtLine(path, c.line, "expected face " + str(i) + "'s vertex count (3 or more, each index following it), got " + describe(nt, c));
    poly.clear();
    for (long long k = 0; k < n; ++k) {
      const std::string_view v = offToken(c);
      long long idx = -1;
      if (!detail::parseInt(v, &idx) || idx < 0 || idx >= nv)
        failAtLine(path, c.line, "expected a vertex index from 0 to " + std::to_string(nv - 1) + ", got " + describe(v, c));
      poly.push_back(uint32_t(idx));
    }
    for (size_t k = 1; k + 1 < poly.size(); ++k) out.indices.insert(out.indices.end(), {poly[0], poly[k], poly[k + 1]});
    c.nextLine();  // a face colour
  }
  finish(out);
  return out;
}

mesh::Mesh readStl(const std::string& path) {
  MappedFile f(path);
  const size_t size = f.size();
  uint32_t n = 0;
  if (size >= 84) std::memcpy(&n, f.data() + 80, 4);
  if (size >= 84 && 84 + 50 * uint64_t(n) == size) return readBinaryStl(path, f.data(), n);
  // ASCII: "solid" first, and text (binary headers may start with "solid" too, their data has NUL bytes).
  size_t at = 0;
  while (at < size && TextCursor::isBlank(f.data()[at])) ++at;
  const bool ascii = size - at >= 5 && std::memcmp(f.data() + at, "solid", 5) == 0 &&
                     !std::memchr(f.data(), 0, std::min<size_t>(size, 4096));
  if (ascii) return readAsciiStl(path, f);
  if (size < 84) failAtByte(path, 0, "truncated binary STL: the file has " + str(size) + " bytes, less than its 84-byte header");
  failAtByte(path, 80, "broken binary STL: the header declares " + str(n) + " triangles (" + std::to_string(84 + 50 * uint64_t(n)) +
                           " bytes) but the file has " + str(size) + " bytes");
}

}  // namespace

mesh::Mesh readPlainMesh(const std::string& path, MeshFormat format) {
  switch (format) {
    case MeshFormat::Stl: return readStl(path);
    case MeshFormat::Ply: return readPly(path);
    case MeshFormat::Obj: return readObj(path);
    case MeshFormat::Off: return readOff(path);
    case MeshFormat::Glb:
    case MeshFormat::Gltf:
      break;
  }
  throw Error(ErrorKind::Internal, path + ": readPlainMesh called for a glTF file");
}

}  // namespace sdfkit::io
