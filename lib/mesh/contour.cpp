// Marching cubes and dual contouring over a sparse OpenVDB level set; see contour.h.
#include "mesh/contour.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <array>
#include <atomic>
#include <cstring>
#include <functional>
#include <map>
#include <optional>
#include <unordered_map>

#include "core/error.h"
#include "core/process.h"
#include "eval/prune.h"
#include "grid/vdb_access.h"
#include "mesh/vdb_mesher.h"

namespace sdfkit::mesh {

namespace {

using openvdb::Coord;
using GridT = openvdb::FloatGrid;
using LeafT = GridT::TreeType::LeafNodeType;
constexpr uint32_t kNone = 0xffffffffu;
constexpr uint32_t kSplit = 0xfffffffeu;
constexpr int kStride[3] = {64, 8, 1};  // LeafNode offset strides for x, y, z
// Programs of at least this many instructions get finite-difference crossing normals (see pass 2).
constexpr size_t kDifferenceNormalsFrom = 48;

// ---------------------------------------------------------------------------------------
// Cube tables. Corner c = x + 2y + 4z. Local edge e = 4a + (db + 2dc) with b = (a+1)%3,
// c = (a+2)%3 and (db, dc) the edge's offsets along b and c. Face f = 2a + s (s = 0: the
// face at a = 0, s = 1: at a = 1); its corners are listed counter-clockwise seen from
// outside the cell.
struct CubeTables {
  int edgeCorner[12][2];
  int edgeAxis[12];
  int edgeOffset[12][3];
  int faceCorner[6][4];
  int faceEdge[6][4];  // edge between faceCorner[k] and faceCorner[k+1]
  CubeTables() {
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
      int pts[4][3];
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
const CubeTables& cube() {
  static const CubeTables t;
  return t;
}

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

/// Asymptotic decider on one face (values in CCW order): true when the positive corners are
/// joined through the face centre. Symmetric in the choice of starting corner and direction,
/// so both cells sharing the face get the same answer.
bool positiveJoined(const float f[4]) {
  double num = double(f[0]) * double(f[2]) - double(f[1]) * double(f[3]);
  double den = (double(f[0]) + double(f[2])) - (double(f[1]) + double(f[3]));
  return num / den >= 0.0;
}

void computeLoops(const float v[8], CellLoops& out) {
  const CubeTables& T = cube();
  for (int e = 0; e < 12; ++e) out.next[e] = -1, out.segFace[e] = -1;
  out.ambiguous = 0;
  for (int f = 0; f < 6; ++f) {
    float fv[4];
    bool in[4];
    for (int k = 0; k < 4; ++k) {
      fv[k] = v[T.faceCorner[f][k]];
      in[k] = fv[k] < 0.0f;
    }
    int order[4], types[4], n = 0;  // types: 1 = enter (- to +), 0 = exit
    for (int k = 0; k < 4; ++k) {
      if (in[k] == in[(k + 1) % 4]) continue;
      order[n] = T.faceEdge[f][k];
      types[n] = in[k] ? 1 : 0;
      ++n;
    }
    if (n == 2) {
      int x = types[0] == 0 ? order[0] : order[1];
      int e = types[0] == 1 ? order[0] : order[1];
      out.next[x] = int8_t(e);
      out.segFace[x] = int8_t(f);
    } else if (n == 4) {
      ++out.ambiguous;
      int s = types[0] == 1 ? 0 : 1;  // index of the first enter
      int e1 = order[s], x1 = order[(s + 1) % 4], e2 = order[(s + 2) % 4], x2 = order[(s + 3) % 4];
      if (positiveJoined(fv)) {
        out.next[x1] = int8_t(e2), out.next[x2] = int8_t(e1);
      } else {
        out.next[x1] = int8_t(e1), out.next[x2] = int8_t(e2);
      }
      out.segFace[x1] = int8_t(f);
      out.segFace[x2] = int8_t(f);
    }
  }
  bool seen[12] = {false};
  int at = 0;
  out.count = 0;
  for (int e0 = 0; e0 < 12; ++e0) {
    if (out.next[e0] < 0 || seen[e0]) continue;
    out.start[out.count++] = at;
    int e = e0;
    while (!seen[e]) {
      seen[e] = true;
      out.edges[at++] = int8_t(e);
      e = out.next[e];
    }
  }
  out.start[out.count] = at;
}

/// Loops of the 256 sign configurations without an ambiguous face (those depend on the signs
/// alone); cells with an ambiguous face are computed from their values.
struct LoopTable {
  CellLoops loops[256];
  bool ambiguous[256];
  LoopTable() {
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
};
const CellLoops& cellLoops(const float v[8], CellLoops& scratch) {
  static const LoopTable table;
  int cfg = 0;
  for (int c = 0; c < 8; ++c) cfg |= int(v[c] < 0.0f) << c;
  if (!table.ambiguous[cfg]) return table.loops[cfg];
  computeLoops(v, scratch);
  return scratch;
}

/// Whether one loop of the cell contains both segments of face f (which has four crossings).
bool faceDoubled(const CellLoops& L, int f) {
  int starts[2], n = 0;
  for (int e = 0; e < 12 && n < 2; ++e)
    if (L.segFace[e] == f) starts[n++] = e;
  if (n != 2) return false;
  int la = -1, lb = -1;
  for (int i = 0; i < L.count; ++i)
    for (int k = L.start[i]; k < L.start[i + 1]; ++k) {
      if (L.edges[k] == starts[0]) la = i;
      if (L.edges[k] == starts[1]) lb = i;
    }
  return la == lb && la >= 0;
}

/// Per-leaf crossing and cell data. Crossings are numbered leaf by leaf, and inside a leaf in
/// row order (x, y), then axis, then z; rowBits[x * 8 + y] holds bit 8 a + z for the voxel (x, y, z)
/// whose edge to its +a neighbour changes sign, rowPrefix the crossings before that row.
struct LeafData {
  Coord origin;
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
    return L.crossingBase + L.ownCount + L.lowPrefix[axis] + uint32_t(__builtin_popcountll(bits & ((uint64_t(1) << bit) - 1u)));
  }
  const LeafData& L = leaves[size_t(l)];
  const int row = ((x & 7) << 3) | (y & 7), bit = 8 * axis + (z & 7);
  const uint32_t bits = L.rowBits[row];
  if (!((bits >> bit) & 1u)) return kNone;
  return L.crossingBase + L.rowPrefix[row] + uint32_t(__builtin_popcount(bits & ((1u << bit) - 1u)));
}

/// The values at local coordinates [-1, 10)^3 of a leaf (the leaf, the last layer of its -x,
/// -y, -z neighbours and the first two of its +x, +y, +z neighbours): everything its cells
/// and their upper neighbour cells read.
constexpr int kB = 11;
void fillBlock(const std::vector<LeafData>& leaves, const Neighbourhood& N, float* B) {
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
void cellCorners(const float* B, int x, int y, int z, float v[8]) {
  for (int c = 0; c < 8; ++c) v[c] = blockValue(B, x + (c & 1), y + ((c >> 1) & 1), z + ((c >> 2) & 1));
}
bool mixedCell(const float v[8]) {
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
bool ownsCell(const Neighbourhood& N, int x, int y, int z) {
  if (x >= 0 && y >= 0 && z >= 0) return true;
  for (int c = 0; c < 8; ++c) {
    const int b = blockOf(x + (c & 1), y + ((c >> 1) & 1), z + ((c >> 2) & 1));
    if (N.leaf[b] >= 0) return b == kSelf;
  }
  return false;
}

uint64_t leafKey(const Coord& c) {
  return (uint64_t(uint32_t(c.x() >> 3) & 0x1fffffu) << 42) | (uint64_t(uint32_t(c.y() >> 3) & 0x1fffffu) << 21) |
         uint64_t(uint32_t(c.z() >> 3) & 0x1fffffu);
}

/// A sub-loop of a cell: a cycle of local edges; `chord[k]` marks the step k -> k+1 as a chord.
struct SubLoop {
  int8_t edges[12];
  bool chordAfter[12];
  int n = 0;
};

/// Splits loops (dc only) where this cell and its upper neighbour across a face would join
/// the same two loops twice. Returns the sub-loops.
int buildSubLoops(const CellLoops& L, const bool splitFace[3], SubLoop out[12]) {
  int n = 0;
  for (int i = 0; i < L.count; ++i) {
    SubLoop s;
    for (int k = L.start[i]; k < L.start[i + 1]; ++k) {
      s.edges[s.n] = L.edges[k];
      s.chordAfter[s.n] = false;
      ++s.n;
    }
    out[n++] = s;
  }
  for (int a = 0; a < 3; ++a) {
    if (!splitFace[a]) continue;
    const int f = 2 * a + 1;
    int starts[2], ns = 0;
    for (int e = 0; e < 12 && ns < 2; ++e)
      if (L.segFace[e] == f) starts[ns++] = e;
    if (ns != 2) continue;
    for (int i = 0; i < n; ++i) {
      SubLoop& s = out[i];
      int ia = -1, ic = -1;
      for (int k = 0; k < s.n; ++k) {
        if (s.edges[k] == starts[0] && !s.chordAfter[k]) ia = k;
        if (s.edges[k] == starts[1] && !s.chordAfter[k]) ic = k;
      }
      if (ia < 0 || ic < 0) continue;
      // Split the cycle at ia and ic: A = edges ia..ic (chord ic -> ia), B = ic..ia (chord ia -> ic).
      SubLoop A, B;
      for (int k = ia;; k = (k + 1) % s.n) {
        A.edges[A.n] = s.edges[k];
        A.chordAfter[A.n] = (k == ic) ? true : s.chordAfter[k];
        ++A.n;
        if (k == ic) break;
      }
      for (int k = ic;; k = (k + 1) % s.n) {
        B.edges[B.n] = s.edges[k];
        B.chordAfter[B.n] = (k == ia) ? true : s.chordAfter[k];
        ++B.n;
        if (k == ia) break;
      }
      s = A;
      out[n++] = B;
      break;
    }
  }
  return n;
}

/// Symmetric 3x3 eigen-decomposition (cyclic Jacobi). Columns of V are eigenvectors.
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

/// QEF minimiser: argmin sum (n_i . (x - p_i))^2, pseudo-inverse with relative truncation,
/// biased toward the mass point, clamped to the cell box.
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

bool insideBox(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  return p.x >= lo.x && p.y >= lo.y && p.z >= lo.z && p.x <= hi.x && p.y <= hi.y && p.z <= hi.z;
}

/// Splits quads (corners counter-clockwise, indices into `pos`) into two triangles each, along
/// the diagonal whose midpoint lies closer to the surface; without `evalMidpoints` (no SDF),
/// along the shorter diagonal. evalMidpoints(x, y, z, n, d) evaluates the SDF at n points.
using MidpointEval = std::function<void(const float*, const float*, const float*, size_t, float*)>;
void splitQuads(const std::vector<std::array<uint32_t, 4>>& quads, const std::vector<Vec3f>& pos,
                const MidpointEval& evalMidpoints, uint32_t* out) {
  const size_t nq = quads.size();
  std::vector<float> qx(2 * nq), qy(2 * nq), qz(2 * nq), qd(2 * nq);
  for (size_t q = 0; q < nq; ++q)
    for (size_t d = 0; d < 2; ++d) {
      Vec3 m = 0.5 * (Vec3(pos[quads[q][d]]) + Vec3(pos[quads[q][d + 2]]));
      qx[2 * q + d] = float(m.x), qy[2 * q + d] = float(m.y), qz[2 * q + d] = float(m.z);
    }
  if (evalMidpoints && nq) evalMidpoints(qx.data(), qy.data(), qz.data(), 2 * nq, qd.data());
  for (size_t q = 0; q < nq; ++q) {
    const auto& Q = quads[q];
    const bool useFirst = evalMidpoints ? std::abs(qd[2 * q]) <= std::abs(qd[2 * q + 1])
                                        : glm::length(Vec3(pos[Q[0]]) - Vec3(pos[Q[2]])) <=
                                              glm::length(Vec3(pos[Q[1]]) - Vec3(pos[Q[3]]));
    const uint32_t t[6] = {Q[0], Q[1], useFirst ? Q[2] : Q[3], useFirst ? Q[0] : Q[1], Q[2], Q[3]};
    std::copy(t, t + 6, out + 6 * q);
  }
}
void splitQuads(const std::vector<std::array<uint32_t, 4>>& quads, const std::vector<Vec3f>& pos,
                const MidpointEval& evalMidpoints, std::vector<uint32_t>& out) {
  const size_t at = out.size();
  out.resize(at + 6 * quads.size());
  splitQuads(quads, pos, evalMidpoints, out.data() + at);
}

}  // namespace

Mesh contourLevelSet(grid::LevelSet levelSet, const eval::Program* program, ContourMethod method,
                     const ContourOptions& opt, ContourStats* statsOut) {
  Stopwatch clock, phase;
  ContourStats stats;
  auto endPhase = [&](const char* name) {
    stats.phaseSeconds.emplace_back(name, phase.seconds());
    phase.reset();
  };
  auto gridPtr = grid::vdbGrid(levelSet);
  if (!gridPtr) throw Error(ErrorKind::Internal, "contourLevelSet: empty level set");
  const GridT& grid = *gridPtr;
  const double h = grid.voxelSize()[0];
  const bool dc = method == ContourMethod::DualContouring;
  const uint64_t evalStart = program ? program->evaluationCount() : 0;
  const CubeTables& T = cube();

  // Leaves in the tree's (deterministic) order, their values, and their neighbourhoods.
  std::vector<LeafData> leaves;
  leaves.reserve(grid.tree().leafCount());
  for (auto it = grid.tree().cbeginLeaf(); it; ++it) {
    LeafData d;
    d.origin = it->origin();
    d.values = it->buffer().data();  // loads delayed (out-of-core) leaves, here on one thread
    leaves.push_back(std::move(d));
  }
  std::unordered_map<uint64_t, uint32_t> leafIndex;
  leafIndex.reserve(leaves.size() * 2);
  for (size_t i = 0; i < leaves.size(); ++i) leafIndex.emplace(leafKey(leaves[i].origin), uint32_t(i));

  // Large trees are pruned per leaf (through 128^3 and 32^3 blocks): every SDF query of the
  // mesher lies within two voxels of the leaf it is made for.
  std::unique_ptr<eval::LeafPrograms> leafPrograms;
  if (program && program->code().size() > 24) {
    std::vector<std::array<int, 3>> origins(leaves.size());
    for (size_t i = 0; i < leaves.size(); ++i) origins[i] = {leaves[i].origin.x(), leaves[i].origin.y(), leaves[i].origin.z()};
    leafPrograms = std::make_unique<eval::LeafPrograms>(*program, origins, h, 2);
  }
  auto progFor = [&](size_t li) -> const eval::Program& { return leafPrograms ? leafPrograms->forLeaf(li) : *program; };

  struct Tls {
    explicit Tls(const GridT& g, const eval::Program* p) : acc(g.getConstAccessor()) {
      if (p) ws.emplace(p->workspace());
    }
    GridT::ConstAccessor acc;
    std::optional<eval::Workspace> ws;
    std::vector<Vec3> nbrP, nbrN;
    std::vector<float> x, y, z, d;
    std::vector<uint32_t> active;
  };
  tbb::enumerable_thread_specific<std::unique_ptr<Tls>> tls([&] { return std::make_unique<Tls>(grid, program); });
  auto local = [&]() -> Tls& { return *tls.local(); };
  // Refinement, projection and diagonal tests evaluate in single precision (the mesh is stored
  // in single precision too); a point counts as on the surface when |f| < tolerance, well above
  // the float rounding of a distance (about 1e-7 of the coordinates' magnitude).
  const double tolerance = 1e-4 * h;
  // Evaluates the points p[active[j]] of leaf li (distances into t.d[j]).
  auto evalActive = [&](size_t li, Tls& t, const std::vector<Vec3>& p) {
    const size_t m = t.active.size();
    t.x.resize(m), t.y.resize(m), t.z.resize(m), t.d.resize(m);
    for (size_t j = 0; j < m; ++j) {
      const Vec3& q = p[t.active[j]];
      t.x[j] = float(q.x), t.y[j] = float(q.y), t.z[j] = float(q.z);
    }
    progFor(li).eval(t.x.data(), t.y.data(), t.z.data(), m, t.d.data(), *t.ws);
  };

  std::vector<Neighbourhood> nbrs(leaves.size());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size(), 64), [&](const tbb::blocked_range<size_t>& r) {
    Tls& t = local();
    for (size_t li = r.begin(); li < r.end(); ++li)
      for (int b = 0; b < 27; ++b) {
        const Coord o = leaves[li].origin.offsetBy(8 * (b / 9 - 1), 8 * ((b / 3) % 3 - 1), 8 * (b % 3 - 1));
        auto it = leafIndex.find(leafKey(o));
        nbrs[li].leaf[b] = it == leafIndex.end() ? -1 : int32_t(it->second);
        nbrs[li].value[b] = it == leafIndex.end() ? t.acc.getValue(o) : 0.0f;
      }
  });

  endPhase("setup");
  // dc: which + faces of the cell at local (x, y, z) need a split (this cell and its upper
  // neighbour both join the face's two segments into one loop).
  auto splitFaces = [&](const CellLoops& L, const float* B, int x, int y, int z, bool split[3]) {
    for (int a = 0; a < 3; ++a) {
      split[a] = false;
      if (!dc || !faceDoubled(L, 2 * a + 1)) continue;
      float nv[8];
      cellCorners(B, x + (a == 0), y + (a == 1), z + (a == 2), nv);
      CellLoops NL;
      computeLoops(nv, NL);
      split[a] = faceDoubled(NL, 2 * a);
    }
  };

  // ---- 1. Per leaf: edge crossings (one per sign-changing edge from a leaf voxel to its +x/+y/+z
  // neighbour), the cells with a sign change, and their loop counts (for global numbering).
  tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size(), 4), [&](const tbb::blocked_range<size_t>& r) {
    Tls& t = local();
    float B[kB * kB * kB];
    std::vector<float> mx, my, mz, md;  // thin-feature checks: midpoints, single precision
    for (size_t li = r.begin(); li < r.end(); ++li) {
      LeafData& L = leaves[li];
      fillBlock(leaves, nbrs[li], B);
      // Sign and near-surface bit rows over z for every (x, y) of the block: bit z + 1 of
      // neg[x + 1][y + 1] is set when the value at local (x, y, z) is negative.
      uint16_t neg[kB][kB], near[kB][kB];
      for (int x = 0; x < kB; ++x)
        for (int y = 0; y < kB; ++y) {
          const float* row = B + (x * kB + y) * kB;
          uint16_t n = 0, c = 0;
          for (int z = 0; z < kB; ++z) {
            n |= uint16_t((row[z] < 0.0f) << z);
            c |= uint16_t((double(std::abs(row[z])) < h) << z);
          }
          neg[x][y] = n, near[x][y] = c;
        }
      auto N0 = [&](int x, int y) { return uint32_t(neg[x + 1][y + 1]); };
      auto C0 = [&](int x, int y) { return uint32_t(near[x + 1][y + 1]); };
      uint32_t count = 0;
      mx.clear(), my.clear(), mz.clear(), md.clear();
      for (int x = 0; x < 8; ++x)
        for (int y = 0; y < 8; ++y) {
          const int row = x * 8 + y;
          const uint32_t n0 = N0(x, y);
          const uint32_t e[3] = {((n0 ^ N0(x + 1, y)) >> 1) & 0xffu, ((n0 ^ N0(x, y + 1)) >> 1) & 0xffu, ((n0 ^ (n0 >> 1)) >> 1) & 0xffu};
          L.rowPrefix[row] = uint16_t(count);
          L.rowBits[row] = e[0] | (e[1] << 8) | (e[2] << 16);
          count += uint32_t(__builtin_popcount(L.rowBits[row]));
          // Same-sign edges whose ends are both within a voxel of the surface: possibly a
          // feature thinner than a voxel between them (checked at the midpoint below).
          const uint32_t c0 = C0(x, y);
          const uint32_t both[3] = {((c0 & C0(x + 1, y)) >> 1) & 0xffu & ~e[0], ((c0 & C0(x, y + 1)) >> 1) & 0xffu & ~e[1],
                                    ((c0 & (c0 >> 1)) >> 1) & 0xffu & ~e[2]};
          for (int a = 0; a < 3; ++a)
            for (uint32_t bits = both[a]; bits; bits &= bits - 1) {
              const int z = __builtin_ctz(bits);
              const float v0 = blockValue(B, x, y, z);
              const float v1 = blockValue(B, x + (a == 0), y + (a == 1), z + (a == 2));
              if (!(std::abs(double(v0)) + std::abs(double(v1)) < h)) continue;
              L.thinPossible++;
              const Coord c = L.origin.offsetBy(x, y, z);
              mx.push_back(float((c.x() + (a == 0 ? 0.5 : 0.0)) * h));
              my.push_back(float((c.y() + (a == 1 ? 0.5 : 0.0)) * h));
              mz.push_back(float((c.z() + (a == 2 ? 0.5 : 0.0)) * h));
              md.push_back(v0 < 0.0f ? -1.0f : 1.0f);
            }
        }
      L.ownCount = uint16_t(count);
      const Neighbourhood& N = nbrs[li];
      for (int a = 0; a < 3; ++a) {
        L.lowPrefix[a] = uint16_t(count - L.ownCount);
        if (N.leaf[kSelf - (a == 0 ? 9 : a == 1 ? 3 : 1)] >= 0) continue;  // that leaf owns these edges
        for (int p = 0; p < 8; ++p) {
          uint64_t m = 0;
          if (a == 0) m = ((N0(-1, p) ^ N0(0, p)) >> 1) & 0xffu;                     // bits q = z
          else if (a == 1) m = ((N0(p, -1) ^ N0(p, 0)) >> 1) & 0xffu;                // bits q = z
          else for (int q = 0; q < 8; ++q) m |= uint64_t(((N0(p, q) ^ (N0(p, q) >> 1)) & 1u)) << q;  // z = -1 to 0
          L.lowBits[a] |= m << (p * 8);
        }
        count += uint32_t(__builtin_popcountll(L.lowBits[a]));
      }
      L.crossingCount = count;
      if (program && !mx.empty()) {
        t.d.resize(mx.size());
        progFor(li).eval(mx.data(), my.data(), mz.data(), mx.size(), t.d.data(), *t.ws);
        for (size_t i = 0; i < mx.size(); ++i)
          if ((t.d[i] < 0.0f) != (md[i] < 0.0f) && std::abs(double(t.d[i])) > 1e-3 * h) L.thinDetected++;
      }
      float v[8];
      CellLoops scratch;
      SubLoop subs[12];
      const bool lowerGaps = N.leaf[kSelf - 9] < 0 || N.leaf[kSelf - 3] < 0 || N.leaf[kSelf - 1] < 0 || N.leaf[kSelf - 12] < 0 ||
                             N.leaf[kSelf - 10] < 0 || N.leaf[kSelf - 4] < 0 || N.leaf[0] < 0;
      const int first = lowerGaps ? -1 : 0;
      for (int x = first; x < 8; ++x)
        for (int y = first; y < 8; ++y) {
          // Cells (x, y, z) whose eight corners are not all of one sign, for all z at once.
          const uint32_t r[4] = {N0(x, y), N0(x + 1, y), N0(x, y + 1), N0(x + 1, y + 1)};
          const uint32_t all = r[0] & r[1] & r[2] & r[3], any = r[0] | r[1] | r[2] | r[3];
          uint32_t mixed = ((any | (any >> 1)) & ~(all & (all >> 1))) >> (first + 1);
          mixed &= (1u << (8 - first)) - 1u;
          for (; mixed; mixed &= mixed - 1) {
            const int z = __builtin_ctz(mixed) + first;
            if ((x < 0 || y < 0 || z < 0) && !ownsCell(N, x, y, z)) continue;
            cellCorners(B, x, y, z, v);
            L.cells.push_back(packCell(x, y, z));
            const CellLoops& cl = cellLoops(v, scratch);
            L.ambiguous += uint64_t(cl.ambiguous);
            if (dc) {
              int ns = cl.count;
              if (cl.ambiguous) {
                bool split[3];
                splitFaces(cl, B, x, y, z, split);
                ns = buildSubLoops(cl, split, subs);
              }
              L.splits += uint64_t(ns - cl.count);
              L.loopCount += uint32_t(ns);
            } else {
              for (int i = 0; i < cl.count; ++i) L.extraCount += cl.len(i) >= 5 ? 1u : 0u;
            }
          }
        }
    }
  });
  uint32_t numCrossings = 0, numLoops = 0, numExtra = 0;
  for (LeafData& L : leaves) {
    L.crossingBase = numCrossings;
    numCrossings += L.crossingCount;
    L.loopBase = numLoops;
    numLoops += L.loopCount;
    L.extraBase = numExtra;
    numExtra += L.extraCount;
    stats.thinPossible += L.thinPossible;
    stats.thinDetected += L.thinDetected;
    stats.cells += L.cells.size();
    stats.ambiguousFaces += L.ambiguous;
    stats.splitLoops += L.splits;
  }
  stats.crossings = numCrossings;
  stats.loops = numLoops - stats.splitLoops;
  endPhase("cells");

