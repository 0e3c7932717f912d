#include "io/plain_io.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>

namespace sdfkit::io::detail {

OutBuffer::OutBuffer(const std::string& tmpPath, const std::string& targetPath)
    : buf_(kBufferBytes), target_(targetPath) {
  file_ = std::fopen(tmpPath.c_str(), "wb");
  if (!file_) throw Error(ErrorKind::Io, targetPath + ": cannot open for writing: " + std::strerror(errno));
  std::setvbuf(file_, nullptr, _IONBF, 0);  // this buffer is the only one
}

OutBuffer::~OutBuffer() {
  if (file_) std::fclose(file_);
}

void OutBuffer::flush() {
  if (used_ && file_ && std::fwrite(buf_.data(), 1, used_, file_) != used_)
    throw Error(ErrorKind::Io, target_ + ": write failed (disk full?)");
  used_ = 0;
}

void OutBuffer::put(std::string_view s) {
  while (!s.empty()) {
    const size_t n = std::min(s.size(), buf_.size());
    std::memcpy(reserve(n), s.data(), n);
    used_ += n;
    s.remove_prefix(n);
  }
}

void OutBuffer::write(const char* data, size_t n) {
  flush();
  if (n && std::fwrite(data, 1, n, file_) != n) throw Error(ErrorKind::Io, target_ + ": write failed (disk full?)");
}

void OutBuffer::close() {
  flush();
  std::FILE* f = file_;
  file_ = nullptr;
  const bool bad = std::ferror(f) != 0;
  if (std::fclose(f) != 0 || bad) throw Error(ErrorKind::Io, target_ + ": write failed (disk full?)");
}

MappedFile::MappedFile(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw Error(ErrorKind::Io, path + ": cannot open for reading: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw Error(ErrorKind::Io, path + ": cannot read: not a regular file");
  }
  size_ = size_t(st.st_size);
  if (size_ == 0) {
    ::close(fd);
    throw Error(ErrorKind::InvalidInput, path + ": the file is empty");
  }
  void* m = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
  ::close(fd);
  if (m == MAP_FAILED) throw Error(ErrorKind::Io, path + ": cannot read: " + std::strerror(errno));
  ::madvise(m, size_, MADV_SEQUENTIAL);
  data_ = static_cast<const char*>(m);
}

MappedFile::~MappedFile() {
  if (data_) ::munmap(const_cast<char*>(data_), size_);
}

std::string quote(std::string_view token) {
  std::string out = "'";
  for (size_t i = 0; i < token.size() && i < 40; ++i) {
    const unsigned char c = static_cast<unsigned char>(token[i]);
    if (c >= 0x20 && c < 0x7f) {
      out.push_back(char(c));
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    }
  }
  if (token.size() > 40) out += "...";
  return out + "'";
}

void failAtLine(const std::string& path, size_t line, const std::string& what) {
  throw Error(ErrorKind::InvalidInput, path + ": line " + std::to_string(line) + ": " + what);
}

void failAtByte(const std::string& path, size_t offset, const std::string& what) {
  throw Error(ErrorKind::InvalidInput, path + ": byte " + std::to_string(offset) + ": " + what);
}

namespace {
template <class T>
bool parseReal(std::string_view t, T* out) {
  if (!t.empty() && t[0] == '+') t.remove_prefix(1);
  if (t.empty()) return false;
  const auto r = std::from_chars(t.data(), t.data() + t.size(), *out);
  return r.ec == std::errc() && r.ptr == t.data() + t.size() && std::isfinite(*out);
}
}  // namespace

bool parseFloat(std::string_view t, float* out) { return parseReal(t, out); }
bool parseDouble(std::string_view t, double* out) { return parseReal(t, out); }

bool parseInt(std::string_view t, long long* out) {
  if (!t.empty() && t[0] == '+') t.remove_prefix(1);
  if (t.empty()) return false;
  const auto r = std::from_chars(t.data(), t.data() + t.size(), *out);
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}

PositionWelder::PositionWelder(std::vector<Vec3f>& positions, size_t expectedVertices) : positions_(positions) {
  size_t cap = 1024;
  while (cap < 2 * expectedVertices) cap *= 2;
  table_.assign(cap, 0);
  mask_ = cap - 1;
}

uint64_t PositionWelder::hash(const Vec3f& p) {
  uint32_t b[3];
  std::memcpy(b, &p, 12);
  uint64_t h = (uint64_t(b[0]) * 0x9E3779B97F4A7C15ull) ^ (uint64_t(b[1]) * 0xC2B2AE3D27D4EB4Full) ^
               (uint64_t(b[2]) * 0x165667B19E3779F9ull);
  return h ^ (h >> 29);
}

uint32_t PositionWelder::index(const Vec3f& p) {
  for (size_t at = hash(p) & mask_;; at = (at + 1) & mask_) {
    const uint32_t slot = table_[at];
    if (slot == 0) {
      const uint32_t id = uint32_t(positions_.size());
      positions_.push_back(p);
      table_[at] = id + 1;
      if (2 * positions_.size() > table_.size()) grow();
      return id;
    }
    if (std::memcmp(&positions_[slot - 1], &p, 12) == 0) return slot - 1;
  }
}

void PositionWelder::grow() {
  table_.assign(table_.size() * 2, 0);
  mask_ = table_.size() - 1;
  for (size_t i = 0; i < positions_.size(); ++i) {
    size_t at = hash(positions_[i]) & mask_;
    while (table_[at]) at = (at + 1) & mask_;
    table_[at] = uint32_t(i + 1);
  }
}

}  // namespace sdfkit::io::detail
