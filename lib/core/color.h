#pragma once
// Colour vocabulary shared by the renderer and the mesh writers and readers.
#include <algorithm>
#include <cmath>
#include <cstdint>

namespace sdfkit {

/// The sRGB transfer function (IEC 61966-2-1), linear [0, 1] -> display [0, 1] (clamped), and
/// the 8-bit display value: what PNGs and PLY vertex colours store. One formula for the renderer's
/// reference (render::linearToSrgb8Reference) and the mesh writers.
inline double srgbFromLinear(double linear) {
  const double x = std::clamp(linear, 0.0, 1.0);
  return x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055;
}
inline uint8_t srgb8FromLinear(double linear) { return uint8_t(std::lround(srgbFromLinear(linear) * 255.0)); }
/// Its inverse, display [0, 1] (clamped) -> linear.
inline double linearFromSrgb(double srgb) {
  const double c = std::clamp(srgb, 0.0, 1.0);
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

}  // namespace sdfkit
