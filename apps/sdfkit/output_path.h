#pragma once
// The one check every writing command makes on its output paths before any work.
#include <string>
#include <vector>

namespace sdfkit::app {

/// Throws Error(InvalidInput) (exit 2) when an output path names the same file as an input
/// (same path, or another name of it: a symlink, a hard link, "./a.glb") or as another output:
/// writing it would replace the input, and a .vdb or mesh input would be lost. For a .gltf
/// output, its .bin buffer file (same folder and stem) is an output too.
void refuseOutputOverInput(const std::vector<std::string>& outputs, const std::vector<std::string>& inputs);

}  // namespace sdfkit::app
