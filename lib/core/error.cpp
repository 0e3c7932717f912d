#include "core/error.h"

#include <algorithm>
#include <vector>

namespace sdfkit {

void throwOptionError(const std::string& option, const std::string& what) {
  throw Error(ErrorKind::InvalidInput, option, what);
}

Error Error::inFile(const std::string& file) const {
  const std::string msg = what();
  if (file.empty() || !option_.empty() || msg.compare(0, file.size() + 1, file + ":") == 0) return *this;
  return Error(kind_, file + ": " + msg);
}

int exitCodeFor(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::InvalidInput: return 2;
    case ErrorKind::Io: return 2;
    case ErrorKind::Resources: return 3;
    case ErrorKind::Internal: return 4;
  }
  return 4;
}

static size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      size_t sub = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string nearestName(const std::string& name, const char* const* candidates, int count) {
  std::string best;
  size_t bestDist = static_cast<size_t>(-1);
  for (int i = 0; i < count; ++i) {
    size_t d = editDistance(name, candidates[i]);
    if (d < bestDist) {
      bestDist = d;
      best = candidates[i];
    }
  }
  // Accept up to a third of the name length in edits (at least 2).
  size_t limit = std::max<size_t>(2, name.size() / 3);
  return bestDist <= limit ? best : std::string();
}

std::string libraryMessage(const std::string& text, size_t maxBytes) {
  std::string out;
  out.reserve(std::min(text.size(), maxBytes) + 1);
  size_t i = 0;
  for (; i < text.size() && out.size() < maxBytes; ++i) {
    unsigned char c = static_cast<unsigned char>(text[i]);
    char put = (c == '\n' || c == '\r' || c == '\t' || c == ' ') ? ' ' : (c < 0x20 || c >= 0x7f) ? '?' : char(c);
    if (put == ' ' && (out.empty() || out.back() == ' ')) continue;
    out.push_back(put);
  }
  // The rest of a cut text counts only if it holds more than spaces.
  const bool cut = text.find_first_not_of(" \t\r\n", i) != std::string::npos;
  while (!out.empty() && out.back() == ' ') out.pop_back();
  if (cut) out += "... (" + std::to_string(text.size()) + " bytes)";
  return out;
}

}  // namespace sdfkit
