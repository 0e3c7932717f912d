#pragma once
// Versions of the libraries sdfkit is built with (`sdfkit --version`). Each module reports the
// libraries it uses, from their version macros, in a file that already includes them:
// core (GLM), grid (OpenVDB, TBB), mesh (OpenMesh), io (tinygltf), validate (CGAL);
// pipeline's libraryVersions() gathers them all.
#include <string>
#include <vector>

namespace sdfkit {

struct LibraryVersion {
  std::string name;     ///< e.g. "OpenVDB"
  std::string version;  ///< e.g. "10.0.1"
};

/// GLM.
std::vector<LibraryVersion> coreLibraryVersions();

}  // namespace sdfkit
