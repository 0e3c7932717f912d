// The QEF solver that places dual contouring's vertices (lib/mesh/qef.h), on Hermite data
// whose minimiser is known: planes through a corner, through a line, one plane.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "mesh/qef.h"

using namespace sdfkit;
using mesh::detail::jacobiEigen;
using mesh::detail::solveQefUnclamped;

namespace {

/// Hermite data on planes: `perPlane` points on each plane (normal n, through `through`),
/// scattered by up to `spread` along the plane around `through`.
struct Hermite {
  std::vector<Vec3> p, n;
  void addPlane(const Vec3& normal, const Vec3& through, int perPlane, double spread, std::mt19937& rng) {
    const Vec3 nn = glm::normalize(normal);
    const Vec3 t1 = glm::normalize(glm::cross(nn, std::abs(nn.x) < 0.9 ? Vec3(1, 0, 0) : Vec3(0, 1, 0)));
    const Vec3 t2 = glm::cross(nn, t1);
    std::uniform_real_distribution<double> u(-spread, spread);
    for (int i = 0; i < perPlane; ++i) {
      p.push_back(through + u(rng) * t1 + u(rng) * t2);
      n.push_back(nn);
    }
  }
  Vec3 mass() const {
    Vec3 m(0.0);
    for (const Vec3& q : p) m += q;
    return m / double(p.size());
  }
  Vec3 solve(double truncation, int* rank) const { return solveQefUnclamped(p.data(), n.data(), int(p.size()), truncation, rank); }
};

/// A rotation that takes the axes off the grid (so no test relies on axis-aligned normals).
Mat3 offAxis() {
  const Vec3 a = glm::normalize(Vec3(1, 2, 3));
  const double t = 0.7, c = std::cos(t), s = std::sin(t);
  Mat3 K(0, a.z, -a.y, -a.z, 0, a.x, a.y, -a.x, 0);  // columns: cross-product matrix of a
  return Mat3(1.0) + s * K + (1 - c) * K * K;
}

}  // namespace

TEST(Qef, ThreePlanesGiveTheirCorner) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0.0, 0.5);
  const Mat3 R = offAxis();
  const Vec3 corner(0.31, -0.27, 0.62);
  Hermite H;
  // A box corner's three faces, each sampled on its quarter of the plane next to the corner.
  for (int a = 0; a < 3; ++a)
    for (int i = 0; i < 4; ++i) {
      Vec3 n(0.0), q(0.0);
      n[a] = 1.0;
      q[(a + 1) % 3] = u(rng), q[(a + 2) % 3] = u(rng);
      H.p.push_back(corner + R * q);
      H.n.push_back(R * n);
    }
  int rank = 0;
  const Vec3 x = H.solve(0.1, &rank);
  EXPECT_EQ(rank, 3);
  EXPECT_LT(glm::length(x - corner), 1e-9);
  // The corner is far from the mass point: at full rank the solution is not pulled toward it.
  EXPECT_GT(glm::length(H.mass() - corner), 0.2);
}

TEST(Qef, TwoPlanesGiveThePointOfTheirEdgeNearestTheMassPoint) {
  std::mt19937 rng(2);
  const Mat3 R = offAxis();
  const Vec3 onEdge(-0.4, 0.15, 0.2), dir = R * Vec3(0, 0, 1);
  const Vec3 n1 = R * glm::normalize(Vec3(1, 0.3, 0)), n2 = R * glm::normalize(Vec3(-0.5, 1, 0));  // both normal to dir
  Hermite H;
  // Each plane's data lies to one side of the edge (a crease's two faces), so the mass point does not.
  H.addPlane(n1, onEdge + 0.3 * dir + 0.6 * glm::cross(dir, n1), 5, 0.5, rng);
  H.addPlane(n2, onEdge + 0.5 * dir - 0.6 * glm::cross(dir, n2), 7, 0.5, rng);
  int rank = 0;
  const Vec3 x = H.solve(0.1, &rank);
  EXPECT_EQ(rank, 2);
  const Vec3 m = H.mass();
  const Vec3 expected = onEdge + dir * glm::dot(m - onEdge, dir);
  EXPECT_LT(glm::length(x - expected), 1e-9);
  EXPECT_LT(std::abs(glm::dot(n1, x - onEdge)), 1e-9);  // on both planes
  EXPECT_LT(std::abs(glm::dot(n2, x - onEdge)), 1e-9);
  EXPECT_GT(glm::length(m - expected), 0.3);  // and not at the mass point
}

// Parallel planes (one normal, different offsets: a flat patch with noise) are rank 1: the
// solution lies on their mean plane, which passes through the mass point, at the mass point.
TEST(Qef, ParallelPlanesGiveTheMassPoint) {
  std::mt19937 rng(3);
  const Vec3 n = offAxis() * glm::normalize(Vec3(0.2, -0.5, 1.0)), through(0.1, 0.2, -0.3);
  Hermite H;
  H.addPlane(n, through, 9, 0.5, rng);
  for (size_t i = 0; i < H.p.size(); ++i) H.p[i] += n * (i % 2 ? 0.02 : -0.05);
  int rank = 0;
  const Vec3 x = H.solve(0.1, &rank);
  EXPECT_EQ(rank, 1);
  EXPECT_LT(glm::length(x - H.mass()), 1e-9);
}

TEST(Qef, OnePointGivesThatPoint) {
  const Vec3 p(0.5, -0.25, 0.125), n = glm::normalize(Vec3(1, 1, 0));
  int rank = 0;
  const Vec3 x = solveQefUnclamped(&p, &n, 1, 0.1, &rank);
  EXPECT_EQ(rank, 1);
  EXPECT_LT(glm::length(x - p), 1e-12);
}

