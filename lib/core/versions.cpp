#include "core/versions.h"

#include <glm/glm.hpp>

namespace sdfkit {

std::vector<LibraryVersion> coreLibraryVersions() {
  return {{"GLM", std::to_string(GLM_VERSION_MAJOR) + "." + std::to_string(GLM_VERSION_MINOR) + "." +
                      std::to_string(GLM_VERSION_PATCH) + "." + std::to_string(GLM_VERSION_REVISION)}};
}

}  // namespace sdfkit
