// Marching cubes and dual contouring over a sparse OpenVDB level set; see contour.h.
#include "mesh/contour.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <array>
#include <atomic>
#include <bitset>
#include <functional>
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

/// Whether one loop of the cell contains both segments of face f (which has four crossings).
bool faceDoubled(const CellLoops& L, int f, int* loopOut) {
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
  if (loopOut) *loopOut = la;
  return la == lb && la >= 0;
}

struct LeafData {
  Coord origin;
  const LeafT* leaf = nullptr;
  std::array<uint8_t, 512> mask{};
  std::array<uint16_t, 512> prefix{};
  uint32_t crossingCount = 0;
  uint32_t crossingBase = 0;
  uint32_t loopCount = 0, loopBase = 0;    // dc vertices (after splits) / mc centre vertices
  uint32_t extraCount = 0, extraBase = 0;
  uint32_t cellCount = 0;
  uint64_t thinPossible = 0, thinDetected = 0, ambiguous = 0, splits = 0;
};

uint64_t leafKey(const Coord& c) {
  return (uint64_t(uint32_t(c.x() >> 3) & 0x1fffffu) << 42) | (uint64_t(uint32_t(c.y() >> 3) & 0x1fffffu) << 21) |
         uint64_t(uint32_t(c.z() >> 3) & 0x1fffffu);
}

int popcount8(unsigned v) { return int(std::bitset<8>(v).count()); }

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
using MidpointEval = std::function<void(const double*, const double*, const double*, size_t, double*)>;
void splitQuads(const std::vector<std::array<uint32_t, 4>>& quads, const std::vector<Vec3f>& pos,
                const MidpointEval& evalMidpoints, std::vector<uint32_t>& out) {
  const size_t nq = quads.size();
  std::vector<double> qx(2 * nq), qy(2 * nq), qz(2 * nq), qd(2 * nq);
  for (size_t q = 0; q < nq; ++q)
    for (size_t d = 0; d < 2; ++d) {
      Vec3 m = 0.5 * (Vec3(pos[quads[q][d]]) + Vec3(pos[quads[q][d + 2]]));
      qx[2 * q + d] = m.x, qy[2 * q + d] = m.y, qz[2 * q + d] = m.z;
    }
  if (evalMidpoints && nq) evalMidpoints(qx.data(), qy.data(), qz.data(), 2 * nq, qd.data());
  for (size_t q = 0; q < nq; ++q) {
    const auto& Q = quads[q];
    const bool useFirst = evalMidpoints ? std::abs(qd[2 * q]) <= std::abs(qd[2 * q + 1])
                                        : glm::length(Vec3(pos[Q[0]]) - Vec3(pos[Q[2]])) <=
                                              glm::length(Vec3(pos[Q[1]]) - Vec3(pos[Q[3]]));
    if (useFirst) out.insert(out.end(), {Q[0], Q[1], Q[2], Q[0], Q[2], Q[3]});
    else out.insert(out.end(), {Q[0], Q[1], Q[3], Q[1], Q[2], Q[3]});
  }
}

}  // namespace

