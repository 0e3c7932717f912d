#pragma once
// Forward-mode automatic differentiation: a value with its gradient with respect to the
// world-space query point. The evaluation kernels are templates over the scalar type;
// instantiating them with Dual gives analytic gradients through every instruction.
#include <cmath>

namespace sdfkit::eval {

struct Dual {
  double v = 0, gx = 0, gy = 0, gz = 0;
  Dual() = default;
  Dual(double value) : v(value) {}  // NOLINT: constants promote implicitly
  Dual(double value, double x, double y, double z) : v(value), gx(x), gy(y), gz(z) {}
  explicit operator double() const { return v; }
  friend Dual operator+(const Dual& a, const Dual& b) { return {a.v + b.v, a.gx + b.gx, a.gy + b.gy, a.gz + b.gz}; }
  friend Dual operator-(const Dual& a, const Dual& b) { return {a.v - b.v, a.gx - b.gx, a.gy - b.gy, a.gz - b.gz}; }
  friend Dual operator-(const Dual& a) { return {-a.v, -a.gx, -a.gy, -a.gz}; }
  friend Dual operator*(const Dual& a, const Dual& b) {
    return {a.v * b.v, a.gx * b.v + a.v * b.gx, a.gy * b.v + a.v * b.gy, a.gz * b.v + a.v * b.gz};
  }
  friend Dual operator/(const Dual& a, const Dual& b) {
    double inv = 1.0 / b.v, q = a.v * inv;
    return {q, (a.gx - q * b.gx) * inv, (a.gy - q * b.gy) * inv, (a.gz - q * b.gz) * inv};
  }
  Dual& operator+=(const Dual& o) { return *this = *this + o; }
  Dual& operator-=(const Dual& o) { return *this = *this - o; }
  Dual& operator*=(const Dual& o) { return *this = *this * o; }
  friend bool operator<(const Dual& a, const Dual& b) { return a.v < b.v; }
  friend bool operator>(const Dual& a, const Dual& b) { return a.v > b.v; }
  friend bool operator<=(const Dual& a, const Dual& b) { return a.v <= b.v; }
  friend bool operator>=(const Dual& a, const Dual& b) { return a.v >= b.v; }
  friend bool operator==(const Dual& a, const Dual& b) { return a.v == b.v; }
  friend bool operator!=(const Dual& a, const Dual& b) { return a.v != b.v; }
  /// Chain rule: f(a) with f'(a) = d.
  Dual chain(double value, double d) const { return {value, gx * d, gy * d, gz * d}; }
};

inline Dual sqrt(const Dual& a) {
  double s = std::sqrt(a.v);
  return a.chain(s, s > 0 ? 0.5 / s : 0.0);
}
inline Dual abs(const Dual& a) { return a.v < 0 ? -a : a; }
inline Dual sin(const Dual& a) { return a.chain(std::sin(a.v), std::cos(a.v)); }
inline Dual cos(const Dual& a) { return a.chain(std::cos(a.v), -std::sin(a.v)); }
inline Dual exp2(const Dual& a) {
  double e = std::exp2(a.v);
  return a.chain(e, e * 0.6931471805599453);
}
inline Dual log2(const Dual& a) { return a.chain(std::log2(a.v), 1.0 / (a.v * 0.6931471805599453)); }
inline Dual log(const Dual& a) { return a.chain(std::log(a.v), 1.0 / a.v); }
inline Dual pow(const Dual& a, double e) {
  double p = std::pow(a.v, e);
  return a.chain(p, a.v != 0 ? e * p / a.v : 0.0);
}
inline Dual acos(const Dual& a) {
  double d = 1.0 - a.v * a.v;
  return a.chain(std::acos(a.v), d > 1e-300 ? -1.0 / std::sqrt(d) : 0.0);
}
inline Dual atan2(const Dual& y, const Dual& x) {
  double r2 = x.v * x.v + y.v * y.v;
  double inv = r2 > 1e-300 ? 1.0 / r2 : 0.0;
  Dual out(std::atan2(y.v, x.v));
  out.gx = (x.v * y.gx - y.v * x.gx) * inv;
  out.gy = (x.v * y.gy - y.v * x.gy) * inv;
  out.gz = (x.v * y.gz - y.v * x.gz) * inv;
  return out;
}
inline Dual floor(const Dual& a) { return Dual(std::floor(a.v)); }
inline Dual round(const Dual& a) { return Dual(std::round(a.v)); }
inline double val(const Dual& a) { return a.v; }
inline double val(double a) { return a; }
inline double val(float a) { return a; }

}  // namespace sdfkit::eval
