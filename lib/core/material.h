#pragma once
#include <glm/glm.hpp>

#include <string>

namespace sdfkit {

/// PBR metallic-roughness parameters of a named material (glTF 2.0 semantics:
/// base_color is linear RGB in [0,1]).
struct Material {
  std::string name;
  glm::dvec3 baseColor{0.8, 0.8, 0.8};
  double metallic = 0.0;
  double roughness = 0.5;
};

/// Material index 0 is always the default material of surfaces that name none.
constexpr int kDefaultMaterial = 0;

}  // namespace sdfkit
