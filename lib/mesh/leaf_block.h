#pragma once
// Internal to the contour mesher (mesh/contour.h): what the passes know about one leaf of the
// level set — its values, its 27-leaf neighbourhood, the numbering of its crossings and cells —
// and the leaf-local addressing that reads them. No OpenVDB type appears here: the leaves are
// gathered in contour.cpp, and the passes only see their value buffers.
// Everything here runs per cell or per edge, so it is inline.
#include <glm/vec3.hpp>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#include "core/math.h"
#include "mesh/cube_tables.h"

namespace sdfkit::mesh::detail {

constexpr uint32_t kNone = 0xffffffffu;   // no crossing / no vertex
constexpr uint32_t kSplit = 0xfffffffeu;  // dc: a quad corner held by two vertices of a split loop
constexpr int kStride[3] = {64, 8, 1};    // LeafNode offset strides for x, y, z

/// Per-leaf crossing and cell data. Crossings are numbered leaf by leaf, and inside a leaf in
/// row order (x, y), then axis, then z; rowBits[x * 8 + y] holds bit 8 a + z for the voxel (x, y, z)
/// whose edge to its +a neighbour changes sign, rowPrefix the crossings before that row.
struct LeafData {
  glm::ivec3 origin{0};           // index coordinates of the leaf's first voxel
  const float* values = nullptr;  // the leaf's 512 values (LeafNode offset order)
  uint32_t rowBits[64] = {};
  uint16_t rowPrefix[64] = {};
  // Edges into the leaf from a lower block without a leaf (possible with a narrow band):
  // lowBits[a] bit p 8 + q for the edge from local -1 along a (p, q: the other two local
  // coordinates in x, y, z order), numbered after the leaf's own crossings.
  uint64_t lowBits[3] = {};
  uint16_t lowPrefix[3] = {};
  uint16_t ownCount = 0;
  std::vector<uint16_t> cells;  // the cells with a sign change this leaf owns (packCell)
  uint32_t crossingCount = 0;
  uint32_t crossingBase = 0;
  uint32_t loopCount = 0, loopBase = 0;    // dc vertices (after splits)
  uint32_t extraCount = 0, extraBase = 0;  // mc centre vertices
  uint64_t thinPossible = 0, thinDetected = 0, ambiguous = 0, splits = 0;
  std::vector<Vec3f> thinPoints;  // midpoints of the detected thin-feature edges (world space)
};

/// The 27 leaf-sized blocks around a leaf (offsets (dx, dy, dz) in {-1, 0, 1}^3, index
/// (dx+1) 9 + (dy+1) 3 + (dz+1); 13 is the leaf itself): a leaf index, or -1 and the block's
/// uniform value (a block without a leaf is one tile or background value).
struct Neighbourhood {
  int32_t leaf[27];
  float value[27];
};
constexpr int kSelf = 13;
inline int blockOf(int x, int y, int z) { return ((x >> 3) + 1) * 9 + ((y >> 3) + 1) * 3 + ((z >> 3) + 1); }
inline int localOffset(int x, int y, int z) { return ((x & 7) << 6) | ((y & 7) << 3) | (z & 7); }

/// Value at leaf-local coordinates x, y, z in [-8, 16).
inline float valueAt(const std::vector<LeafData>& leaves, const Neighbourhood& N, int x, int y, int z) {
  const int b = blockOf(x, y, z);
  const int32_t l = N.leaf[b];
  return l < 0 ? N.value[b] : leaves[size_t(l)].values[localOffset(x, y, z)];
}

inline int lowIndex(int axis, int x, int y, int z) {
  const int c[3] = {x & 7, y & 7, z & 7};
  return c[axis == 0 ? 1 : 0] * 8 + c[axis == 2 ? 1 : 2];
}

/// Global id of the crossing on the edge from local voxel (x, y, z) (in [-8, 16)) along +axis.
inline uint32_t crossingAt(const std::vector<LeafData>& leaves, const Neighbourhood& N, int x, int y, int z, int axis) {
  const int32_t l = N.leaf[blockOf(x, y, z)];
  if (l < 0) {
    const int u[3] = {x, y, z};
    if ((u[axis] & 7) != 7) return kNone;
    const int32_t l2 = N.leaf[blockOf(x + (axis == 0), y + (axis == 1), z + (axis == 2))];
    if (l2 < 0) return kNone;
    const LeafData& L = leaves[size_t(l2)];
    const int bit = lowIndex(axis, x, y, z);
    const uint64_t bits = L.lowBits[axis];
    if (!((bits >> bit) & 1u)) return kNone;
    return L.crossingBase + L.ownCount + L.lowPrefix[axis] + uint32_t(popcount64(bits & ((uint64_t(1) << bit) - 1u)));
  }
  const LeafData& L = leaves[size_t(l)];
  const int row = ((x & 7) << 3) | (y & 7), bit = 8 * axis + (z & 7);
  const uint32_t bits = L.rowBits[row];
  if (!((bits >> bit) & 1u)) return kNone;
  return L.crossingBase + L.rowPrefix[row] + uint32_t(popcount64(bits & ((1u << bit) - 1u)));
}

/// Ids of the crossings on a cell's 12 edges (kNone where an edge has none); `next` is the
/// cell's CellLoops::next (an edge has a crossing exactly when a segment starts at it).
inline void cellCrossings(const std::vector<LeafData>& leaves, const Neighbourhood& N, const int8_t next[12], int x, int y,
                          int z, uint32_t ids[12]) {
  const CubeTables& T = cube();
  for (int e = 0; e < 12; ++e)
    ids[e] = next[e] >= 0 ? crossingAt(leaves, N, x + T.edgeOffset[e][0], y + T.edgeOffset[e][1], z + T.edgeOffset[e][2], T.edgeAxis[e])
                          : kNone;
}

/// The values at local coordinates [-1, 10)^3 of a leaf (the leaf, the last layer of its -x,
/// -y, -z neighbours and the first two of its +x, +y, +z neighbours): everything its cells
/// and their upper neighbour cells read.
constexpr int kB = 11;
inline void fillBlock(const std::vector<LeafData>& leaves, const Neighbourhood& N, float* B) {
  auto at = [&](int b, int off) {
    const int32_t l = N.leaf[b];
    return l >= 0 ? leaves[size_t(l)].values[off] : N.value[b];
  };
  for (int x = -1; x < kB - 1; ++x)
    for (int y = -1; y < kB - 1; ++y) {
      float* row = B + ((x + 1) * kB + (y + 1)) * kB;
      const int b0 = blockOf(x, y, 0);
      const int off = localOffset(x, y, 0);
      const int32_t l0 = N.leaf[b0];
      row[0] = at(b0 - 1, off + 7);
      if (l0 >= 0) std::memcpy(row + 1, leaves[size_t(l0)].values + off, 8 * sizeof(float));
      else std::fill(row + 1, row + 9, N.value[b0]);
      row[9] = at(b0 + 1, off);
      row[10] = at(b0 + 1, off + 1);
    }
}
inline float blockValue(const float* B, int x, int y, int z) { return B[((x + 1) * kB + (y + 1)) * kB + (z + 1)]; }
inline void cellCorners(const float* B, int x, int y, int z, float v[8]) {
  for (int c = 0; c < 8; ++c) v[c] = blockValue(B, x + (c & 1), y + ((c >> 1) & 1), z + ((c >> 2) & 1));
}
inline bool mixedCell(const float v[8]) {
  bool in0 = v[0] < 0.0f;
  for (int c = 1; c < 8; ++c)
    if ((v[c] < 0.0f) != in0) return true;
  return false;
}

/// Cells are numbered by their min corner at local coordinates in [-1, 8)^3: a leaf owns its
/// own 512 cells, and also the cells that reach into it from a lower block without a leaf
/// when it holds the first of their corners (in corner order) that lies in a leaf. With a
/// narrow band a sign-changing cell's min corner can be outside every leaf.
inline uint16_t packCell(int x, int y, int z) { return uint16_t(((x + 1) << 8) | ((y + 1) << 4) | (z + 1)); }
inline void unpackCell(uint16_t c, int& x, int& y, int& z) { x = (c >> 8) - 1, y = ((c >> 4) & 15) - 1, z = (c & 15) - 1; }
inline bool ownsCell(const Neighbourhood& N, int x, int y, int z) {
  if (x >= 0 && y >= 0 && z >= 0) return true;
  for (int c = 0; c < 8; ++c) {
    const int b = blockOf(x + (c & 1), y + ((c >> 1) & 1), z + ((c >> 2) & 1));
    if (N.leaf[b] >= 0) return b == kSelf;
  }
  return false;
}

}  // namespace sdfkit::mesh::detail
