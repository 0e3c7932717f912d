#include "output_path.h"

#include <filesystem>

#include "core/error.h"

namespace fs = std::filesystem;

namespace sdfkit::app {
namespace {

bool sameFile(const std::string& a, const std::string& b) {
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec) && !ec;
  // One of them does not exist yet: compare the normalised absolute paths.
  return fs::weakly_canonical(fs::absolute(a, ec), ec) == fs::weakly_canonical(fs::absolute(b, ec), ec);
}

std::string lowerExtension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

}  // namespace

void refuseOutputOverInput(const std::vector<std::string>& outputs, const std::vector<std::string>& inputs) {
  std::vector<std::string> written;
  for (const std::string& out : outputs) {
    if (out.empty()) continue;
    written.push_back(out);
    if (lowerExtension(out) == ".gltf") written.push_back(fs::path(out).replace_extension(".bin").string());
  }
  for (size_t i = 0; i < written.size(); ++i) {
    for (const std::string& in : inputs)
      if (!in.empty() && sameFile(written[i], in))
        throw Error(ErrorKind::InvalidInput, written[i] + ": the output would overwrite the input " + in +
                                                 "; choose another output path");
    for (size_t j = 0; j < i; ++j)
      if (sameFile(written[i], written[j]))
        throw Error(ErrorKind::InvalidInput, written[i] + ": given twice as an output (" + written[j] +
                                                 "); choose another output path");
  }
}

}  // namespace sdfkit::app
