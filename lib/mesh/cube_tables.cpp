// The loop table of the 256 sign configurations; see cube_tables.h.
#include "mesh/cube_tables.h"

#include "mesh/cell_topology.h"

namespace sdfkit::mesh::detail {

LoopTable::LoopTable() {
  const CubeTables& T = cube();
  for (int cfg = 0; cfg < 256; ++cfg) {
    float v[8];
    for (int c = 0; c < 8; ++c) v[c] = (cfg >> c) & 1 ? -1.0f : 1.0f;
    ambiguous[cfg] = false;
    for (int f = 0; f < 6; ++f) {
      bool alternating = true;
      for (int k = 0; k < 4; ++k) alternating = alternating && ((v[T.faceCorner[f][k]] < 0) != (v[T.faceCorner[f][(k + 1) % 4]] < 0));
      ambiguous[cfg] = ambiguous[cfg] || alternating;
    }
    computeLoops(v, loops[cfg]);
  }
}

}  // namespace sdfkit::mesh::detail
