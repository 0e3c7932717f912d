#include "pipeline/thin_features.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "eval/program.h"

namespace sdfkit::detail {

namespace {

/// Every leaf of the tree as the chain from the root to it: combinators (several children) are
/// left out, single-child nodes (transforms, modifiers, extrude, revolve) kept around it.
void collectChains(const sdf::Node& node, std::vector<const sdf::Node*>& path,
                   std::vector<std::vector<const sdf::Node*>>& out, size_t limit) {
  if (out.size() > limit) return;
  path.push_back(&node);
  if (node.children.empty()) out.push_back(path);
  for (const sdf::Node& c : node.children) collectChains(c, path, out, limit);
  path.pop_back();
}

sdf::Node chainTree(const std::vector<const sdf::Node*>& chain) {
  // Built from the leaf up: each kept ancestor gets the chain below it as its only child.
  sdf::Node tree = *chain.back();
  for (size_t i = chain.size() - 1; i-- > 0;) {
    const sdf::Node& a = *chain[i];
    if (a.children.size() != 1) continue;  // a combinator: the leaf's own distance does not pass it
    sdf::Node up(a.params, {std::move(tree)});
    up.material = a.material;
    up.jsonPath = a.jsonPath;
    tree = std::move(up);
  }
  return tree;
}

std::string fmt(double v) { return warningNumber(v); }

}  // namespace

std::string warningNumber(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

std::vector<std::string> nodesNearThinFeatures(const sdf::Scene& scene, const std::vector<Vec3f>& samples) {
  constexpr size_t kMaxLeaves = 256;
  if (samples.empty()) return {};
  std::vector<std::vector<const sdf::Node*>> chains;
  std::vector<const sdf::Node*> path;
  collectChains(scene.root, path, chains, kMaxLeaves);
  if (chains.empty() || chains.size() > kMaxLeaves) return {};
  std::vector<double> x(samples.size()), y(samples.size()), z(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) x[i] = samples[i].x, y[i] = samples[i].y, z[i] = samples[i].z;
  std::vector<double> best(samples.size(), std::numeric_limits<double>::infinity());
  std::vector<int> nearest(samples.size(), -1);
  std::vector<double> d(samples.size());
  for (size_t c = 0; c < chains.size(); ++c) {
    sdf::Scene sub;
    sub.root = chainTree(chains[c]);
    sub.materials = scene.materials;
    try {
      const eval::Program p = eval::compile(sub);
      eval::Workspace ws = p.workspace();
      p.eval(x.data(), y.data(), z.data(), samples.size(), d.data(), ws);
    } catch (...) {
      continue;  // a leaf that does not compile alone (should not happen): not named
    }
    for (size_t i = 0; i < samples.size(); ++i)
      if (std::abs(d[i]) < best[i]) best[i] = std::abs(d[i]), nearest[i] = int(c);
  }
  std::map<int, size_t> count;
  for (int n : nearest)
    if (n >= 0) count[n]++;
  std::vector<std::pair<size_t, int>> ranked;
  for (const auto& [n, k] : count) ranked.emplace_back(k, n);
  std::sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second < b.second;
  });
  std::vector<std::string> out;
  for (size_t i = 0; i < ranked.size() && i < 3; ++i) {
    const sdf::Node& leaf = *chains[size_t(ranked[i].second)].back();
    out.push_back((leaf.jsonPath.empty() ? std::string("?") : leaf.jsonPath) + " (" + sdf::typeName(leaf.type()) + ")");
  }
  return out;
}

std::string thinFeatureWarning(const mesh::ContourStats& cs, double h, const sdf::Scene* scene) {
  std::string w = std::to_string(cs.thinDetected) +
                  " cell edges have a sign change between their samples that the grid missed (features thinner "
                  "than a voxel, " + fmt(h) + ")";
  if (scene) {
    const std::vector<std::string> nodes = nodesNearThinFeatures(*scene, cs.thinSamples);
    if (!nodes.empty()) {
      w += ", next to ";
      for (size_t i = 0; i < nodes.size(); ++i) w += (i ? (i + 1 == nodes.size() ? " and " : ", ") : "") + nodes[i];
    }
  }
  if (cs.thinBoxWS) {
    const Aabb& b = *cs.thinBoxWS;
    w += ", within [" + fmt(b.min.x) + ", " + fmt(b.min.y) + ", " + fmt(b.min.z) + "] .. [" + fmt(b.max.x) + ", " +
         fmt(b.max.y) + ", " + fmt(b.max.z) + "]";
  }
  w += "; to capture them mesh with voxel_size " + fmt(h / 2) +
       " (half the current one) or smaller; where two shapes only touch, the gap is real and a finer voxel only narrows it";
  return w;
}

}  // namespace sdfkit::detail
