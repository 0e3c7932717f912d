#include "mesh/mesh.h"

#include <algorithm>
#include <numeric>
#include <unordered_map>

namespace sdfkit::mesh {

void sortByMaterial(Mesh& mesh) {
  const size_t nt = mesh.triangleCount();
  if (mesh.triangleMaterial.size() != nt) {
    mesh.triangleMaterial.assign(nt, kDefaultMaterial);
    return;
  }
  // Stable counting sort: O(n), keeps the mesher's triangle order within a material.
  int32_t maxMat = 0;
  bool sorted = true;
  for (size_t t = 0; t < nt; ++t) {
    maxMat = std::max(maxMat, mesh.triangleMaterial[t]);
    if (t && mesh.triangleMaterial[t] < mesh.triangleMaterial[t - 1]) sorted = false;
  }
  if (sorted) return;
  std::vector<size_t> start(size_t(maxMat) + 2, 0);
  for (int32_t m : mesh.triangleMaterial) start[size_t(m) + 1]++;
  for (size_t i = 1; i < start.size(); ++i) start[i] += start[i - 1];
  std::vector<uint32_t> idx(mesh.indices.size());
  std::vector<int32_t> mat(nt);
  for (size_t t = 0; t < nt; ++t) {
    size_t at = start[size_t(mesh.triangleMaterial[t])]++;
    idx[at * 3] = mesh.indices[t * 3];
    idx[at * 3 + 1] = mesh.indices[t * 3 + 1];
    idx[at * 3 + 2] = mesh.indices[t * 3 + 2];
    mat[at] = mesh.triangleMaterial[t];
  }
  mesh.indices.swap(idx);
  mesh.triangleMaterial.swap(mat);
}

std::vector<MaterialRun> materialRuns(const Mesh& mesh) {
  std::vector<MaterialRun> runs;
  const size_t nt = mesh.triangleCount();
  for (size_t t = 0; t < nt; ++t) {
    int32_t m = mesh.triangleMaterial.size() == nt ? mesh.triangleMaterial[t] : kDefaultMaterial;
    if (runs.empty() || runs.back().material != m) runs.push_back({m, t, 0});
    runs.back().triangleCount++;
  }
  return runs;
}

std::string noTrianglesMessage(const Mesh& mesh) {
  if (mesh.positions.empty()) return "the mesh has no triangles";
  return "the mesh has no triangles (" + std::to_string(mesh.positions.size()) +
         " vertices and no faces: a point cloud?)";
}

Aabb boundsOf(const Mesh& mesh) {
  Aabb box;
  for (const Vec3f& p : mesh.positions) box.extend(Vec3(p));
  return box;
}

namespace {
struct UnionFind {
  std::vector<uint32_t> parent;
  explicit UnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  uint32_t find(uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(uint32_t a, uint32_t b) { parent[find(a)] = find(b); }
};
}  // namespace

Topology analyzeTopology(const Mesh& mesh) {
  Topology topo;
  const size_t nt = mesh.triangleCount();
  const size_t nv = mesh.positions.size();
  // Undirected edge -> (count, sum of directions), keyed by (min << 32 | max).
  struct EdgeInfo {
    uint32_t count = 0;
    int32_t forward = 0;  // +1 for min->max traversal, -1 for max->min
    uint32_t firstTri = 0;
  };
  std::unordered_map<uint64_t, EdgeInfo> edges;
  edges.reserve(nt * 2);
  UnionFind uf(nt);
  std::vector<uint8_t> used(nv, 0);
  for (size_t t = 0; t < nt; ++t) {
    const uint32_t* v = &mesh.indices[t * 3];
    Vec3 p0(mesh.positions[v[0]]), p1(mesh.positions[v[1]]), p2(mesh.positions[v[2]]);
    Vec3 c = glm::cross(p1 - p0, p2 - p0);
    double a2 = glm::length(c);
    if (v[0] == v[1] || v[1] == v[2] || v[0] == v[2] || a2 == 0.0) topo.degenerateTriangles++;
    topo.area += 0.5 * a2;
    topo.signedVolume += glm::dot(p0, glm::cross(p1, p2)) / 6.0;
    for (int k = 0; k < 3; ++k) {
      used[v[k]] = 1;
      uint32_t a = v[k], b = v[(k + 1) % 3];
      uint64_t key = (uint64_t(std::min(a, b)) << 32) | std::max(a, b);
      EdgeInfo& e = edges[key];
      if (e.count == 0) e.firstTri = uint32_t(t);
      else uf.unite(uint32_t(t), e.firstTri);
      e.count++;
      e.forward += a < b ? 1 : -1;
    }
  }
  // Vertex fans: count, per vertex, how many incident edges are boundary/manifold, and
  // compare the number of incident triangles with the fan structure via a local walk.
  std::vector<uint32_t> vertexTriCount(nv, 0), vertexBoundary(nv, 0);
  for (size_t t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k) vertexTriCount[mesh.indices[t * 3 + k]]++;
  for (const auto& [key, e] : edges) {
    if (e.count == 1) {
      topo.boundaryEdges++;
      vertexBoundary[key >> 32]++;
      vertexBoundary[key & 0xffffffffu]++;
    } else if (e.count > 2) {
      topo.nonManifoldEdges++;
    } else if (e.forward != 0) {
      topo.misorientedEdges++;
    }
  }
  // A vertex is a manifold disk when its incident triangles form one connected fan
  // through shared edges around it. Count fans with a small union-find per vertex.
  {
    std::vector<uint32_t> start(nv + 1, 0);
    for (size_t v = 0; v < nv; ++v) start[v + 1] = start[v] + vertexTriCount[v];
    std::vector<uint32_t> fill(start.begin(), start.end() - 1), tris(start[nv]);
    for (size_t t = 0; t < nt; ++t)
      for (int k = 0; k < 3; ++k) {
        uint32_t v = mesh.indices[t * 3 + k];
        tris[fill[v]++] = uint32_t(t);
      }
    std::vector<uint32_t> local;
    for (size_t v = 0; v < nv; ++v) {
      uint32_t n = vertexTriCount[v];
      if (n <= 1) continue;
      // Union triangles of the fan that share an edge incident to v.
      local.assign(n, 0);
      std::iota(local.begin(), local.end(), 0u);
      auto find = [&](uint32_t x) {
        while (local[x] != x) x = local[x] = local[local[x]];
        return x;
      };
      std::unordered_map<uint32_t, uint32_t> otherToTri;  // other endpoint -> local index
      for (uint32_t i = 0; i < n; ++i) {
        const uint32_t* tv = &mesh.indices[size_t(tris[start[v] + i]) * 3];
        for (int k = 0; k < 3; ++k) {
          uint32_t o = tv[k];
          if (o == v) continue;
          auto it = otherToTri.find(o);
          if (it == otherToTri.end()) otherToTri.emplace(o, i);
          else local[find(i)] = find(it->second);
        }
      }
      uint32_t fans = 0;
      for (uint32_t i = 0; i < n; ++i) fans += find(i) == i ? 1 : 0;
      if (fans > 1 || vertexBoundary[v] > 2) topo.nonManifoldVertices++;
    }
  }
  size_t usedCount = 0;
  for (uint8_t u : used) usedCount += u;
  topo.euler = static_cast<long long>(usedCount) - static_cast<long long>(edges.size()) + static_cast<long long>(nt);
  for (size_t t = 0; t < nt; ++t) topo.components += uf.find(uint32_t(t)) == t ? 1 : 0;
  return topo;
}

}  // namespace sdfkit::mesh