// A shallow crease: two planes 2 x 8 degrees apart meet on a line (the ridge). The second
// eigenvalue is tan^2(8 deg) ~ 0.02 of the first. At a truncation of 0.01 it is kept: rank 2,
// the point on the ridge. At 0.1 it is dropped (the smooth-patch path, no eigen-decomposition):
// rank 1, and across the ridge the point stays at the mass point, which lies well off the ridge
// because one plane has its data farther out.
TEST(Qef, TruncationDropsShallowCreases) {
  std::mt19937 rng(4);
  const Mat3 R = offAxis();
  const double t = 8.0 * 3.14159265358979 / 180.0;
  const Vec3 n1 = R * Vec3(-std::sin(t), 0, std::cos(t)), n2 = R * Vec3(std::sin(t), 0, std::cos(t));
  const Vec3 ridge = R * Vec3(0, 0, 1.0), dir = R * Vec3(0, 1, 0);
  const Vec3 down1 = R * Vec3(-std::cos(t), 0, -std::sin(t)), down2 = R * Vec3(std::cos(t), 0, -std::sin(t));
  Hermite H;
  H.addPlane(n1, ridge + 3.0 * down1, 6, 0.2, rng);
  H.addPlane(n2, ridge + 1.0 * down2, 6, 0.2, rng);
  const Vec3 m = H.mass();

  int rank = 0;
  const Vec3 kept = H.solve(0.01, &rank);
  EXPECT_EQ(rank, 2);
  EXPECT_LT(glm::length(kept - (ridge + dir * glm::dot(m - ridge, dir))), 1e-9);

  const Vec3 dropped = H.solve(0.1, &rank);
  EXPECT_EQ(rank, 1);
  // Only the dominant direction (the mean normal) moves the solution away from the mass point.
  const Vec3 u = glm::normalize(n1 + n2);
  const Vec3 off = dropped - m;
  EXPECT_LT(glm::length(off - u * glm::dot(off, u)), 1e-9);
  // Along it, the least-squares point of the planes (the energy's derivative along u is 0),
  // which is well away from the mass point here (the data is not symmetric about the ridge).
  double slope = 0.0;
  for (size_t i = 0; i < H.p.size(); ++i) slope += glm::dot(H.n[i], u) * glm::dot(H.n[i], dropped - H.p[i]);
  EXPECT_LT(std::abs(slope), 1e-9);
  EXPECT_GT(std::abs(glm::dot(off, u)), 0.2);
  EXPECT_GT(glm::length(dropped - kept), 0.5);
}

// The same truncation on the eigen-decomposition path (normals in all directions): planes
// through a corner, of which two are 2 x 3 degrees apart. At a truncation of 1e-4 the corner;
// at 0.1 the fold's weak direction is dropped (rank 2): the point keeps the corner's position
// along the two strong directions and the mass point's along the weak one.
TEST(Qef, TruncationOnTheEigenDecompositionPath) {
  std::mt19937 rng(5);
  const Mat3 R = offAxis();
  const double t = 3.0 * 3.14159265358979 / 180.0, s = std::sin(t), c = std::cos(t);
  const Vec3 corner(0.2, 0.1, -0.3);
  Hermite H;
  H.addPlane(R * Vec3(1, 0, 0), corner, 6, 0.3, rng);
  H.addPlane(R * Vec3(0, -s, c), corner + 0.4 * (R * Vec3(0, c, s)), 6, 0.3, rng);
  H.addPlane(R * Vec3(0, s, c), corner + 0.4 * (R * Vec3(0, c, -s)), 6, 0.3, rng);
  int rank = 0;
  const Vec3 full = H.solve(1e-4, &rank);
  EXPECT_EQ(rank, 3);
  EXPECT_LT(glm::length(full - corner), 1e-9);
  const Vec3 truncated = H.solve(0.1, &rank);
  EXPECT_EQ(rank, 2);
  const Vec3 weak = R * Vec3(0, 1, 0);
  EXPECT_LT(glm::length(truncated - (corner + weak * glm::dot(H.mass() - corner, weak))), 1e-9);
  EXPECT_GT(std::abs(glm::dot(truncated - corner, weak)), 0.1);
}

TEST(Qef, JacobiDiagonalisesSymmetricMatrices) {
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 100; ++trial) {
    double A[3][3], A0[3][3];
    for (int i = 0; i < 3; ++i)
      for (int j = i; j < 3; ++j) A[i][j] = A[j][i] = u(rng) * (trial % 10 == 0 ? 1e-6 : 1.0);
    std::copy(&A[0][0], &A[0][0] + 9, &A0[0][0]);
    double w[3], V[3][3];
    jacobiEigen(A, w, V);
    const double scale = std::abs(A0[0][0]) + std::abs(A0[1][1]) + std::abs(A0[2][2]) + std::abs(A0[0][1]) + 1e-300;
    for (int j = 0; j < 3; ++j)
      for (int r = 0; r < 3; ++r) {
        double av = 0.0;
        for (int k = 0; k < 3; ++k) av += A0[r][k] * V[k][j];
        EXPECT_NEAR(av, w[j] * V[r][j], 1e-12 * scale) << trial;  // A v = w v
      }
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        double d = 0.0;
        for (int k = 0; k < 3; ++k) d += V[k][i] * V[k][j];
        EXPECT_NEAR(d, i == j ? 1.0 : 0.0, 1e-12) << trial;  // orthonormal columns
      }
  }
}
