#pragma once
// Internal to the contour mesher (mesh/contour.h): the topology both meshers share. Per cell,
// the surface's segments on each face (the asymptotic decider settles faces with four
// crossings from the face's values alone, so neighbouring cells agree) chain into loops on the
// cell's boundary; dc additionally splits a loop where it and the loop of the upper neighbour
// cell would share both segments of an ambiguous face (sub-loops).
#include <cstdint>

#include "mesh/cube_tables.h"
#include "mesh/leaf_block.h"

namespace sdfkit::mesh::detail {

/// Asymptotic decider on one face (values in CCW order): true when the positive corners are
/// joined through the face centre. Symmetric in the choice of starting corner and direction,
/// so both cells sharing the face get the same answer.
inline bool positiveJoined(const float f[4]) {
  double num = double(f[0]) * double(f[2]) - double(f[1]) * double(f[3]);
  double den = (double(f[0]) + double(f[2])) - (double(f[1]) + double(f[3]));
  return num / den >= 0.0;
}

/// The loops of the cell with corner values v (corner order of cube_tables.h).
void computeLoops(const float v[8], CellLoops& out);

/// The loops of a cell: from the table when no face is ambiguous, else computed into scratch.
inline const CellLoops& cellLoops(const float v[8], CellLoops& scratch) {
  const LoopTable& table = loopTable();
  int cfg = 0;
  for (int c = 0; c < 8; ++c) cfg |= int(v[c] < 0.0f) << c;
  if (!table.ambiguous[cfg]) return table.loops[cfg];
  computeLoops(v, scratch);
  return scratch;
}

/// Whether one loop of the cell contains both segments of face f (which has four crossings).
bool faceDoubled(const CellLoops& L, int f);

/// dc: which + faces of the cell at block coordinates (x, y, z) need a split (this cell and
/// its upper neighbour both join the face's two segments into one loop). B is the leaf's
/// value block (leaf_block.h), which holds the upper neighbour cells too.
inline void splitFaces(const CellLoops& L, const float* B, int x, int y, int z, bool split[3]) {
  for (int a = 0; a < 3; ++a) {
    split[a] = false;
    if (!faceDoubled(L, 2 * a + 1)) continue;
    float nv[8];
    cellCorners(B, x + (a == 0), y + (a == 1), z + (a == 2), nv);
    CellLoops NL;
    computeLoops(nv, NL);
    split[a] = faceDoubled(NL, 2 * a);
  }
}

/// A sub-loop of a cell: a cycle of local edges; `chordAfter[k]` marks the step k -> k+1 as a
/// chord (a split, not a segment on a face).
struct SubLoop {
  int8_t edges[12];
  bool chordAfter[12];
  int n = 0;
};

/// The cell's loops as sub-loops, split (dc only) on the + faces marked in splitFace (see
/// splitFaces()). Returns their number.
int buildSubLoops(const CellLoops& L, const bool splitFace[3], SubLoop out[12]);

}  // namespace sdfkit::mesh::detail
