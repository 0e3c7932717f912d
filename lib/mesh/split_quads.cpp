// Quads to triangles for both meshers; see contour_passes.h.
#include <algorithm>
#include <cmath>
#include <limits>

#include "mesh/contour_passes.h"

namespace sdfkit::mesh::detail {

void splitQuads(const std::vector<std::array<uint32_t, 4>>& quads, const std::vector<Vec3f>& pos,
                const eval::Program* program, eval::Workspace* ws, uint32_t* out, const std::optional<Aabb>& clip) {
  const size_t nq = quads.size();
  // Both diagonals' midpoints of every quad, evaluated in one batch.
  std::vector<float> qx(2 * nq), qy(2 * nq), qz(2 * nq), qd(2 * nq);
  for (size_t q = 0; q < nq; ++q)
    for (size_t d = 0; d < 2; ++d) {
      Vec3 m = 0.5 * (Vec3(pos[quads[q][d]]) + Vec3(pos[quads[q][d + 2]]));
      qx[2 * q + d] = float(m.x), qy[2 * q + d] = float(m.y), qz[2 * q + d] = float(m.z);
    }
  if (program && nq) {
    program->eval(qx.data(), qy.data(), qz.data(), 2 * nq, qd.data(), *ws);
    if (clip) grid::clipToBox(*clip, qx.data(), qy.data(), qz.data(), 2 * nq, qd.data());
  }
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

namespace sdfkit::mesh::detail {

float boxDistance(const Aabb& box, const Vec3& p) {
  const float x = float(p.x), y = float(p.y), z = float(p.z);
  float d = -std::numeric_limits<float>::infinity();
  grid::clipToBox(box, &x, &y, &z, 1, &d);
  return d;
}

Vec3 boxGradient(const Aabb& box, const Vec3& p) {
  const Vec3 c = box.center(), hs = 0.5 * box.size();
  const Vec3 q = glm::abs(p - c) - hs;
  const Vec3 sg(p.x < c.x ? -1.0 : 1.0, p.y < c.y ? -1.0 : 1.0, p.z < c.z ? -1.0 : 1.0);
  const Vec3 out = glm::max(q, Vec3(0.0));
  const double l = glm::length(out);
  if (l > 0.0) return sg * out / l;
  const int a = q.x >= q.y && q.x >= q.z ? 0 : q.y >= q.z ? 1 : 2;
  Vec3 g(0.0);
  g[a] = sg[a];
  return g;
}

}  // namespace sdfkit::mesh::detail
