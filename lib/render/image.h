#pragma once
// 8-bit RGBA images and PNG output (stb_image_write, written atomically).
#include <cstdint>
#include <string>
#include <vector>

#include "core/math.h"

namespace sdfkit::render {

struct Image {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgba;  ///< row-major from the top row, 4 bytes per pixel

  Image() = default;
  Image(int w, int h) : width(w), height(h), rgba(size_t(w) * size_t(h) * 4, 0) {}
  uint8_t* at(int x, int y) { return rgba.data() + (size_t(y) * size_t(width) + size_t(x)) * 4; }
  const uint8_t* at(int x, int y) const { return rgba.data() + (size_t(y) * size_t(width) + size_t(x)) * 4; }
};

/// The PNG file bytes of the image: RGBA when withAlpha, else RGB (alpha dropped).
std::string encodePng(const Image& image, bool withAlpha);
/// Writes the image as a PNG file, atomically. Throws Error(Io) on failure.
void writePng(const Image& image, const std::string& path, bool withAlpha);

/// Linear [0,1] -> 8-bit sRGB (the IEC 61966-2-1 transfer function, rounded): by a table of
/// the 255 thresholds, equal to linearToSrgb8Reference for every input.
uint8_t linearToSrgb8(double linear);
/// The same with the transfer function's pow (what the table is built from).
uint8_t linearToSrgb8Reference(double linear);

/// Viridis colour map, t in [0, 1] -> sRGB bytes.
void viridis(double t, uint8_t rgb[3]);

/// A colour-mapped image of per-pixel values (e.g. ray-marching steps) in [0, scaleMax],
/// with a legend strip at the bottom: the colour bar and its labels ("0", the middle,
/// "scaleMax <unit>"), drawn with stb_easy_font.
Image heatmapImage(const std::vector<float>& values, int width, int height, double scaleMax, const std::string& unit);

/// Draws text (ASCII, stb_easy_font glyphs scaled by `scale`) with its top-left at (x, y).
void drawText(Image& image, int x, int y, const std::string& text, const uint8_t rgb[3], int scale = 1);
/// Width in pixels of drawText's output.
int textWidth(const std::string& text, int scale = 1);

}  // namespace sdfkit::render
