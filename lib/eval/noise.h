#pragma once
// Gradient noise (Perlin's improved noise: quintic fade, 12 edge gradients, 256-entry
// permutation) and fBm, templated on the scalar type (float, double, Dual).
//
// Bounds used by the compiler (see docs/scene-format.md):
//   |noise(p)| <= kNoiseMax, |grad noise| <= kNoiseLipschitz (per unit of the noise frequency).
// kNoiseLipschitz comes from the triangle inequality over the 8 corners of a cell,
// each corner's gradient chosen adversarially from the 12, maximised over a 64^3 grid of
// positions in the cell (5.4784 on 64^3 and on 160^3: the maximum sits on the grid), rounded up (tests/eval/catalogue_test.cpp checks
// the analytic gradient never exceeds it).
#include <cmath>
#include <cstdint>

#include "eval/dual.h"

namespace sdfkit::eval::noise {

constexpr double kNoiseMax = 1.1;         // triangle-inequality bound: 1.0364 (160^3 grid)
constexpr double kNoiseLipschitz = 6.0;   // triangle-inequality bound: 5.4784 (64^3 and 160^3 grids)

inline int perm(int i) {
  static const uint8_t p[256] = {
      151, 160, 137, 91,  90,  15,  131, 13,  201, 95,  96,  53,  194, 233, 7,   225, 140, 36,  103, 30,  69,  142,
      8,   99,  37,  240, 21,  10,  23,  190, 6,   148, 247, 120, 234, 75,  0,   26,  197, 62,  94,  252, 219, 203,
      117, 35,  11,  32,  57,  177, 33,  88,  237, 149, 56,  87,  174, 20,  125, 136, 171, 168, 68,  175, 74,  165,
      71,  134, 139, 48,  27,  166, 77,  146, 158, 231, 83,  111, 229, 122, 60,  211, 133, 230, 220, 105, 92,  41,
      55,  46,  245, 40,  244, 102, 143, 54,  65,  25,  63,  161, 1,   216, 80,  73,  209, 76,  132, 187, 208, 89,
      18,  169, 200, 196, 135, 130, 116, 188, 159, 86,  164, 100, 109, 198, 173, 186, 3,   64,  52,  217, 226, 250,
      124, 123, 5,   202, 38,  147, 118, 126, 255, 82,  85,  212, 207, 206, 59,  227, 47,  16,  58,  17,  182, 189,
      28,  42,  223, 183, 170, 213, 119, 248, 152, 2,   44,  154, 163, 70,  221, 153, 101, 155, 167, 43,  172, 9,
      129, 22,  39,  253, 19,  98,  108, 110, 79,  113, 224, 232, 178, 185, 112, 104, 218, 246, 97,  228, 251, 34,
      242, 193, 238, 210, 144, 12,  191, 179, 162, 241, 81,  51,  145, 235, 249, 14,  239, 107, 49,  192, 214, 31,
      181, 199, 106, 157, 184, 84,  204, 176, 115, 121, 50,  45,  127, 4,   150, 254, 138, 236, 205, 93,  222, 114,
      67,  29,  24,  72,  243, 141, 128, 195, 78,  66,  215, 61,  156, 180};
  return p[i & 255];
}

/// One of Perlin's 12 edge gradients (16 entries, 4 repeated), dotted with (x, y, z).
template <typename T> inline T grad(int h, const T& x, const T& y, const T& z) {
  switch (h & 15) {
    case 0: case 12: return x + y;
    case 1: case 14: return y - x;
    case 2: return x - y;
    case 3: return -x - y;
    case 4: return x + z;
    case 5: return z - x;
    case 6: return x - z;
    case 7: return -x - z;
    case 8: return y + z;
    case 9: case 13: return z - y;
    case 10: return y - z;
    default: return -y - z;  // 11, 15
  }
}

template <typename T> inline T fade(const T& t) { return t * t * t * (t * (t * T(6) - T(15)) + T(10)); }
template <typename T> inline T lerp(const T& t, const T& a, const T& b) { return a + t * (b - a); }

/// Improved Perlin noise, zero at lattice points, in about [-1, 1].
template <typename T> inline T gradientNoise(const T& x, const T& y, const T& z, int seed) {
  double fx = std::floor(val(x)), fy = std::floor(val(y)), fz = std::floor(val(z));
  int X = int(int64_t(fx) & 255), Y = int(int64_t(fy) & 255), Z = int(int64_t(fz) & 255);
  T u = x - T(fx), v = y - T(fy), w = z - T(fz);
  T fu = fade(u), fv = fade(v), fw = fade(w);
  int s = seed * 131;
  int A = perm(X + s) + Y, AA = perm(A) + Z, AB = perm(A + 1) + Z;
  int Bq = perm(X + 1 + s) + Y, BA = perm(Bq) + Z, BB = perm(Bq + 1) + Z;
  T one(1);
  return lerp(fw,
              lerp(fv, lerp(fu, grad(perm(AA), u, v, w), grad(perm(BA), u - one, v, w)),
                   lerp(fu, grad(perm(AB), u, v - one, w), grad(perm(BB), u - one, v - one, w))),
              lerp(fv, lerp(fu, grad(perm(AA + 1), u, v, w - one), grad(perm(BA + 1), u - one, v, w - one)),
                   lerp(fu, grad(perm(AB + 1), u, v - one, w - one), grad(perm(BB + 1), u - one, v - one, w - one))));
}

/// fBm: sum over octaves i of gain^i noise(lacunarity^i p + shift_i).
template <typename T>
inline T fbm(const T& x, const T& y, const T& z, int octaves, double lacunarity, double gain, int seed) {
  T sum(0);
  double amp = 1.0, f = 1.0;
  for (int i = 0; i < octaves; ++i) {
    double sh = 17.31 * i;
    sum = sum + T(amp) * gradientNoise(x * T(f) + T(sh), y * T(f) + T(sh * 0.7), z * T(f) + T(sh * 1.3), seed + i);
    amp *= gain;
    f *= lacunarity;
  }
  return sum;
}

/// sum gain^i and sum (gain lacunarity)^i: the fBm's value and slope factors.
inline double fbmAmplitude(int octaves, double gain) {
  double s = 0, a = 1;
  for (int i = 0; i < octaves; ++i, a *= gain) s += a;
  return s;
}
inline double fbmSlope(int octaves, double lacunarity, double gain) { return fbmAmplitude(octaves, gain * lacunarity); }

}  // namespace sdfkit::eval::noise