Mesh contourLevelSet(const grid::LevelSet& levelSet, const eval::Program* program, ContourMethod method,
                     const ContourOptions& opt, ContourStats* statsOut) {
  Stopwatch clock;
  ContourStats stats;
  auto gridPtr = grid::vdbGrid(levelSet);
  if (!gridPtr) throw Error(ErrorKind::Internal, "contourLevelSet: empty level set");
  const GridT& grid = *gridPtr;
  const double h = grid.voxelSize()[0];
  const bool dc = method == ContourMethod::DualContouring;
  const uint64_t evalStart = program ? program->evaluationCount() : 0;
  const CubeTables& T = cube();

  // Leaves in the tree's (deterministic) order, and a map from leaf origin to index.
  std::vector<LeafData> leaves;
  for (auto it = grid.tree().cbeginLeaf(); it; ++it) {
    LeafData d;
    d.leaf = it.getLeaf();
    d.origin = d.leaf->origin();
    leaves.push_back(d);
  }
  // Large trees are pruned per leaf (through 128^3 and 32^3 blocks): every SDF query of the
  // mesher lies within two voxels of the leaf it is made for.
  std::unique_ptr<eval::LeafPrograms> leafPrograms;
  if (program && program->code().size() > 24) {
    std::vector<std::array<int, 3>> origins(leaves.size());
    for (size_t i = 0; i < leaves.size(); ++i) origins[i] = {leaves[i].origin.x(), leaves[i].origin.y(), leaves[i].origin.z()};
    leafPrograms = std::make_unique<eval::LeafPrograms>(*program, origins, h, 2);
  }
  auto progFor = [&](size_t li) -> const eval::Program& { return leafPrograms ? leafPrograms->forLeaf(li) : *program; };
  // Evaluates runs of points that share a leaf with that leaf's program.
  auto evalByLeaf = [&](const uint32_t* leafOf, const double* x, const double* y, const double* z, size_t n, double* d,
                        eval::Workspace& ws) {
    size_t s0 = 0;
    while (s0 < n) {
      size_t e = s0 + 1;
      while (e < n && leafOf[e] == leafOf[s0]) ++e;
      progFor(leafOf[s0]).eval(x + s0, y + s0, z + s0, e - s0, d + s0, ws);
      s0 = e;
    }
  };
  // The leaf whose range [base, next leaf's base) of per-leaf numbered items holds `item`.
  auto leafContaining = [&](uint32_t item, uint32_t LeafData::*base) {
    auto it = std::upper_bound(leaves.begin(), leaves.end(), item, [&](uint32_t v, const LeafData& L) { return v < L.*base; });
    return uint32_t(it - leaves.begin() - 1);
  };
  std::unordered_map<uint64_t, uint32_t> leafIndex;
  leafIndex.reserve(leaves.size() * 2);
  for (size_t i = 0; i < leaves.size(); ++i) leafIndex.emplace(leafKey(leaves[i].origin), uint32_t(i));

  struct Tls {
    explicit Tls(const GridT& g, const eval::Program* p) : acc(g.getConstAccessor()) {
      if (p) ws.emplace(p->workspace());
    }
    GridT::ConstAccessor acc;
    std::optional<eval::Workspace> ws;
    std::vector<Vec3> nbrP, nbrN;
    std::vector<std::pair<uint32_t, Coord>> smooth;  // dc vertices on smooth surface patches
  };
  tbb::enumerable_thread_specific<std::unique_ptr<Tls>> tls([&] { return std::make_unique<Tls>(grid, program); });
  auto local = [&]() -> Tls& { return *tls.local(); };

  // ---- 1. Edge crossings: one per sign-changing edge from a leaf voxel to its +x/+y/+z neighbour.
  tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size(), 4), [&](const tbb::blocked_range<size_t>& r) {
    Tls& t = local();
    std::vector<double> mx, my, mz, md;
    for (size_t li = r.begin(); li < r.end(); ++li) {
      LeafData& L = leaves[li];
      const LeafT& leaf = *L.leaf;
      uint32_t count = 0;
      mx.clear(), my.clear(), mz.clear();
      for (int off = 0; off < 512; ++off) {
        Coord lc = LeafT::offsetToLocalCoord(openvdb::Index(off));
        float v0 = leaf.getValue(openvdb::Index(off));
        uint8_t m = 0;
        for (int a = 0; a < 3; ++a) {
          float v1;
          if (lc[a] < 7) v1 = leaf.getValue(openvdb::Index(off + kStride[a]));
          else {
            Coord n = L.origin + lc;
            n[a] += 1;
            v1 = t.acc.getValue(n);
          }
          if ((v0 < 0.0f) != (v1 < 0.0f)) {
            m |= uint8_t(1u << a);
          } else if (std::abs(double(v0)) + std::abs(double(v1)) < h) {
            L.thinPossible++;
            Coord c = L.origin + lc;
            mx.push_back((c.x() + (a == 0 ? 0.5 : 0.0)) * h);
            my.push_back((c.y() + (a == 1 ? 0.5 : 0.0)) * h);
            mz.push_back((c.z() + (a == 2 ? 0.5 : 0.0)) * h);
            md.push_back(v0 < 0.0f ? -1.0 : 1.0);
          }
        }
        L.mask[size_t(off)] = m;
        L.prefix[size_t(off)] = uint16_t(count);
        count += uint32_t(popcount8(m));
      }
      L.crossingCount = count;
      if (program && !mx.empty()) {
        std::vector<double> d(mx.size());
        progFor(li).eval(mx.data(), my.data(), mz.data(), mx.size(), d.data(), *t.ws);
        for (size_t i = 0; i < d.size(); ++i)
          if ((d[i] < 0.0) != (md[i] < 0.0) && std::abs(d[i]) > 1e-3 * h) L.thinDetected++;
      }
      md.clear();
    }
  });
  uint32_t numCrossings = 0;
  for (LeafData& L : leaves) {
    L.crossingBase = numCrossings;
    numCrossings += L.crossingCount;
    stats.thinPossible += L.thinPossible;
    stats.thinDetected += L.thinDetected;
  }
  stats.crossings = numCrossings;

  auto crossingId = [&](const Coord& v, int axis) -> uint32_t {
    // One-entry cache per thread: consecutive lookups mostly hit the same leaf.
    thread_local const void* cacheOwner = nullptr;
    thread_local uint64_t cacheKey = ~0ull;
    thread_local uint32_t cacheLeaf = 0;
    const uint64_t key = leafKey(v);
    if (cacheOwner != &leaves || cacheKey != key) {
      auto it = leafIndex.find(key);
      if (it == leafIndex.end()) return kNone;
      cacheOwner = &leaves, cacheKey = key, cacheLeaf = it->second;
    }
    const LeafData& L = leaves[cacheLeaf];
    int off = int(LeafT::coordToOffset(v));
    uint8_t m = L.mask[size_t(off)];
    if (!(m & (1u << axis))) return kNone;
    return L.crossingBase + L.prefix[size_t(off)] + uint32_t(popcount8(m & ((1u << axis) - 1u)));
  };

  // ---- 2. Crossing positions (refined on the analytic SDF) and normals.
  std::vector<Vec3f> xPos(numCrossings), xNrm(numCrossings);
  std::vector<uint8_t> xAxis(numCrossings), xMinInside(numCrossings);
  std::vector<Coord> xVoxel(numCrossings);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size(), 4), [&](const tbb::blocked_range<size_t>& r) {
    Tls& t = local();
    std::vector<double> ta, fa, tb, fb, px, py, pz, fx;
    std::vector<Vec3> pts, grads;
    std::vector<int> side;
    for (size_t li = r.begin(); li < r.end(); ++li) {
      const LeafData& L = leaves[li];
      if (!L.crossingCount) continue;
      const LeafT& leaf = *L.leaf;
      const size_t n = L.crossingCount;
      ta.assign(n, 0.0), tb.assign(n, 1.0), fa.resize(n), fb.resize(n), side.assign(n, 0);
      px.resize(n), py.resize(n), pz.resize(n), fx.resize(n);
      std::vector<Vec3> p0(n), dir(n);
      uint32_t k = 0;
      for (int off = 0; off < 512; ++off) {
        uint8_t m = L.mask[size_t(off)];
        if (!m) continue;
        Coord c = L.origin + LeafT::offsetToLocalCoord(openvdb::Index(off));
        float v0 = leaf.getValue(openvdb::Index(off));
        for (int a = 0; a < 3; ++a) {
          if (!(m & (1u << a))) continue;
          Coord c1 = c;
          c1[a] += 1;
          float v1 = (c1[a] - L.origin[a]) < 8 ? leaf.getValue(openvdb::Index(off + kStride[a])) : t.acc.getValue(c1);
          uint32_t g = L.crossingBase + k;
          xAxis[g] = uint8_t(a);
          xMinInside[g] = v0 < 0.0f ? 1 : 0;
          xVoxel[g] = c;
          p0[k] = Vec3(c.x(), c.y(), c.z()) * h;
          dir[k] = Vec3(0.0);
          dir[k][a] = h;
          fa[k] = v0;
          fb[k] = v1;
          ++k;
        }
      }
      // Illinois regula falsi on the analytic SDF, bracketed by the voxel values.
      const int iters = program ? opt.refineIterations : 0;
      auto tOf = [&](size_t i) {
        double den = fb[i] - fa[i];
        double tt = den != 0.0 ? ta[i] - fa[i] * (tb[i] - ta[i]) / den : 0.5 * (ta[i] + tb[i]);
        return std::clamp(tt, ta[i], tb[i]);
      };
      // Crossings are kept strictly inside their edge, so that two crossings never share a
      // position (a value of exactly 0 at a voxel would otherwise put several there).
      auto tFinal = [&](size_t i) { return std::clamp(tOf(i), 1e-3, 1.0 - 1e-3); };
      for (int it = 0; it < iters; ++it) {
        for (size_t i = 0; i < n; ++i) {
          Vec3 q = p0[i] + dir[i] * tOf(i);
          px[i] = q.x, py[i] = q.y, pz[i] = q.z;
        }
        progFor(li).eval(px.data(), py.data(), pz.data(), n, fx.data(), *t.ws);
        double worst = 0;
        for (size_t i = 0; i < n; ++i) worst = std::max(worst, std::abs(fx[i]));
        for (size_t i = 0; i < n; ++i) {
          double tt = tOf(i);
          if ((fx[i] < 0.0) == (fa[i] < 0.0)) {
            ta[i] = tt, fa[i] = fx[i];
            if (side[i] == -1) fb[i] *= 0.5;
            side[i] = -1;
          } else {
            tb[i] = tt, fb[i] = fx[i];
            if (side[i] == 1) fa[i] *= 0.5;
            side[i] = 1;
          }
        }
        if (worst < 1e-7 * h) {  // converged: the last evaluated points are the crossings
          for (size_t i = 0; i < n; ++i) ta[i] = tb[i] = (std::abs(fa[i]) <= std::abs(fb[i]) ? ta[i] : tb[i]);
          break;
        }
      }
      pts.resize(n);
      for (size_t i = 0; i < n; ++i) pts[i] = p0[i] + dir[i] * tFinal(i);
      grads.resize(n);
      if (program) {
        std::vector<double> dd(n);
        progFor(li).analyticGradients(pts.data(), n, dd.data(), grads.data(), *t.ws);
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

  // ---- 3. Cells: loops per cell. Two passes: count (for global numbering), then emit.
  auto cellValues = [&](const LeafData& L, int off, Tls& t, float v[8]) {
    Coord lc = LeafT::offsetToLocalCoord(openvdb::Index(off));
    if (lc.x() < 7 && lc.y() < 7 && lc.z() < 7) {
      for (int c = 0; c < 8; ++c)
        v[c] = L.leaf->getValue(openvdb::Index(off + (c & 1) * 64 + ((c >> 1) & 1) * 8 + ((c >> 2) & 1)));
    } else {
      Coord o = L.origin + lc;
      for (int c = 0; c < 8; ++c) v[c] = t.acc.getValue(o.offsetBy(c & 1, (c >> 1) & 1, (c >> 2) & 1));
    }
  };
  auto mixed = [](const float v[8]) {
    bool in0 = v[0] < 0.0f;
    for (int c = 1; c < 8; ++c)
      if ((v[c] < 0.0f) != in0) return true;
    return false;
  };
  // dc: which + faces of the cell need a split (this cell and its upper neighbour both join
  // the face's two segments into one loop).
  auto splitFaces = [&](const CellLoops& L, const Coord& o, Tls& t, bool split[3]) {
    for (int a = 0; a < 3; ++a) {
      split[a] = false;
      if (!dc || !faceDoubled(L, 2 * a + 1, nullptr)) continue;
      float nv[8];
      Coord no = o;
      no[a] += 1;
      for (int c = 0; c < 8; ++c) nv[c] = t.acc.getValue(no.offsetBy(c & 1, (c >> 1) & 1, (c >> 2) & 1));
      CellLoops NL;
      computeLoops(nv, NL);
      split[a] = faceDoubled(NL, 2 * a, nullptr);
    }
  };

  tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size(), 4), [&](const tbb::blocked_range<size_t>& r) {
    Tls& t = local();
    for (size_t li = r.begin(); li < r.end(); ++li) {
      LeafData& L = leaves[li];
      float v[8];
      CellLoops cl;
      SubLoop subs[12];
      for (int off = 0; off < 512; ++off) {
        cellValues(L, off, t, v);
        if (!mixed(v)) continue;
        computeLoops(v, cl);
        L.cellCount++;
        L.ambiguous += uint64_t(cl.ambiguous);
        if (dc) {
          bool split[3];
          splitFaces(cl, L.origin + LeafT::offsetToLocalCoord(openvdb::Index(off)), t, split);
          int ns = buildSubLoops(cl, split, subs);
          L.splits += uint64_t(ns - cl.count);
          L.loopCount += uint32_t(ns);
        } else {
          L.loopCount += uint32_t(cl.count);
          for (int i = 0; i < cl.count; ++i) L.extraCount += cl.len(i) >= 5 ? 1u : 0u;
        }
      }
    }
  });
  uint32_t numLoops = 0, numExtra = 0;
  for (LeafData& L : leaves) {
    L.loopBase = numLoops;
    numLoops += L.loopCount;
    L.extraBase = numExtra;
    numExtra += L.extraCount;
    stats.cells += L.cellCount;
    stats.ambiguousFaces += L.ambiguous;
    stats.splitLoops += L.splits;
  }
  stats.loops = numLoops - stats.splitLoops;

  Mesh mesh;
  mesh.materials = opt.materials.empty() ? std::vector<Material>{Material{"default"}} : opt.materials;

  if (!dc) {
    // ---- Marching cubes: the loops themselves, triangulated.
    mesh.positions = xPos;
    mesh.normals = xNrm;
    mesh.positions.resize(numCrossings + numExtra);
    mesh.normals.resize(numCrossings + numExtra);
    std::vector<std::vector<uint32_t>> tris(leaves.size());
    std::vector<Coord> extraCell(numExtra);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size(), 4), [&](const tbb::blocked_range<size_t>& r) {
      Tls& t = local();
      std::vector<std::array<uint32_t, 4>> quads;
      for (size_t li = r.begin(); li < r.end(); ++li) {
        const LeafData& L = leaves[li];
        auto& out = tris[li];
        quads.clear();
        uint32_t extra = 0;
        float v[8];
        CellLoops cl;
        for (int off = 0; off < 512; ++off) {
          cellValues(L, off, t, v);
          if (!mixed(v)) continue;
          computeLoops(v, cl);
          Coord o = L.origin + LeafT::offsetToLocalCoord(openvdb::Index(off));
          for (int i = 0; i < cl.count; ++i) {
            uint32_t ids[12];
            int n = cl.len(i);
            bool ok = true;
            for (int k = 0; k < n; ++k) {
              int e = cl.edges[cl.start[i] + k];
              ids[k] = crossingId(o.offsetBy(T.edgeOffset[e][0], T.edgeOffset[e][1], T.edgeOffset[e][2]), T.edgeAxis[e]);
              ok = ok && ids[k] != kNone;
            }
            if (!ok) continue;
            if (n == 3) {
              out.insert(out.end(), {ids[0], ids[1], ids[2]});
            } else if (n == 4) {
              quads.push_back({ids[0], ids[1], ids[2], ids[3]});
            } else {
              uint32_t c = numCrossings + L.extraBase + extra++;
              Vec3 centre(0.0);
              for (int k = 0; k < n; ++k) centre += Vec3(xPos[ids[k]]);
              mesh.positions[c] = Vec3f(centre / double(n));
              extraCell[c - numCrossings] = o;
              for (int k = 0; k < n; ++k) out.insert(out.end(), {c, ids[k], ids[(k + 1) % n]});
            }
          }
        }
        // Quads: the diagonal whose midpoint lies closer to the surface (shorter without an SDF).
        MidpointEval midpoints;
        if (program)
          midpoints = [&](const double* x, const double* y, const double* z, size_t n, double* d) {
            progFor(li).eval(x, y, z, n, d, *t.ws);
          };
        splitQuads(quads, xPos, midpoints, out);
      }
    });
    // Centre vertices of long loops: Newton steps onto the surface, kept inside their cell.
    if (numExtra) {
      tbb::parallel_for(tbb::blocked_range<size_t>(0, numExtra, 256), [&](const tbb::blocked_range<size_t>& r) {
        Tls& t = local();
        std::vector<Vec3> p(r.size()), g(r.size());
        std::vector<double> x(r.size()), y(r.size()), z(r.size()), d(r.size());
        for (size_t i = r.begin(); i < r.end(); ++i) p[i - r.begin()] = Vec3(mesh.positions[numCrossings + i]);
        std::vector<uint32_t> leafOf(r.size());
        for (size_t i = r.begin(); i < r.end(); ++i)
          leafOf[i - r.begin()] = leafContaining(uint32_t(i), &LeafData::extraBase);
        if (program) {
          for (int it = 0; it < 2; ++it) {
            for (size_t i = 0; i < p.size(); ++i) x[i] = p[i].x, y[i] = p[i].y, z[i] = p[i].z;
            evalByLeaf(leafOf.data(), x.data(), y.data(), z.data(), p.size(), d.data(), *t.ws);
            program->gradients(p.data(), p.size(), g.data(), *t.ws);
            for (size_t i = 0; i < p.size(); ++i) {
              double g2 = glm::dot(g[i], g[i]);
              if (g2 > 1e-12) p[i] -= d[i] * g[i] / g2;
              Coord o = extraCell[r.begin() + i];
              p[i] = glm::clamp(p[i], Vec3(o.x(), o.y(), o.z()) * h, Vec3(o.x() + 1, o.y() + 1, o.z() + 1) * h);
            }
          }
          program->gradients(p.data(), p.size(), g.data(), *t.ws);
        }
        for (size_t i = 0; i < p.size(); ++i) {
          mesh.positions[numCrossings + r.begin() + i] = Vec3f(p[i]);
          double l = program ? glm::length(g[i]) : 0.0;
          mesh.normals[numCrossings + r.begin() + i] = l > 1e-12 ? Vec3f(g[i] / l) : Vec3f(0, 1, 0);
        }
      });
    }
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
      for (size_t li = r.begin(); li < r.end(); ++li) {
        const LeafData& L = leaves[li];
        uint32_t next = L.loopBase;
        float v[8];
        CellLoops cl;
        SubLoop subs[12];
        for (int off = 0; off < 512; ++off) {
          cellValues(L, off, t, v);
          if (!mixed(v)) continue;
          computeLoops(v, cl);
          Coord o = L.origin + LeafT::offsetToLocalCoord(openvdb::Index(off));
          bool split[3];
          splitFaces(cl, o, t, split);
          int ns = buildSubLoops(cl, split, subs);
          uint32_t ids[12];
          for (int e = 0; e < 12; ++e)
            ids[e] = cl.next[e] >= 0 ? crossingId(o.offsetBy(T.edgeOffset[e][0], T.edgeOffset[e][1], T.edgeOffset[e][2]), T.edgeAxis[e]) : kNone;
          // loopOnFace[e][f]: the sub-loop holding the segment at crossing e on face f.
          int32_t loopOnFace[12][6];
          for (auto& row : loopOnFace)
            for (int32_t& x : row) x = -1;
          const Vec3 lo = Vec3(o.x(), o.y(), o.z()) * h, hi = lo + Vec3(h);
          for (int s = 0; s < ns; ++s) {
            const SubLoop& S = subs[s];
            uint32_t vid = next++;
            Vec3 P[12], N[12];  // loop Hermite data
            Vec3 navg(0.0);
            int k = 0;
            for (int i = 0; i < S.n; ++i) {
              int e = S.edges[i];
              if (ids[e] != kNone) {
                P[k] = Vec3(xPos[ids[e]]);
                N[k] = Vec3(xNrm[ids[e]]);
                navg += N[k];
                ++k;
              }
              if (!S.chordAfter[i]) {  // real segment e -> next[e] on face segFace[e]
                int f = cl.segFace[e];
                loopOnFace[e][f] = s;
                loopOnFace[S.edges[(i + 1) % S.n]][f] = s;
              }
            }
            int rank = 0;
            Vec3 pos = k ? solveQefUnclamped(P, N, k, opt.qefTruncation, &rank) : 0.5 * (lo + hi);
            // A corner (rank 3) may poke up to half a voxel into a neighbouring cell that has
            // no surface of its own (the tip misses every edge of that cell): follow it there.
            auto acceptable = [&](const Vec3& q, int r) {
              if (insideBox(q, lo, hi)) return true;
              if (r < 3 || !insideBox(q, lo - Vec3(0.5 * h), hi + Vec3(0.5 * h))) return false;
              Coord lc(int(std::floor(q.x / h)), int(std::floor(q.y / h)), int(std::floor(q.z / h)));
              float nv[8];
              for (int cc = 0; cc < 8; ++cc) nv[cc] = t.acc.getValue(lc.offsetBy(cc & 1, (cc >> 1) & 1, (cc >> 2) & 1));
              return !mixed(nv);
            };
            bool ok = acceptable(pos, rank);
            if (rank >= 2 || !ok) {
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
                      uint32_t id = crossingId(o.offsetBy(dx, dy, dz), ax);
                      if (id == kNone) continue;
                      NP.push_back(Vec3(xPos[id]));
                      NN.push_back(Vec3(xNrm[id]));
                    }
              int nrank = 0;
              Vec3 npos = solveQefUnclamped(NP.data(), NN.data(), int(NP.size()), opt.qefTruncation, &nrank);
              if (nrank > rank && acceptable(npos, nrank)) pos = npos, rank = nrank, ok = true;
            }
            if (!ok) pos = glm::clamp(pos, lo, hi);
            // Every vertex is pulled onto the surface along its average normal (a no-op for QEF
            // points already on a crease or corner; it fixes smooth but strongly curved cells
            // whose tangent planes look like a feature).
            t.smooth.push_back({vid, o});
            mesh.positions[vid] = Vec3f(pos);
            double l = glm::length(navg);
            mesh.normals[vid] = l > 1e-12 ? Vec3f(navg / l) : Vec3f(0, 1, 0);
          }
          const uint32_t firstId = next - uint32_t(ns);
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
      }
    });
    // Vertices of smooth patches (QEF rank 1) are pulled onto the surface by Newton steps
    // along the gradient, staying in their cell; feature vertices keep their QEF position.
    if (program) {
      std::vector<std::pair<uint32_t, Coord>> smooth;
      for (auto& t : tls) {
        smooth.insert(smooth.end(), t->smooth.begin(), t->smooth.end());
        t->smooth.clear();
      }
      std::sort(smooth.begin(), smooth.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
      tbb::parallel_for(tbb::blocked_range<size_t>(0, smooth.size(), 512), [&](const tbb::blocked_range<size_t>& r) {
        Tls& t = local();
        const size_t n = r.size();
        std::vector<Vec3> p(n), g(n);
        std::vector<double> x(n), y(n), z(n), d(n);
        for (size_t i = 0; i < n; ++i) {
          p[i] = Vec3(mesh.positions[smooth[r.begin() + i].first]);
          g[i] = Vec3(mesh.normals[smooth[r.begin() + i].first]);  // unit average Hermite normal
        }
        const std::vector<Vec3> p0 = p;
        std::vector<uint32_t> leafOf(n);
        for (size_t i = 0; i < n; ++i)
          leafOf[i] = leafContaining(smooth[r.begin() + i].first, &LeafData::loopBase);
        for (int it = 0; it < 2; ++it) {
          for (size_t i = 0; i < n; ++i) x[i] = p[i].x, y[i] = p[i].y, z[i] = p[i].z;
          evalByLeaf(leafOf.data(), x.data(), y.data(), z.data(), n, d.data(), *t.ws);
          for (size_t i = 0; i < n; ++i) {
            // Stay in the cell, or in the box spanned by the cell and the QEF point for the
            // corners that were allowed to poke into an empty neighbour cell.
            const Coord& o = smooth[r.begin() + i].second;
            const Vec3 lo = glm::min(Vec3(o.x(), o.y(), o.z()) * h, p0[i]);
            const Vec3 hi = glm::max(Vec3(o.x() + 1, o.y() + 1, o.z() + 1) * h, p0[i]);
            p[i] = glm::clamp(p[i] - d[i] * g[i], lo, hi);
          }
        }
        for (size_t i = 0; i < n; ++i) mesh.positions[smooth[r.begin() + i].first] = Vec3f(p[i]);
      });
    }
    std::unordered_map<uint64_t, std::pair<uint32_t, uint32_t>> splitMap;  // (crossing, pos) -> (idB, idC)
    for (auto& v : splitEntries)
      for (const SplitEntry& s : v) splitMap[uint64_t(s.crossing) * 4 + s.pos] = {s.idB, s.idC};

    // Polygons around each crossing; quads split along the better diagonal.
    const size_t block = 4096;
    const size_t nBlocks = (size_t(numCrossings) + block - 1) / block;
    std::vector<std::vector<uint32_t>> tris(nBlocks);
    std::vector<std::vector<std::pair<uint32_t, std::vector<uint32_t>>>> polys(nBlocks);  // k > 4, fanned later
    std::vector<uint64_t> unresolved(nBlocks, 0);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nBlocks, 1), [&](const tbb::blocked_range<size_t>& r) {
      Tls& t = local();
      std::vector<std::array<uint32_t, 4>> quads;
      std::vector<uint32_t> quadCrossing, quadLeaf;
      for (size_t bi = r.begin(); bi < r.end(); ++bi) {
        quads.clear();
        quadCrossing.clear();
        const uint32_t g0 = uint32_t(bi * block), g1 = uint32_t(std::min<size_t>(numCrossings, (bi + 1) * block));
        for (uint32_t g = g0; g < g1; ++g) {
          const uint32_t* s = &slots[size_t(g) * 4];
          bool missing = false, anySplit = false;
          for (int k = 0; k < 4; ++k) {
            missing = missing || s[k] == kNone;
            anySplit = anySplit || s[k] == kSplit;
          }
          if (missing) {
            unresolved[bi]++;
            continue;
          }
          const bool ccw = xMinInside[g] != 0;  // surface normal along +axis
          if (!anySplit) {
            if (ccw) quads.push_back({s[0], s[1], s[2], s[3]});
            else quads.push_back({s[3], s[2], s[1], s[0]});
            quadCrossing.push_back(g);
            continue;
          }
          std::vector<uint32_t> ring;
          for (int k = 0; k < 4; ++k) {
            if (s[k] != kSplit) {
              ring.push_back(s[k]);
              continue;
            }
            auto [idB, idC] = splitMap.at(uint64_t(g) * 4 + uint64_t(k));
            if (k % 2 == 0) ring.insert(ring.end(), {idC, idB});
            else ring.insert(ring.end(), {idB, idC});
          }
          if (!ccw) std::reverse(ring.begin(), ring.end());
          polys[bi].emplace_back(g, std::move(ring));
        }
        MidpointEval midpoints;
        if (program)
          midpoints = [&](const double* x, const double* y, const double* z, size_t n, double* d) {
            quadLeaf.resize(n);
            for (size_t q = 0; q < n / 2; ++q) quadLeaf[2 * q] = quadLeaf[2 * q + 1] = leafContaining(quadCrossing[q], &LeafData::crossingBase);
            evalByLeaf(quadLeaf.data(), x, y, z, n, d, *t.ws);
          };
        splitQuads(quads, mesh.positions, midpoints, tris[bi]);
      }
    });
    size_t total = 0;
    for (auto& t : tris) total += t.size();
    mesh.indices.reserve(total);
    for (size_t bi = 0; bi < nBlocks; ++bi) {
      mesh.indices.insert(mesh.indices.end(), tris[bi].begin(), tris[bi].end());
      stats.unresolvedEdges += unresolved[bi];
      // Polygons with more than four corners (next to split loops): fan around the crossing.
      for (auto& [g, ring] : polys[bi]) {
        uint32_t c = uint32_t(mesh.positions.size());
        mesh.positions.push_back(xPos[g]);
        mesh.normals.push_back(xNrm[g]);
        for (size_t k = 0; k < ring.size(); ++k) mesh.indices.insert(mesh.indices.end(), {c, ring[k], ring[(k + 1) % ring.size()]});
      }
    }
  }

  if (program) {
    attachMaterials(mesh, *program);
    stats.sdfEvaluations = program->evaluationCount() - evalStart;
  } else {
    mesh.triangleMaterial.assign(mesh.triangleCount(), kDefaultMaterial);
  }
  sortByMaterial(mesh);
  stats.seconds = clock.seconds();
  if (statsOut) *statsOut = stats;
  return mesh;
}

}  // namespace sdfkit::mesh
