#pragma once
// Distance functions given by code rather than by the catalogue: the `custom` node
// (docs/scene-format.md) names one, and whoever parses the scene resolves the name to an
// implementation (the Python module's sdfkit.custom registers NumPy functions this way). A scene
// file read without a resolver cannot hold a custom node: the function exists only in the
// program that defined it.
#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/math.h"

namespace sdfkit::sdf {

/// A signed distance function evaluated in batches. The evaluators call it with whole batches of
/// points in the node's local frame (structure of arrays, double precision), from several
/// threads at once. It must write n finite values; it may throw sdfkit::Error to stop the job
/// (the message reaches the caller unchanged). Its declared bounds must contain the surface and
/// the interior, and |f(a) - f(b)| <= lipschitz |a - b| must hold: the sparse sampler skips
/// regions on that promise.
class CustomFunction {
 public:
  virtual ~CustomFunction() = default;
  virtual void evaluate(const double* x, const double* y, const double* z, size_t n, double* distance) const = 0;
  /// Values and gradients at n points, when the function knows its gradient (a mesh's: the
  /// direction from the closest point); returns false (the default) to let the evaluators use
  /// central differences of evaluate().
  virtual bool evaluateGradients(const double* /*x*/, const double* /*y*/, const double* /*z*/, size_t /*n*/,
                                 double* /*distance*/, double* /*gx*/, double* /*gy*/, double* /*gz*/) const {
    return false;
  }
};

/// The field of a node that names a file (the `mesh` and `grid` nodes, docs/mesh-nodes.md): what
/// the reader's file resolver made of the file. The function is evaluated as a custom function;
/// `gradients`, when the function provides them, are analytic.
struct FileField {
  std::shared_ptr<const CustomFunction> function;
  Aabb boundsLS;            ///< contains the surface and the interior (node-local frame)
  double lipschitz = 1.0;   ///< |f(a) - f(b)| <= lipschitz |a - b|
  bool exact = false;       ///< |f| is the Euclidean distance to the surface
  std::vector<std::string> warnings;  ///< what was wrong with the file (e.g. "the mesh has 4 holes")
  std::string description;            ///< one line for `sdfkit info` ("mesh bunny.off: 5,000 triangles, sign by ...")
};

/// Resolves the `function` name of a custom node; returns null for an unknown name.
using CustomResolver = std::function<std::shared_ptr<const CustomFunction>(const std::string& name)>;

}  // namespace sdfkit::sdf
