#pragma once
// Internal to the contour mesher (mesh/contour.h): the fixed numbering of a cell's corners,
// edges and faces, and the table of surface loops of the 256 sign configurations.
#include <algorithm>
#include <cstdint>

namespace sdfkit::mesh::detail {

// Corner c = x + 2y + 4z. Local edge e = 4a + (db + 2dc) with b = (a+1)%3, c = (a+2)%3 and
// (db, dc) the edge's offsets along b and c. Face f = 2a + s (s = 0: the face at a = 0, s = 1:
// at a = 1); its corners are listed counter-clockwise seen from outside the cell.
// Built at compile time, so the hot loops read constants (no initialisation guard).
struct CubeTables {
  int edgeCorner[12][2] = {};
  int edgeAxis[12] = {};
  int edgeOffset[12][3] = {};
  int faceCorner[6][4] = {};
  int faceEdge[6][4] = {};  // edge between faceCorner[k] and faceCorner[k+1]
  constexpr CubeTables() {
    for (int e = 0; e < 12; ++e) {
      int a = e / 4, j = e % 4, b = (a + 1) % 3, c = (a + 2) % 3;
      int m[3] = {0, 0, 0};
      m[b] = j & 1;
      m[c] = j >> 1;
      edgeAxis[e] = a;
      for (int k = 0; k < 3; ++k) edgeOffset[e][k] = m[k];
      edgeCorner[e][0] = m[0] + 2 * m[1] + 4 * m[2];
      m[a] = 1;
      edgeCorner[e][1] = m[0] + 2 * m[1] + 4 * m[2];
    }
    for (int f = 0; f < 6; ++f) {
      int a = f / 2, s = f % 2, b = (a + 1) % 3, c = (a + 2) % 3;
      const int up[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
      const int down[4][2] = {{0, 0}, {0, 1}, {1, 1}, {1, 0}};
      int pts[4][3] = {};
      for (int k = 0; k < 4; ++k) {
        const int* bc = s ? up[k] : down[k];
        pts[k][a] = s;
        pts[k][b] = bc[0];
        pts[k][c] = bc[1];
        faceCorner[f][k] = pts[k][0] + 2 * pts[k][1] + 4 * pts[k][2];
      }
      for (int k = 0; k < 4; ++k) {
        const int* p = pts[k];
        const int* q = pts[(k + 1) % 4];
        int ax = 0;
        for (int i = 0; i < 3; ++i)
          if (p[i] != q[i]) ax = i;
        int m[3] = {std::min(p[0], q[0]), std::min(p[1], q[1]), std::min(p[2], q[2])};
        faceEdge[f][k] = 4 * ax + m[(ax + 1) % 3] + 2 * m[(ax + 2) % 3];
      }
    }
  }
};
inline constexpr CubeTables kCube{};
inline const CubeTables& cube() { return kCube; }

/// The surface's loops on one cell's boundary, as cycles of local edges.
struct CellLoops {
  int count = 0;
  int start[13];  // loop i = edges[start[i] .. start[i+1])
  int8_t edges[24];
  int8_t next[12];     // next[e]: the segment from e ends at next[e] (-1 if no crossing)
  int8_t segFace[12];  // face of the segment starting at e
  int ambiguous = 0;   // faces with four crossings
  int len(int i) const { return start[i + 1] - start[i]; }
};

/// Loops of the 256 sign configurations without an ambiguous face (those depend on the signs
/// alone); cells with an ambiguous face are computed from their values (cellLoops(),
/// cell_topology.h). Built on first use (cube_tables.cpp).
struct LoopTable {
  CellLoops loops[256];
  bool ambiguous[256];
  LoopTable();
};
inline const LoopTable& loopTable() {
  static const LoopTable table;
  return table;
}

}  // namespace sdfkit::mesh::detail
