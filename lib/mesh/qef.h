#pragma once
// Internal to the contour mesher (mesh/contour.h): the quadric error function solver that
// places dual contouring's vertices.
#include "core/math.h"

namespace sdfkit::mesh::detail {

/// Symmetric 3x3 eigen-decomposition (cyclic Jacobi). A is destroyed (its diagonal ends as the
/// eigenvalues w); the columns of V are the eigenvectors.
void jacobiEigen(double A[3][3], double w[3], double V[3][3]);

/// QEF minimiser: argmin sum (n_i . (x - p_i))^2 over k >= 1 points p and unit normals nrm,
/// by the pseudo-inverse with eigenvalues below `truncation` times the largest dropped,
/// relative to the mass point (so the unconstrained directions stay at the mass point).
/// *rankOut (if given) receives the number of eigenvalues kept: 1 on a smooth patch, 2 on a
/// crease, 3 at a corner. Not clamped: the caller confines the result to its cell.
Vec3 solveQefUnclamped(const Vec3* p, const Vec3* nrm, int k, double truncation, int* rankOut);

}  // namespace sdfkit::mesh::detail
