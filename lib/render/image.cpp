#include "render/image.h"

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#include <stb_easy_font.h>
#pragma GCC diagnostic pop
#include <stb_image_write.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "core/atomic_file.h"
#include "core/color.h"
#include "core/error.h"

namespace sdfkit::render {

namespace {
void appendBytes(void* context, void* data, int size) {
  static_cast<std::string*>(context)->append(static_cast<const char*>(data), size_t(size));
}
}  // namespace

std::string encodePng(const Image& image, bool withAlpha) {
  if (image.width <= 0 || image.height <= 0) throw Error(ErrorKind::Internal, "encodePng: empty image");
  std::string out;
  int ok = 0;
  if (withAlpha) {
    ok = stbi_write_png_to_func(appendBytes, &out, image.width, image.height, 4, image.rgba.data(), image.width * 4);
  } else {
    std::vector<uint8_t> rgb(size_t(image.width) * size_t(image.height) * 3);
    for (size_t i = 0, n = size_t(image.width) * size_t(image.height); i < n; ++i)
      for (int c = 0; c < 3; ++c) rgb[i * 3 + size_t(c)] = image.rgba[i * 4 + size_t(c)];
    ok = stbi_write_png_to_func(appendBytes, &out, image.width, image.height, 3, rgb.data(), image.width * 3);
  }
  if (!ok) throw Error(ErrorKind::Internal, "stb_image_write could not encode the PNG");
  return out;
}

void writePng(const Image& image, const std::string& path, bool withAlpha) {
  writeBytesAtomically(path, encodePng(image, withAlpha));
}

uint8_t linearToSrgb8Reference(double x) { return srgb8FromLinear(x); }

namespace {
/// thresholds[k - 1]: the smallest double in [0, 1] that linearToSrgb8Reference maps to k or
/// more (1 <= k <= 255), found by bisection over the ordered bit patterns of the non-negative
/// doubles: the reference is non-decreasing, so counting the thresholds at or below x gives the
/// reference's byte for every x in [0, 1], without a pow (Srgb.TableEqualsTheTransferFunction).
struct SrgbThresholds {
  double t[255];
  SrgbThresholds() {
    for (int k = 1; k <= 255; ++k) {
      uint64_t lo = 0, hi = 0x3FF0000000000000ull;  // the bit patterns of 0.0 and 1.0
      auto at = [](uint64_t bits) {
        double x;
        std::memcpy(&x, &bits, sizeof x);
        return x;
      };
      while (lo < hi) {  // the first pattern whose byte is >= k
        const uint64_t mid = lo + (hi - lo) / 2;
        if (linearToSrgb8Reference(at(mid)) >= k) hi = mid;
        else lo = mid + 1;
      }
      t[k - 1] = at(lo);
    }
  }
};
}  // namespace

uint8_t linearToSrgb8(double x) {
  static const SrgbThresholds table;
  if (std::isnan(x)) return linearToSrgb8Reference(x);
  if (x <= 0.0) return 0;
  if (x >= 1.0) return 255;
  return uint8_t(std::upper_bound(table.t, table.t + 255, x) - table.t);
}

void viridis(double t, uint8_t rgb[3]) {
  static const uint8_t stops[9][3] = {{68, 1, 84},    {71, 44, 122},  {59, 81, 139},  {44, 113, 142}, {33, 144, 141},
                                      {39, 173, 129}, {92, 200, 99},  {170, 220, 50}, {253, 231, 37}};
  t = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0) * 8.0;
  int i = std::min(7, int(t));
  double f = t - i;
  for (int c = 0; c < 3; ++c)
    rgb[c] = uint8_t(std::lround(stops[i][c] + (stops[i + 1][c] - stops[i][c]) * f));
}

int textWidth(const std::string& text, int scale) {
  return stb_easy_font_width(const_cast<char*>(text.c_str())) * scale;
}

void drawText(Image& image, int x0, int y0, const std::string& text, const uint8_t rgb[3], int scale) {
  // stb_easy_font emits axis-aligned quads (4 vertices of x, y, z, rgba each).
  static thread_local std::vector<char> buffer(1 << 16);
  int quads = stb_easy_font_print(0, 0, const_cast<char*>(text.c_str()), nullptr, buffer.data(), int(buffer.size()));
  const float* v = reinterpret_cast<const float*>(buffer.data());
  for (int q = 0; q < quads; ++q) {
    const float* p = v + q * 16;  // 4 vertices * (3 floats + 4 bytes)
    float xmin = std::min({p[0], p[4], p[8], p[12]}), xmax = std::max({p[0], p[4], p[8], p[12]});
    float ymin = std::min({p[1], p[5], p[9], p[13]}), ymax = std::max({p[1], p[5], p[9], p[13]});
    for (int y = int(ymin * scale); y < int(ymax * scale); ++y)
      for (int x = int(xmin * scale); x < int(xmax * scale); ++x) {
        int px = x0 + x, py = y0 + y;
        if (px < 0 || py < 0 || px >= image.width || py >= image.height) continue;
        uint8_t* d = image.at(px, py);
        d[0] = rgb[0];
        d[1] = rgb[1];
        d[2] = rgb[2];
        d[3] = 255;
      }
  }
}

Image heatmapImage(const std::vector<float>& values, int width, int height, double scaleMax, const std::string& unit) {
  const int scale = height >= 300 ? 2 : 1;
  const int legend = 14 + 12 * scale;  // bar + labels
  Image img(width, height + legend);
  if (!(scaleMax > 0)) scaleMax = 1;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      uint8_t* d = img.at(x, y);
      viridis(double(values[size_t(y) * size_t(width) + size_t(x)]) / scaleMax, d);
      d[3] = 255;
    }
  // legend background
  for (int y = height; y < height + legend; ++y)
    for (int x = 0; x < width; ++x) {
      uint8_t* d = img.at(x, y);
      d[0] = d[1] = d[2] = 24;
      d[3] = 255;
    }
  const int margin = 8, barTop = height + 4, barH = 8;
  const int barW = std::max(1, width - 2 * margin);
  for (int x = 0; x < barW; ++x) {
    uint8_t c[3];
    viridis(double(x) / std::max(1, barW - 1), c);
    for (int y = barTop; y < barTop + barH; ++y) {
      uint8_t* d = img.at(margin + x, y);
      d[0] = c[0]; d[1] = c[1]; d[2] = c[2];
    }
  }
  const uint8_t white[3] = {235, 235, 235};
  auto fmt = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", std::round(v * 10.0) / 10.0);
    return std::string(buf);
  };
  int ty = barTop + barH + 2;
  drawText(img, margin, ty, "0", white, scale);
  std::string mid = fmt(0.5 * scaleMax);
  drawText(img, margin + barW / 2 - textWidth(mid, scale) / 2, ty, mid, white, scale);
  std::string top = fmt(scaleMax) + " " + unit;
  drawText(img, margin + barW - textWidth(top, scale), ty, top, white, scale);
  return img;
}

}  // namespace sdfkit::render
