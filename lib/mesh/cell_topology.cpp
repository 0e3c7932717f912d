// Per-cell surface loops and dc's sub-loops; see cell_topology.h.
#include "mesh/cell_topology.h"

namespace sdfkit::mesh::detail {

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

// A split face's two segments lie in one loop; the chord between their start edges cuts it in
// two, so the dual vertex of each half meets the upper neighbour's loop across one segment only.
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

}  // namespace sdfkit::mesh::detail
