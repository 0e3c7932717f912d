#pragma once
// The one documented error type of sdfkit. Recoverable failures (bad input files,
// unwritable outputs) throw sdfkit::Error; asserts are kept for programmer errors.
#include <stdexcept>
#include <string>

namespace sdfkit {

enum class ErrorKind {
  InvalidInput,  ///< a scene, mesh or option the user gave is malformed (exit code 2)
  Io,            ///< a file could not be read or written (exit code 2)
  Resources,     ///< the job was refused: its estimated memory exceeds the limit (exit code 3)
  Internal,      ///< a bug or an unexpected library failure (exit code 4)
};

/// An error that names where it happened and what was expected.
/// what() is the full message, e.g.
///   "scene.json: /sdf/children/2/radius: expected a positive number, got -1"
/// An error about an option of the library (MeshOptions::voxelSize, RenderOptions::camera, ...)
/// carries the option's name as written in scene files and the Python module ("voxel_size",
/// "camera") in option(), and what() starts with "<option>: ". Library messages never quote
/// command-line flags; the command line maps option names to its flags (see optionFlag()).
class Error : public std::runtime_error {
 public:
  Error(ErrorKind kind, const std::string& message) : std::runtime_error(message), kind_(kind) {}
  Error(ErrorKind kind, const std::string& option, const std::string& what)
      : std::runtime_error(option + ": " + what), kind_(kind), option_(option) {}
  ErrorKind kind() const { return kind_; }
  /// The option the error is about ("voxel_size"), or "" when it is about an input file.
  const std::string& option() const { return option_; }
  /// This error with "<file>: " in front, for errors found after reading a file (compiling a
  /// scene, choosing its bounds) that do not name it yet; unchanged when it is about an option,
  /// already starts with the file's name, or `file` is empty.
  Error inFile(const std::string& file) const;

 private:
  ErrorKind kind_;
  std::string option_;
};

/// An InvalidInput error about an option: "<option>: <what>".
[[noreturn]] void throwOptionError(const std::string& option, const std::string& what);

/// Process exit code for an error of this kind: 2 bad input, 3 refused for resources, 4 internal.
int exitCodeFor(ErrorKind kind);

/// A third-party library's message (tinygltf, OpenVDB, OpenMesh) fit to quote in an Error:
/// one line (line breaks and tabs become spaces, runs of spaces one, ends trimmed), control
/// and non-ASCII bytes as '?', at most maxBytes (longer text is cut and says how long it was).
/// Library messages can quote the input: a lying length in a .vdb made one 1.3 GB long.
std::string libraryMessage(const std::string& text, size_t maxBytes = 300);

/// Closest candidate by edit distance, or "" when nothing is reasonably close.
std::string nearestName(const std::string& name, const char* const* candidates, int count);

}  // namespace sdfkit