  // ---- 2. Crossing positions (refined on the analytic SDF) and normals.
  std::vector<Vec3f> xPos(numCrossings), xNrm(numCrossings);
  std::vector<uint8_t> xAxis(numCrossings), xMinInside(numCrossings);
  // dc takes each quad's material from its crossing (found by the same evaluation as the normal).
  const bool crossingMaterials = dc && program && opt.materials.size() > 1;
  std::vector<int32_t> xMat(crossingMaterials ? numCrossings : 0);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size(), 4), [&](const tbb::blocked_range<size_t>& r) {
    Tls& t = local();
    std::vector<double> ta, fa, tb, fb, dd;
    std::vector<int8_t> side;
    std::vector<Vec3> p0, pts, grads;
    std::vector<uint8_t> axisOf;
    for (size_t li = r.begin(); li < r.end(); ++li) {
      const LeafData& L = leaves[li];
      if (!L.crossingCount) continue;
      const Neighbourhood& N = nbrs[li];
      const size_t n = L.crossingCount;
      ta.assign(n, 0.0), tb.assign(n, 1.0), fa.resize(n), fb.resize(n), side.assign(n, 0);
      p0.resize(n), axisOf.resize(n);
      uint32_t k = 0;
      for (int row = 0; row < 64; ++row) {
        for (uint32_t bits = L.rowBits[row]; bits; bits &= bits - 1) {
          const int bit = __builtin_ctz(bits), x = row >> 3, y = row & 7, z = bit & 7, a = bit >> 3;
          const int off = localOffset(x, y, z);
          const float v0 = L.values[off];
          const int n1[3] = {x + (a == 0), y + (a == 1), z + (a == 2)};
          const float v1 = n1[a] < 8 ? L.values[off + kStride[a]] : valueAt(leaves, N, n1[0], n1[1], n1[2]);
          const uint32_t g = L.crossingBase + k;
          xAxis[g] = uint8_t(a);
          xMinInside[g] = v0 < 0.0f ? 1 : 0;
          const Coord c = L.origin.offsetBy(x, y, z);
          p0[k] = Vec3(c.x(), c.y(), c.z()) * h;
          axisOf[k] = uint8_t(a);
          fa[k] = v0;
          fb[k] = v1;
          ++k;
        }
      }
      for (int a = 0; a < 3; ++a)
        for (uint64_t bits = L.lowBits[a]; bits; bits &= bits - 1) {
          const int bit = __builtin_ctzll(bits);
          int u[3];
          u[a] = -1, u[a == 0 ? 1 : 0] = bit >> 3, u[a == 2 ? 1 : 2] = bit & 7;
          const float v0 = valueAt(leaves, N, u[0], u[1], u[2]);
          const float v1 = L.values[localOffset(u[0] + (a == 0), u[1] + (a == 1), u[2] + (a == 2))];
          const uint32_t g = L.crossingBase + k;
          xAxis[g] = uint8_t(a);
          xMinInside[g] = v0 < 0.0f ? 1 : 0;
          const Coord c = L.origin.offsetBy(u[0], u[1], u[2]);
          p0[k] = Vec3(c.x(), c.y(), c.z()) * h;
          axisOf[k] = uint8_t(a);
          fa[k] = v0;
          fb[k] = v1;
          ++k;
        }
      auto tOf = [&](size_t i) {
        double den = fb[i] - fa[i];
        double tt = den != 0.0 ? ta[i] - fa[i] * (tb[i] - ta[i]) / den : 0.5 * (ta[i] + tb[i]);
        return std::clamp(tt, ta[i], tb[i]);
      };
      auto along = [&](size_t i, double tt) {
        Vec3 q = p0[i];
        q[axisOf[i]] += h * tt;
        return q;
      };
      // Illinois regula falsi on the analytic SDF, bracketed by the voxel values; a crossing
      // leaves the batch once |f| < tolerance.
      const int iters = program ? opt.refineIterations : 0;
      pts.resize(n);
      t.active.resize(n);
      for (size_t i = 0; i < n; ++i) t.active[i] = uint32_t(i);
      for (int it = 0; it < iters && !t.active.empty(); ++it) {
        for (uint32_t i : t.active) pts[i] = along(i, tOf(i));
        evalActive(li, t, pts);
        size_t keep = 0;
        for (size_t j = 0; j < t.active.size(); ++j) {
          const uint32_t i = t.active[j];
          const double fx = t.d[j], tt = tOf(i);
          if ((fx < 0.0) == (fa[i] < 0.0)) {
            ta[i] = tt, fa[i] = fx;
            if (side[i] == -1) fb[i] *= 0.5;
            side[i] = -1;
          } else {
            tb[i] = tt, fb[i] = fx;
            if (side[i] == 1) fa[i] *= 0.5;
            side[i] = 1;
          }
          if (std::abs(fx) < tolerance) ta[i] = tb[i] = tt;  // converged: the evaluated point is the crossing
          else t.active[keep++] = i;
        }
        t.active.resize(keep);
      }
      // Crossings are kept strictly inside their edge, so that two crossings never share a
      // position (a value of exactly 0 at a voxel would otherwise put several there).
      for (size_t i = 0; i < n; ++i) pts[i] = along(i, std::clamp(tOf(i), 1e-3, 1.0 - 1e-3));
      grads.resize(n);
      if (program && progFor(li).code().size() >= kDifferenceNormalsFrom) {
        // Long programs: a forward-mode (Dual) evaluation costs about ten float ones, so the
        // normal is a float central difference on a tetrahedral stencil (4 evaluations, step
        // h/20) instead. It is kept only where it has unit length within 2e-3 (a distance field
        // with no kink inside the stencil); elsewhere (creases, blends, bounds) the analytic
        // gradient is used, so features still get the normal of the side they lie on.
        const eval::Program& P = progFor(li);
        static const int V[4][3] = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
        const double st = 0.05 * h;
        t.x.resize(4 * n), t.y.resize(4 * n), t.z.resize(4 * n), t.d.resize(4 * n);
        for (size_t i = 0; i < n; ++i)
          for (int k = 0; k < 4; ++k) {
            t.x[4 * i + size_t(k)] = float(pts[i].x + st * V[k][0]);
            t.y[4 * i + size_t(k)] = float(pts[i].y + st * V[k][1]);
            t.z[4 * i + size_t(k)] = float(pts[i].z + st * V[k][2]);
          }
        P.eval(t.x.data(), t.y.data(), t.z.data(), 4 * n, t.d.data(), *t.ws);
        t.active.clear();
        for (size_t i = 0; i < n; ++i) {
          Vec3 g(0.0);
          for (int k = 0; k < 4; ++k) g += double(t.d[4 * i + size_t(k)]) * Vec3(V[k][0], V[k][1], V[k][2]);
          g /= 4.0 * st;
          grads[i] = g;
          if (!(std::abs(glm::length(g) - 1.0) <= 2e-3)) t.active.push_back(uint32_t(i));
        }
        if (!t.active.empty()) {
          std::vector<Vec3> fp(t.active.size()), fg(t.active.size());
          for (size_t j = 0; j < fp.size(); ++j) fp[j] = pts[t.active[j]];
          P.analyticGradients(fp.data(), fp.size(), nullptr, fg.data(), *t.ws);
          for (size_t j = 0; j < fp.size(); ++j) grads[t.active[j]] = fg[j];
        }
        if (crossingMaterials) {
          for (size_t i = 0; i < n; ++i) t.x[i] = float(pts[i].x), t.y[i] = float(pts[i].y), t.z[i] = float(pts[i].z);
          P.eval(t.x.data(), t.y.data(), t.z.data(), n, t.d.data(), *t.ws, &xMat[L.crossingBase]);
        }
      } else if (program) {
        dd.resize(n);
        progFor(li).analyticGradients(pts.data(), n, dd.data(), grads.data(), *t.ws,
                                      crossingMaterials ? &xMat[L.crossingBase] : nullptr);
      } else {
        for (size_t i = 0; i < n; ++i) {
          Vec3 ip = pts[i] / h;
          Vec3 g;
          for (int a = 0; a < 3; ++a) {
            openvdb::Vec3d q1(ip.x, ip.y, ip.z), q0 = q1;
            q1[a] += 0.5, q0[a] -= 0.5;
            g[a] = openvdb::tools::BoxSampler::sample(t.acc, q1) - openvdb::tools::BoxSampler::sample(t.acc, q0);
          }
          grads[i] = g;
        }
      }
      for (size_t i = 0; i < n; ++i) {
        uint32_t g = L.crossingBase + uint32_t(i);
        xPos[g] = Vec3f(pts[i]);
        double len = glm::length(grads[i]);
        Vec3 nn = len > 1e-12 ? grads[i] / len : Vec3(0.0);
        if (len <= 1e-12) nn[xAxis[g]] = xMinInside[g] ? 1.0 : -1.0;
        xNrm[g] = Vec3f(nn);
      }
    }
  });

  endPhase("crossings");
  Mesh mesh;
  mesh.materials = opt.materials.empty() ? std::vector<Material>{Material{"default"}} : opt.materials;
  // Ids of the crossings on a cell's 12 edges (kNone where an edge has none).
  auto cellCrossings = [&](const Neighbourhood& N, const CellLoops& cl, int x, int y, int z, uint32_t ids[12]) {
    for (int e = 0; e < 12; ++e)
      ids[e] = cl.next[e] >= 0 ? crossingAt(leaves, N, x + T.edgeOffset[e][0], y + T.edgeOffset[e][1], z + T.edgeOffset[e][2], T.edgeAxis[e])
                               : kNone;
  };

  if (!dc) {
    // ---- Marching cubes: the loops themselves, triangulated.
    mesh.positions = xPos;
    mesh.normals = xNrm;
    mesh.positions.resize(numCrossings + numExtra);
    mesh.normals.resize(numCrossings + numExtra);
    std::vector<std::vector<uint32_t>> tris(leaves.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size(), 4), [&](const tbb::blocked_range<size_t>& r) {
      Tls& t = local();
      float B[kB * kB * kB];
      std::vector<std::array<uint32_t, 4>> quads;
      std::vector<Vec3> cp, cg;
      std::vector<Coord> cCell;
      for (size_t li = r.begin(); li < r.end(); ++li) {
        const LeafData& L = leaves[li];
        if (L.cells.empty()) continue;
        const Neighbourhood& N = nbrs[li];
        fillBlock(leaves, N, B);
        auto& out = tris[li];
        quads.clear(), cp.clear(), cCell.clear();
        float v[8];
        CellLoops scratch;
        for (uint16_t cell : L.cells) {
          int x, y, z;
          unpackCell(cell, x, y, z);
          cellCorners(B, x, y, z, v);
          const CellLoops& cl = cellLoops(v, scratch);
          uint32_t cid[12];
          cellCrossings(N, cl, x, y, z, cid);
          for (int i = 0; i < cl.count; ++i) {
            uint32_t ids[12];
            int n = cl.len(i);
            bool ok = true;
            for (int k = 0; k < n; ++k) {
              ids[k] = cid[cl.edges[cl.start[i] + k]];
              ok = ok && ids[k] != kNone;
            }
            if (!ok) continue;
            if (n == 3) {
              out.insert(out.end(), {ids[0], ids[1], ids[2]});
            } else if (n == 4) {
              quads.push_back({ids[0], ids[1], ids[2], ids[3]});
            } else {
              uint32_t c = numCrossings + L.extraBase + uint32_t(cp.size());
              Vec3 centre(0.0);
              for (int k = 0; k < n; ++k) centre += Vec3(xPos[ids[k]]);
              cp.push_back(centre / double(n));
              cCell.push_back(L.origin.offsetBy(x, y, z));
              for (int k = 0; k < n; ++k) out.insert(out.end(), {c, ids[k], ids[(k + 1) % n]});
            }
          }
        }
        // Centre vertices of long loops: Newton steps onto the surface, kept inside their cell.
        cg.assign(cp.size(), Vec3(0.0));
        if (program && !cp.empty()) {
          const eval::Program& P = progFor(li);
          for (int it = 0; it < 2; ++it) {
            t.active.resize(cp.size());
            for (size_t i = 0; i < cp.size(); ++i) t.active[i] = uint32_t(i);
            evalActive(li, t, cp);
            P.gradients(cp.data(), cp.size(), cg.data(), *t.ws);
            for (size_t i = 0; i < cp.size(); ++i) {
              double g2 = glm::dot(cg[i], cg[i]);
              if (g2 > 1e-12) cp[i] -= double(t.d[i]) * cg[i] / g2;
              const Coord& o = cCell[i];
              cp[i] = glm::clamp(cp[i], Vec3(o.x(), o.y(), o.z()) * h, Vec3(o.x() + 1, o.y() + 1, o.z() + 1) * h);
            }
          }
          P.gradients(cp.data(), cp.size(), cg.data(), *t.ws);
        }
        for (size_t i = 0; i < cp.size(); ++i) {
          const size_t c = numCrossings + L.extraBase + i;
          mesh.positions[c] = Vec3f(cp[i]);
          double l = glm::length(cg[i]);
          mesh.normals[c] = l > 1e-12 ? Vec3f(cg[i] / l) : Vec3f(0, 1, 0);
        }
        // Quads: the diagonal whose midpoint lies closer to the surface (shorter without an SDF).
        MidpointEval midpoints;
        if (program)
          midpoints = [&](const float* x, const float* y, const float* z, size_t n, float* d) {
            progFor(li).eval(x, y, z, n, d, *t.ws);
          };
        splitQuads(quads, xPos, midpoints, out);
      }
    });
    size_t total = 0;
    for (auto& t : tris) total += t.size();
    mesh.indices.reserve(total);
    for (auto& t : tris) mesh.indices.insert(mesh.indices.end(), t.begin(), t.end());
  } else {
    // ---- Dual contouring: a vertex per (sub)loop, a polygon per crossing.
    std::vector<uint32_t> slots(size_t(numCrossings) * 4, kNone);
    mesh.positions.resize(numLoops);
    mesh.normals.resize(numLoops);
    struct SplitEntry {
      uint32_t crossing;
      uint8_t pos;
      uint32_t idB, idC;
    };
    std::vector<std::vector<SplitEntry>> splitEntries(leaves.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size(), 4), [&](const tbb::blocked_range<size_t>& r) {
      Tls& t = local();
      float B[kB * kB * kB];
      std::vector<Vec3> vp, vn, vlo, vhi;  // the leaf's vertices: QEF point, normal, projection box
      for (size_t li = r.begin(); li < r.end(); ++li) {
        const LeafData& L = leaves[li];
        if (L.cells.empty()) continue;
        const Neighbourhood& N = nbrs[li];
        fillBlock(leaves, N, B);
        vp.clear(), vn.clear(), vlo.clear(), vhi.clear();
        float v[8];
        CellLoops scratch;
        SubLoop subs[12];
        for (uint16_t cell : L.cells) {
          int x, y, z;
          unpackCell(cell, x, y, z);
          cellCorners(B, x, y, z, v);
          const CellLoops& cl = cellLoops(v, scratch);
          const Coord o = L.origin.offsetBy(x, y, z);
          bool split[3] = {false, false, false};
          if (cl.ambiguous) splitFaces(cl, B, x, y, z, split);  // only ambiguous faces can be doubled
          int ns = buildSubLoops(cl, split, subs);
          uint32_t ids[12];
          cellCrossings(N, cl, x, y, z, ids);
          // loopOnFace[e][f]: the sub-loop holding the segment at crossing e on face f.
          int32_t loopOnFace[12][6];
          for (auto& row : loopOnFace)
            for (int32_t& q : row) q = -1;
          const Vec3 lo = Vec3(o.x(), o.y(), o.z()) * h, hi = lo + Vec3(h);
          const uint32_t firstId = L.loopBase + uint32_t(vp.size());
          for (int s = 0; s < ns; ++s) {
            const SubLoop& S = subs[s];
            Vec3 P[12], Nm[12];  // loop Hermite data
            Vec3 navg(0.0);
            int k = 0;
            for (int i = 0; i < S.n; ++i) {
              int e = S.edges[i];
              if (ids[e] != kNone) {
                P[k] = Vec3(xPos[ids[e]]);
                Nm[k] = Vec3(xNrm[ids[e]]);
                navg += Nm[k];
                ++k;
              }
              if (!S.chordAfter[i]) {  // real segment e -> next[e] on face segFace[e]
                int f = cl.segFace[e];
                loopOnFace[e][f] = s;
                loopOnFace[S.edges[(i + 1) % S.n]][f] = s;
              }
            }
            int rank = 0;
            Vec3 pos = k ? solveQefUnclamped(P, Nm, k, opt.qefTruncation, &rank) : 0.5 * (lo + hi);
            // A corner (rank 3) may poke up to half a voxel into a neighbouring cell that has
            // no surface of its own (the tip misses every edge of that cell): follow it there.
            auto acceptable = [&](const Vec3& q, int rk) {
              if (insideBox(q, lo, hi)) return true;
              if (rk < 3 || !insideBox(q, lo - Vec3(0.5 * h), hi + Vec3(0.5 * h))) return false;
              const int cx = int(std::floor(q.x / h)) - L.origin.x(), cy = int(std::floor(q.y / h)) - L.origin.y(),
                        cz = int(std::floor(q.z / h)) - L.origin.z();
              float nv[8];
              for (int cc = 0; cc < 8; ++cc) nv[cc] = valueAt(leaves, N, cx + (cc & 1), cy + ((cc >> 1) & 1), cz + ((cc >> 2) & 1));
              return !mixedCell(nv);
            };
            bool ok = acceptable(pos, rank);
            if (rank == 2 || !ok) {  // (rank 3 cannot be improved on)
              // A feature may cross the cell while its own edges see only part of it: solve
              // again with the Hermite data of the surrounding edges and keep that solution
              // when it has a higher rank and an acceptable position.
              std::vector<Vec3>& NP = t.nbrP;
              std::vector<Vec3>& NN = t.nbrN;
              NP.clear(), NN.clear();
              for (int dx = -1; dx <= 2; ++dx)
                for (int dy = -1; dy <= 2; ++dy)
                  for (int dz = -1; dz <= 2; ++dz)
                    for (int ax = 0; ax < 3; ++ax) {
                      uint32_t id = crossingAt(leaves, N, x + dx, y + dy, z + dz, ax);
                      if (id == kNone) continue;
                      NP.push_back(Vec3(xPos[id]));
                      NN.push_back(Vec3(xNrm[id]));
                    }
              int nrank = 0;
              Vec3 npos = solveQefUnclamped(NP.data(), NN.data(), int(NP.size()), opt.qefTruncation, &nrank);
              if (nrank > rank && acceptable(npos, nrank)) pos = npos, rank = nrank, ok = true;
            }
            if (!ok) pos = glm::clamp(pos, lo, hi);
            double l = glm::length(navg);
            vp.push_back(pos);
            vn.push_back(l > 1e-12 ? navg / l : Vec3(0, 1, 0));
            // The projection below stays in the cell, or in the box spanned by the cell and the
            // QEF point for the corners that were allowed to poke into an empty neighbour cell.
            vlo.push_back(glm::min(lo, pos));
            vhi.push_back(glm::max(hi, pos));
          }
          for (int e = 0; e < 12; ++e) {
            if (ids[e] == kNone) continue;
            int a = T.edgeAxis[e], b = (a + 1) % 3, c = (a + 2) % 3;
            int db = T.edgeOffset[e][b], dcc = T.edgeOffset[e][c];
            static const uint8_t posOf[2][2] = {{0, 3}, {1, 2}};  // [db][dc]
            uint8_t pos = posOf[db][dcc];
            int fb = 2 * b + db, fc = 2 * c + dcc;
            int32_t lb = loopOnFace[e][fb], lc = loopOnFace[e][fc];
            if (lb < 0 || lc < 0) continue;
            if (lb == lc) slots[size_t(ids[e]) * 4 + pos] = firstId + uint32_t(lb);
            else {
              slots[size_t(ids[e]) * 4 + pos] = kSplit;
              splitEntries[li].push_back({ids[e], pos, firstId + uint32_t(lb), firstId + uint32_t(lc)});
            }
          }
        }
        // Every vertex is pulled onto the surface along its average Hermite normal by two
        // Newton steps (a no-op for QEF points already on a crease or corner; it fixes smooth
        // but strongly curved cells whose tangent planes look like a feature).
        if (program) {
          t.active.resize(vp.size());
          for (size_t i = 0; i < vp.size(); ++i) t.active[i] = uint32_t(i);
          for (int it = 0; it < 2 && !t.active.empty(); ++it) {
            evalActive(li, t, vp);
            size_t keep = 0;
            for (size_t j = 0; j < t.active.size(); ++j) {
              const uint32_t i = t.active[j];
              if (std::abs(t.d[j]) < tolerance) continue;  // on the surface already
              vp[i] = glm::clamp(vp[i] - double(t.d[j]) * vn[i], vlo[i], vhi[i]);
              t.active[keep++] = i;
            }
            t.active.resize(keep);
          }
        }
        for (size_t i = 0; i < vp.size(); ++i) {
          mesh.positions[L.loopBase + i] = Vec3f(vp[i]);
          mesh.normals[L.loopBase + i] = Vec3f(vn[i]);
        }
      }
    });
    // The grid is not read again: free it if the caller gave it away.
    tls.clear();
    gridPtr.reset();
    levelSet = grid::LevelSet();
    endPhase("vertices");
    std::unordered_map<uint64_t, std::pair<uint32_t, uint32_t>> splitMap;  // (crossing, pos) -> (idB, idC)
    for (auto& v : splitEntries)
      for (const SplitEntry& s : v) splitMap[uint64_t(s.crossing) * 4 + s.pos] = {s.idB, s.idC};

    // Polygons around each crossing, leaf by leaf, written straight into the mesh grouped by
    // material (stable: leaf order, then crossing order), so sortByMaterial() has nothing to do.
    // Pass 1 counts each leaf's triangles per material; pass 2 writes them at their offsets.
    auto quadMaterial = [&](uint32_t g) { return crossingMaterials ? xMat[g] : kDefaultMaterial; };
    auto slotState = [&](uint32_t g, bool& missing, bool& anySplit) {
      const uint32_t* sl = &slots[size_t(g) * 4];
      missing = anySplit = false;
      for (int k = 0; k < 4; ++k) {
        missing = missing || sl[k] == kNone;
        anySplit = anySplit || sl[k] == kSplit;
      }
    };
    struct Run {
      int32_t material;
      uint32_t count;  // triangles
      size_t at;       // first triangle in the mesh
    };
    std::vector<std::vector<Run>> runs(leaves.size());
    std::vector<std::vector<std::pair<uint32_t, std::vector<uint32_t>>>> polys(leaves.size());  // k > 4: fans
    std::vector<uint64_t> unresolved(leaves.size(), 0);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size(), 4), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t li = r.begin(); li < r.end(); ++li) {
        const LeafData& L = leaves[li];
        auto add = [&](int32_t m, uint32_t n) {
          auto it = std::find_if(runs[li].begin(), runs[li].end(), [&](const Run& x) { return x.material == m; });
          if (it == runs[li].end()) runs[li].push_back({m, n, 0});
          else it->count += n;
        };
        for (uint32_t g = L.crossingBase; g < L.crossingBase + L.crossingCount; ++g) {
          bool missing, anySplit;
          slotState(g, missing, anySplit);
          if (missing) {
            unresolved[li]++;
            continue;
          }
          if (!anySplit) {
            add(quadMaterial(g), 2);
            continue;
          }
          const uint32_t* sl = &slots[size_t(g) * 4];
          std::vector<uint32_t> ring;
          for (int k = 0; k < 4; ++k) {
            if (sl[k] != kSplit) {
              ring.push_back(sl[k]);
              continue;
            }
            auto [idB, idC] = splitMap.at(uint64_t(g) * 4 + uint64_t(k));
            if (k % 2 == 0) ring.insert(ring.end(), {idC, idB});
            else ring.insert(ring.end(), {idB, idC});
          }
          if (xMinInside[g] == 0) std::reverse(ring.begin(), ring.end());
          add(quadMaterial(g), uint32_t(ring.size()));
          polys[li].emplace_back(g, std::move(ring));
        }
        std::sort(runs[li].begin(), runs[li].end(), [](const Run& a, const Run& b) { return a.material < b.material; });
      }
    });
    // Fan centres (polygons next to split loops; rare) are new vertices at the crossing.
    std::vector<uint32_t> fanBase(leaves.size(), 0);
    for (size_t li = 0; li < leaves.size(); ++li) {
      stats.unresolvedEdges += unresolved[li];
      fanBase[li] = uint32_t(mesh.positions.size());
      for (auto& pr : polys[li]) {
        mesh.positions.push_back(xPos[pr.first]);
        mesh.normals.push_back(xNrm[pr.first]);
      }
    }
    std::map<int32_t, size_t> cursor;  // material -> next triangle
    for (const auto& rl : runs)
      for (const Run& run : rl) cursor[run.material] += run.count;
    size_t total = 0;
    for (auto& [m, c] : cursor) {
      const size_t n = c;
      c = total;
      total += n;
    }
    for (auto& rl : runs)
      for (Run& run : rl) {
        run.at = cursor[run.material];
        cursor[run.material] += run.count;
      }
    mesh.indices.resize(3 * total);
    mesh.triangleMaterial.resize(total);
    tbb::enumerable_thread_specific<std::optional<eval::Workspace>> polyWs;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size(), 4), [&](const tbb::blocked_range<size_t>& r) {
      std::optional<eval::Workspace>& ws = polyWs.local();
      if (program && !ws) ws.emplace(program->workspace());
      std::vector<std::array<uint32_t, 4>> quads;
      std::vector<int32_t> quadMat;
      std::vector<uint32_t> tri;
      for (size_t li = r.begin(); li < r.end(); ++li) {
        const LeafData& L = leaves[li];
        if (runs[li].empty()) continue;
        quads.clear(), quadMat.clear();
        for (uint32_t g = L.crossingBase; g < L.crossingBase + L.crossingCount; ++g) {
          bool missing, anySplit;
          slotState(g, missing, anySplit);
          if (missing || anySplit) continue;
          const uint32_t* sl = &slots[size_t(g) * 4];
          if (xMinInside[g] != 0) quads.push_back({sl[0], sl[1], sl[2], sl[3]});  // normal along +axis
          else quads.push_back({sl[3], sl[2], sl[1], sl[0]});
          quadMat.push_back(quadMaterial(g));
        }
        MidpointEval midpoints;
        if (program)
          midpoints = [&](const float* x, const float* y, const float* z, size_t n, float* d) {
            progFor(li).eval(x, y, z, n, d, *ws);
          };
        tri.resize(6 * quads.size());
        splitQuads(quads, mesh.positions, midpoints, tri.data());
        std::vector<size_t> at;  // per run: next triangle
        for (const Run& run : runs[li]) at.push_back(run.at);
        auto emit = [&](int32_t m, const uint32_t* t3) {
          size_t k = 0;
          while (runs[li][k].material != m) ++k;
          std::copy(t3, t3 + 3, mesh.indices.begin() + std::ptrdiff_t(3 * at[k]));
          mesh.triangleMaterial[at[k]] = m;
          ++at[k];
        };
        // Quads and fans interleave in crossing order within a material, as the mesher met them.
        size_t qi = 0, pi = 0;
        for (uint32_t g = L.crossingBase; g < L.crossingBase + L.crossingCount; ++g) {
          if (pi < polys[li].size() && polys[li][pi].first == g) {
            const auto& ring = polys[li][pi].second;
            const uint32_t c = fanBase[li] + uint32_t(pi);
            for (size_t k = 0; k < ring.size(); ++k) {
              const uint32_t t3[3] = {c, ring[k], ring[(k + 1) % ring.size()]};
              emit(quadMaterial(g), t3);
            }
            ++pi;
            continue;
          }
          bool missing, anySplit;
          slotState(g, missing, anySplit);
          if (missing || anySplit) continue;
          emit(quadMat[qi], &tri[6 * qi]);
          emit(quadMat[qi], &tri[6 * qi + 3]);
          ++qi;
        }
      }
    });
  }

  endPhase("polygons");
  if (program) {
    if (!dc) attachMaterials(mesh, *program);
    stats.sdfEvaluations = program->evaluationCount() - evalStart;
  } else {
    mesh.triangleMaterial.assign(mesh.triangleCount(), kDefaultMaterial);
  }
  endPhase("materials");
  sortByMaterial(mesh);
  endPhase("sort");
  stats.seconds = clock.seconds();
  if (statsOut) *statsOut = stats;
  return mesh;
}

}  // namespace sdfkit::mesh
