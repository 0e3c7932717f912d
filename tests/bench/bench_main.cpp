// Micro benchmarks: point throughput of the compiled program, sparse sampling, meshing.
// Run from the repository root: build/tests/bench/sdfkit_bench [--benchmark_filter=...]
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <random>

#include "eval/program.h"
#include "grid/level_set.h"
#include "mesh/contour.h"
#include "mesh/vdb_mesher.h"
#include "sdf/scene.h"

using namespace sdfkit;

static std::string scene(const char* name) { return std::string(SDFKIT_SOURCE_DIR) + "/data/scenes/" + name; }

// Points per second of the flat program, float batches, one thread.
static void BM_EvalPoints(benchmark::State& state, const char* name) {
  eval::Program p = eval::compile(sdf::loadSceneFile(scene(name)));
  const size_t n = 1 << 16;
  std::vector<float> x(n), y(n), z(n), d(n);
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-0.8f, 0.8f);
  for (size_t i = 0; i < n; ++i) { x[i] = u(rng); y[i] = u(rng); z[i] = u(rng); }
  auto ws = p.workspace();
  for (auto _ : state) {
    p.eval(x.data(), y.data(), z.data(), n, d.data(), ws);
    benchmark::DoNotOptimize(d.data());
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(n));
  state.SetLabel(eval::kernelIsa() == eval::KernelIsa::Avx2 ? "avx2" : "generic");
}
BENCHMARK_CAPTURE(BM_EvalPoints, csg, "csg.json");
BENCHMARK_CAPTURE(BM_EvalPoints, showcase, "showcase.json");
BENCHMARK_CAPTURE(BM_EvalPoints, blob, "blob.json");

// The same with the generic (SSE2) kernels forced, next to the AVX2 ones eval() picks where it can.
static void BM_EvalPointsGeneric(benchmark::State& state, const char* name) {
  eval::setKernelIsa(eval::KernelIsa::Generic);
  BM_EvalPoints(state, name);
  eval::setKernelIsa(eval::KernelIsa::Auto);
}
BENCHMARK_CAPTURE(BM_EvalPointsGeneric, csg, "csg.json");
BENCHMARK_CAPTURE(BM_EvalPointsGeneric, showcase, "showcase.json");
BENCHMARK_CAPTURE(BM_EvalPointsGeneric, blob, "blob.json");

// Sparse sampling of csg.json; arg0 = resolution, arg1 = threads.
static void BM_Sample(benchmark::State& state) {
  sdf::Scene sc = sdf::loadSceneFile(scene("csg.json"));
  eval::Program p = eval::compile(sc);
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, size_t(state.range(1)));
  grid::SampleOptions opt = grid::sampleOptionsFor(p, sc.bounds, std::nullopt, int(state.range(0)));
  grid::SampleStats stats;
  for (auto _ : state) {
    grid::LevelSet ls = grid::sample(p, opt, &stats);
    benchmark::DoNotOptimize(ls.activeVoxelCount());
    state.PauseTiming();  // freeing the grid is not sampling
    ls = grid::LevelSet();
    state.ResumeTiming();
  }
  state.counters["sdf_evaluations"] = double(stats.sdfEvaluations);
  state.counters["voxels_per_s"] = benchmark::Counter(double(stats.activeVoxels) * double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Sample)->Args({256, 1})->Args({256, 2})->Args({512, 1})->Args({512, 2})->Unit(benchmark::kMillisecond)->UseRealTime();

// volumeToMesh + normals + materials on csg.json; arg0 = resolution.
static void BM_MeshVdb(benchmark::State& state) {
  sdf::Scene sc = sdf::loadSceneFile(scene("csg.json"));
  eval::Program p = eval::compile(sc);
  grid::SampleOptions opt = grid::sampleOptionsFor(p, sc.bounds, std::nullopt, int(state.range(0)));
  grid::LevelSet ls = grid::sample(p, opt);
  mesh::VdbMeshOptions mo;
  mo.materials = sc.materials;
  size_t tris = 0;
  for (auto _ : state) {
    mesh::Mesh m = mesh::meshVdb(ls, &p, mo);
    tris = m.triangleCount();
  }
  state.counters["triangles"] = double(tris);
  state.counters["triangles_per_s"] = benchmark::Counter(double(tris) * double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_MeshVdb)->Arg(256)->Arg(512)->Unit(benchmark::kMillisecond)->UseRealTime();

// Our meshers on csg.json; arg0 = resolution, arg1 = 0 for mc, 1 for dc.
static void BM_Contour(benchmark::State& state) {
  sdf::Scene sc = sdf::loadSceneFile(scene("csg.json"));
  eval::Program p = eval::compile(sc);
  grid::SampleOptions opt = grid::sampleOptionsFor(p, sc.bounds, std::nullopt, int(state.range(0)));
  grid::LevelSet ls = grid::sample(p, opt);
  mesh::ContourOptions co;
  co.materials = sc.materials;
  auto method = state.range(1) ? mesh::ContourMethod::DualContouring : mesh::ContourMethod::MarchingCubes;
  size_t tris = 0;
  for (auto _ : state) tris = mesh::contourLevelSet(ls, &p, method, co).triangleCount();
  state.SetLabel(state.range(1) ? "dc" : "mc");
  state.counters["triangles"] = double(tris);
  state.counters["triangles_per_s"] = benchmark::Counter(double(tris) * double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Contour)->Args({256, 0})->Args({256, 1})->Args({512, 0})->Args({512, 1})->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
