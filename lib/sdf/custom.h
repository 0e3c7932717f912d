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
};

/// Resolves the `function` name of a custom node; returns null for an unknown name.
using CustomResolver = std::function<std::shared_ptr<const CustomFunction>(const std::string& name)>;

}  // namespace sdfkit::sdf
