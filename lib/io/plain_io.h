#pragma once
// Internal to lib/io (not installed): what the STL, PLY, OBJ and OFF writers and readers share.
// Output goes through a 4 MiB buffer to one FILE* (numbers by std::to_chars: locale-independent,
// shortest round-trip for floats, so the same mesh gives the same bytes); input is one read-only
// mapping of the whole file, parsed in one pass (numbers by std::from_chars), with line numbers
// for ASCII messages and byte offsets for binary ones.
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "core/error.h"
#include "core/math.h"

namespace sdfkit::io::detail {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the binary writers and readers assume a little-endian host");

/// Buffered writer to one file. Not thread-safe (one per file). close() reports write errors
/// as Error(Io) naming the target (the user's path, not the temporary's).
class OutBuffer {
 public:
  static constexpr size_t kBufferBytes = size_t(4) << 20;
  OutBuffer(const std::string& tmpPath, const std::string& targetPath);
  ~OutBuffer();
  OutBuffer(const OutBuffer&) = delete;
  OutBuffer& operator=(const OutBuffer&) = delete;

  /// Room for n more bytes in the buffer (n <= kBufferBytes); flushes when needed.
  char* reserve(size_t n) {
    if (used_ + n > buf_.size()) flush();
    return buf_.data() + used_;
  }
  void commit(char* end) { used_ = size_t(end - buf_.data()); }
  void put(std::string_view s);
  void put(char c) { *reserve(1) = c, ++used_; }
  template <class T>
  void putRaw(const T& v) {
    char* p = reserve(sizeof(T));
    std::memcpy(p, &v, sizeof(T));
    used_ += sizeof(T);
  }
  /// Writes bytes straight to the file (after what the buffer holds), without copying them.
  void write(const char* data, size_t n);
  /// Flushes, closes and throws Error(Io) if anything failed.
  void close();

  /// Shortest text that reads back as the same float (std::to_chars), e.g. "0.1", "-1e-05".
  static char* formatFloat(char* p, float v) { return std::to_chars(p, p + 32, v).ptr; }
  static char* formatDouble(char* p, double v) { return std::to_chars(p, p + 32, v).ptr; }
  static char* formatUint(char* p, uint64_t v) { return std::to_chars(p, p + 24, v).ptr; }

 private:
  void flush();
  std::vector<char> buf_;
  size_t used_ = 0;
  std::FILE* file_ = nullptr;
  std::string target_;
};

/// A whole input file, mapped read-only (or empty). Throws Error(Io) when it cannot be opened
/// and Error(InvalidInput) "PATH: the file is empty" for an empty file.
class MappedFile {
 public:
  explicit MappedFile(const std::string& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  const char* data() const { return data_; }
  size_t size() const { return size_; }

 private:
  const char* data_ = nullptr;
  size_t size_ = 0;
};

/// Quotes at most 40 bytes of a token for a message, with bytes that are not printable ASCII
/// as \xNN (messages stay one short line whatever the input holds).
std::string quote(std::string_view token);

/// Error(InvalidInput) "PATH: line N: WHAT".
[[noreturn]] void failAtLine(const std::string& path, size_t line, const std::string& what);
/// Error(InvalidInput) "PATH: byte OFFSET: WHAT".
[[noreturn]] void failAtByte(const std::string& path, size_t offset, const std::string& what);

/// A cursor over text: tokens separated by spaces, tabs and carriage returns; newlines counted.
struct TextCursor {
  const char* p;
  const char* end;
  size_t line = 1;

  static bool isBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }
  void skipBlanks() {
    while (p < end && isBlank(*p)) ++p;
  }
  /// At the end of the line (after blanks) or of the file.
  bool atLineEnd() {
    skipBlanks();
    return p >= end || *p == '\n';
  }
  bool atEnd() const { return p >= end; }
  /// Moves past the next newline (or to the end).
  void nextLine() {
    const void* nl = p < end ? std::memchr(p, '\n', size_t(end - p)) : nullptr;
    if (nl) {
      p = static_cast<const char*>(nl) + 1;
      ++line;
    } else {
      p = end;
    }
  }
  /// The next token on this line ("" at the end of the line).
  std::string_view token() {
    skipBlanks();
    const char* s = p;
    while (p < end && *p != '\n' && !isBlank(*p)) ++p;
    return std::string_view(s, size_t(p - s));
  }
  /// The next token across lines (skipping empty lines); "" at the end of the file.
  std::string_view tokenAcrossLines() {
    for (;;) {
      skipBlanks();
      if (p >= end) return {};
      if (*p == '\n') {
        ++p;
        ++line;
        continue;
      }
      return token();
    }
  }
};

/// A finite float from a whole token (a leading '+' allowed); false otherwise.
bool parseFloat(std::string_view token, float* out);
bool parseDouble(std::string_view token, double* out);
/// An integer from a whole token (a leading '+' allowed).
bool parseInt(std::string_view token, long long* out);

/// Welds corners by exact position (their 12 bytes), in order of first appearance: the index
/// of a position, appending it to positions when new. Open addressing over indices into
/// positions; grows as needed.
class PositionWelder {
 public:
  PositionWelder(std::vector<Vec3f>& positions, size_t expectedVertices);
  uint32_t index(const Vec3f& p);

 private:
  static uint64_t hash(const Vec3f& p);
  void grow();
  std::vector<Vec3f>& positions_;
  std::vector<uint32_t> table_;  ///< index + 1; 0 is empty
  size_t mask_ = 0;
};

}  // namespace sdfkit::io::detail
