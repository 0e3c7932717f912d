// The QEF solver of dual contouring; see qef.h.
#include "mesh/qef.h"

#include <algorithm>
#include <cmath>

namespace sdfkit::mesh::detail {

void jacobiEigen(double A[3][3], double w[3], double V[3][3]) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) V[i][j] = i == j ? 1.0 : 0.0;
  for (int sweep = 0; sweep < 24; ++sweep) {
    double off = std::abs(A[0][1]) + std::abs(A[0][2]) + std::abs(A[1][2]);
    if (off < 1e-30) break;
    for (int p = 0; p < 2; ++p)
      for (int q = p + 1; q < 3; ++q) {
        if (std::abs(A[p][q]) < 1e-300) continue;
        double theta = (A[q][q] - A[p][p]) / (2.0 * A[p][q]);
        double t = (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1.0));
        double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
        for (int k = 0; k < 3; ++k) {
          double akp = A[k][p], akq = A[k][q];
          A[k][p] = c * akp - s * akq;
          A[k][q] = s * akp + c * akq;
        }
        for (int k = 0; k < 3; ++k) {
          double apk = A[p][k], aqk = A[q][k];
          A[p][k] = c * apk - s * aqk;
          A[q][k] = s * apk + c * aqk;
        }
        for (int k = 0; k < 3; ++k) {
          double vkp = V[k][p], vkq = V[k][q];
          V[k][p] = c * vkp - s * vkq;
          V[k][q] = s * vkp + c * vkq;
        }
      }
  }
  for (int i = 0; i < 3; ++i) w[i] = A[i][i];
}

Vec3 solveQefUnclamped(const Vec3* p, const Vec3* nrm, int k, double truncation, int* rankOut) {
  Vec3 mass(0.0);
  for (int i = 0; i < k; ++i) mass += p[i];
  mass /= double(k);
  double A[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  Vec3 rhs(0.0);
  for (int i = 0; i < k; ++i) {
    const Vec3& n = nrm[i];
    double d = glm::dot(n, p[i] - mass);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) A[r][c] += n[r] * n[c];
      rhs[r] += n[r] * d;
    }
  }
  // Smooth patches (nearly parallel normals) are rank 1 for sure when the energy off the mean
  // normal u is below the truncation: lambda2 <= trace - u'Au and lambda1 >= u'Au. Their
  // eigenvector is found by two power steps from u instead of a Jacobi sweep.
  Vec3 u(0.0);
  for (int i = 0; i < k; ++i) u += nrm[i];
  const double ul = glm::length(u);
  if (ul > 0.0) {
    u /= ul;
    const double trace = A[0][0] + A[1][1] + A[2][2];
    auto mul = [&](const Vec3& v) {
      return Vec3(A[0][0] * v.x + A[0][1] * v.y + A[0][2] * v.z, A[1][0] * v.x + A[1][1] * v.y + A[1][2] * v.z,
                  A[2][0] * v.x + A[2][1] * v.y + A[2][2] * v.z);
    };
    const double uAu = glm::dot(u, mul(u));
    if (uAu > 0.0 && trace - uAu < truncation * uAu) {
      for (int it = 0; it < 2; ++it) u = glm::normalize(mul(u));
      const double lambda = glm::dot(u, mul(u));
      if (rankOut) *rankOut = 1;
      return mass + u * (glm::dot(u, rhs) / lambda);
    }
  }
  double w[3], V[3][3];
  jacobiEigen(A, w, V);
  double wmax = std::max({std::abs(w[0]), std::abs(w[1]), std::abs(w[2])});
  Vec3 x(0.0);
  int rank = 0;
  for (int j = 0; j < 3; ++j) {
    if (!(std::abs(w[j]) > truncation * wmax) || wmax == 0.0) continue;
    ++rank;
    double proj = V[0][j] * rhs[0] + V[1][j] * rhs[1] + V[2][j] * rhs[2];
    for (int r = 0; r < 3; ++r) x[r] += V[r][j] * proj / w[j];
  }
  if (rankOut) *rankOut = rank;
  return mass + x;
}

}  // namespace sdfkit::mesh::detail
