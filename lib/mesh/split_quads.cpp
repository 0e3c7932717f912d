// Quads to triangles for both meshers; see contour_passes.h.
#include <cmath>

#include "mesh/contour_passes.h"

namespace sdfkit::mesh::detail {

void splitQuads(const std::vector<std::array<uint32_t, 4>>& quads, const std::vector<Vec3f>& pos,
                const eval::Program* program, eval::Workspace* ws, uint32_t* out) {
  const size_t nq = quads.size();
  // Both diagonals' midpoints of every quad, evaluated in one batch.
  std::vector<float> qx(2 * nq), qy(2 * nq), qz(2 * nq), qd(2 * nq);
  for (size_t q = 0; q < nq; ++q)
    for (size_t d = 0; d < 2; ++d) {
      Vec3 m = 0.5 * (Vec3(pos[quads[q][d]]) + Vec3(pos[quads[q][d + 2]]));
      qx[2 * q + d] = float(m.x), qy[2 * q + d] = float(m.y), qz[2 * q + d] = float(m.z);
    }
  if (program && nq) program->eval(qx.data(), qy.data(), qz.data(), 2 * nq, qd.data(), *ws);
  for (size_t q = 0; q < nq; ++q) {
    const auto& Q = quads[q];
    const bool useFirst = program ? std::abs(qd[2 * q]) <= std::abs(qd[2 * q + 1])
                                  : glm::length(Vec3(pos[Q[0]]) - Vec3(pos[Q[2]])) <=
                                        glm::length(Vec3(pos[Q[1]]) - Vec3(pos[Q[3]]));
    const uint32_t t[6] = {Q[0], Q[1], useFirst ? Q[2] : Q[3], useFirst ? Q[0] : Q[1], Q[2], Q[3]};
    std::copy(t, t + 6, out + 6 * q);
  }
}

}  // namespace sdfkit::mesh::detail
