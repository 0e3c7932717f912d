#pragma once
// The one documented error type of sdfkit. Recoverable failures (bad input files,
// unwritable outputs) throw sdfkit::Error; asserts are kept for programmer errors.
#include <stdexcept>
#include <string>

namespace sdfkit {

enum class ErrorKind {
  InvalidInput,  ///< a scene, mesh or option the user gave is malformed (exit code 2)
  Io,            ///< a file could not be read or written (exit code 2 for inputs, 3 for outputs)
  Internal,      ///< a bug or an unexpected library failure (exit code 4)
};

/// An error that names where it happened and what was expected.
/// what() is the full message, e.g.
///   "scene.json: /sdf/children/2/radius: expected a positive number, got -1"
class Error : public std::runtime_error {
 public:
  Error(ErrorKind kind, const std::string& message) : std::runtime_error(message), kind_(kind) {}
  ErrorKind kind() const { return kind_; }

 private:
  ErrorKind kind_;
};

/// Process exit code for an error of this kind (2 for bad input).
int exitCodeFor(ErrorKind kind);

/// Closest candidate by edit distance, or "" when nothing is reasonably close.
std::string nearestName(const std::string& name, const char* const* candidates, int count);

}  // namespace sdfkit
