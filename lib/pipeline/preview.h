#pragma once
// The browser preview: one self-contained HTML file (three.js, bundled at build time, and the
// model as base64 GLB inlined; no network when it is opened) showing a mesh with orbit
// controls, its materials, a wireframe toggle and a report. docs/output.md#browser-preview.
#include <string>

#include "mesh/mesh.h"

namespace sdfkit {

/// False when the build had no three.js/esbuild in .tools/ (scripts/install-deps.sh); the
/// preview calls then throw Error(Internal) saying so.
bool previewAvailable();

/// Writes the preview of `mesh` to `path` (atomically). The model is embedded as a quantized,
/// meshopt-compressed GLB; `reportJson` (a JSON object) is shown as a table beside it.
/// Throws Error(InvalidInput) unless path ends in .html or .htm.
void writePreview(const mesh::Mesh& mesh, const std::string& reportJson, const std::string& title,
                  const std::string& path);

struct ViewReport {
  std::string output;
  size_t triangles = 0, vertices = 0;
  size_t modelBytes = 0;  ///< the embedded GLB
  size_t htmlBytes = 0;
};

/// `sdfkit view MESH -o preview.html`: reads a mesh file (any format io::readMesh reads; embedded
/// as a quantized, compressed GLB, or a .glb byte for byte when that is smaller) and writes its
/// preview with a report of its counts, box, materials and topology.
ViewReport viewMesh(const std::string& input, const std::string& output);

}  // namespace sdfkit
