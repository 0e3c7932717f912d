// Collision queries per second on one core (tbb limited to one thread): ray casts, closest
// points and sphere sweeps over csg.json and showcase.json, shape casts of a sphere.
// Run from the repository root: build/tests/bench/sdfkit_query_bench (docs/benchmarks.md).
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <random>

#include "eval/program.h"
#include "query/query.h"
#include "sdf/scene.h"

using namespace sdfkit;

namespace {

eval::Program scene(const char* name) {
  return eval::compile(sdf::loadSceneFile(std::string(SDFKIT_SOURCE_DIR) + "/data/scenes/" + name));
}

/// Rays from a sphere of radius 4 around the origin towards points of [-0.8, 0.8]^3.
std::vector<query::QueryRay> rays(size_t n) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(-0.8, 0.8);
  std::vector<query::QueryRay> r;
  for (size_t i = 0; i < n; ++i) {
    const Vec3 o = glm::normalize(Vec3(g(rng), g(rng), g(rng))) * 4.0, t(u(rng), u(rng), u(rng));
    r.push_back(query::QueryRay{o, t - o, INFINITY});
  }
  return r;
}

void BM_Raycast(benchmark::State& state, const char* name, bool local) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  const eval::Program p = scene(name);
  const auto r = rays(4096);
  query::MarchOptions o;
  o.localBounds = local;
  size_t hits = 0, steps = 0;
  for (auto _ : state) {
    const auto h = query::raycast(p, r, o);
    hits = steps = 0;
    for (const auto& x : h) hits += x.status == query::Status::Hit, steps += size_t(x.steps);
    benchmark::DoNotOptimize(h.data());
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(r.size()));
  state.counters["hit_fraction"] = double(hits) / double(r.size());
  state.counters["mean_steps"] = double(steps) / double(r.size());
}
BENCHMARK_CAPTURE(BM_Raycast, csg, "csg.json", false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Raycast, showcase, "showcase.json", false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Raycast, csg_local_bounds, "csg.json", true)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Raycast, showcase_local_bounds, "showcase.json", true)->Unit(benchmark::kMillisecond);

void BM_Closest(benchmark::State& state, const char* name) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  const eval::Program p = scene(name);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  std::vector<Vec3> pts(1024);
  for (Vec3& v : pts) v = Vec3(u(rng), u(rng), u(rng));
  size_t certified = 0;
  for (auto _ : state) {
    const auto r = query::closestPoints(p, pts);
    certified = 0;
    for (const auto& x : r) certified += x.certified;
    benchmark::DoNotOptimize(r.data());
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(pts.size()));
  state.counters["certified_fraction"] = double(certified) / double(pts.size());
}
BENCHMARK_CAPTURE(BM_Closest, csg, "csg.json")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Closest, showcase, "showcase.json")->Unit(benchmark::kMillisecond);

void BM_Sweep(benchmark::State& state, const char* name) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  const eval::Program p = scene(name);
  std::vector<query::SphereSweep> s;
  for (const auto& r : rays(4096)) s.push_back(query::SphereSweep{0.1, r.origin, r.origin + 2.0 * r.direction});
  for (auto _ : state) {
    const auto h = query::sweepSpheres(p, s);
    benchmark::DoNotOptimize(h.data());
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(s.size()));
}
BENCHMARK_CAPTURE(BM_Sweep, csg, "csg.json")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Sweep, showcase, "showcase.json")->Unit(benchmark::kMillisecond);

void BM_ShapeCast(benchmark::State& state, const char* name, double timeTolerance) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  const eval::Program p = scene(name);
  const eval::Program ball = eval::compile(sdf::parseScene("{\"sdf\": {\"type\": \"sphere\", \"radius\": 0.2}}", "ball"));
  std::vector<query::ShapeCastPath> paths;
  for (const auto& r : rays(8)) paths.push_back(query::ShapeCastPath{r.origin, r.origin + 2.0 * r.direction});
  query::ShapeCastOptions o;
  o.timeTolerance = timeTolerance;
  size_t cells = 0;
  for (auto _ : state) {
    const auto h = query::shapeCast(p, ball, paths, o);
    cells = 0;
    for (const auto& x : h) cells += x.cells;
    benchmark::DoNotOptimize(h.data());
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(paths.size()));
  state.counters["cells_per_cast"] = double(cells) / double(paths.size());
}
BENCHMARK_CAPTURE(BM_ShapeCast, csg_1e-5, "csg.json", 1e-5)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ShapeCast, showcase_1e-5, "showcase.json", 1e-5)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ShapeCast, csg_1e-4, "csg.json", 1e-4)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
