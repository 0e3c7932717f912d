// Does ThreadSanitizer, with tests/sanitizers/tsan.supp, still see sdfkit's races, and only
// them? Built in TSan builds only (scripts/sanitize.sh runs it; docs/testing.md).
//   tsan_canary clean   data handed to a core::parallelFor body before the loop and read back
//                       after it (the fork and join edges core/parallel.h announces): no report
//   tsan_canary race    two pieces of one loop, on two threads, write one plain int: TSan must
//                       report the race (exit 66) although every frame above it is TBB's
//   tsan_canary shared-accessor
//                       the same with one OpenVDB accessor used by both pieces (its node cache)
// Exit 3 when the two pieces could not be run on two threads at once within 20 s.
#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>
#include <vector>

#include <openvdb/openvdb.h>

#include "core/parallel.h"

namespace {

// Both pieces wait here until the other has started (relaxed atomics: no happens-before).
bool meet(std::atomic<int>& arrived) {
  arrived.fetch_add(1, std::memory_order_relaxed);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (arrived.load(std::memory_order_relaxed) < 2)
    if (std::chrono::steady_clock::now() > deadline) return false;
  return true;
}

int clean() {
  std::vector<int> in(1 << 16), out(in.size());
  for (size_t i = 0; i < in.size(); ++i) in[i] = int(i * 7);
  std::atomic<int> arrived{0};
  std::atomic<bool> met{true};
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, 2, 1), [&](const tbb::blocked_range<size_t>& r) {
    if (!meet(arrived)) met = false;
    const size_t half = in.size() / 2;
    for (size_t k = r.begin(); k != r.end(); ++k)
      for (size_t i = k * half; i < (k + 1) * half; ++i) out[i] = in[i] + 1;
  }, tbb::simple_partitioner());
  sdfkit::core::parallelForIndex(size_t(0), in.size(), [&](size_t i) { in[i] = out[i] * 2; });
  long long sum = 0;
  for (size_t i = 0; i < in.size(); ++i) sum += in[i] - out[i];
  if (!met) return 3;
  std::printf("clean: %lld\n", sum);
  return 0;
}

int race() {
  int shared = 0;
  std::atomic<int> arrived{0};
  std::atomic<bool> met{true};
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, 2, 1), [&](const tbb::blocked_range<size_t>& r) {
    if (!meet(arrived)) met = false;
    for (size_t k = r.begin(); k != r.end(); ++k) shared += int(k) + 1;  // the race
  }, tbb::simple_partitioner());
  if (!met) return 3;
  std::printf("race: %d\n", shared);
  return 0;
}

// An OpenVDB accessor shared by two pieces of a loop (its node cache is written by every
// lookup): what the brief forbids, and what the suppressions must not hide.
int sharedAccessor() {
  openvdb::initialize();
  openvdb::FloatGrid::Ptr grid = openvdb::FloatGrid::create(1.0f);
  {
    openvdb::FloatGrid::Accessor fill = grid->getAccessor();
    for (int i = 0; i < 4096; i += 8) fill.setValue(openvdb::Coord(i, 0, 0), float(i));
  }
  openvdb::FloatGrid::ConstAccessor acc = grid->getConstAccessor();
  std::atomic<int> arrived{0};
  std::atomic<bool> met{true};
  std::atomic<double> sum{0};
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, 2, 1), [&](const tbb::blocked_range<size_t>& r) {
    if (!meet(arrived)) met = false;
    double s = 0;
    for (size_t k = r.begin(); k != r.end(); ++k)
      for (int i = 0; i < 4096; i += 8) s += acc.getValue(openvdb::Coord(i + int(k) * 4096, 0, 0));  // the race
    sum = sum + s;
  }, tbb::simple_partitioner());
  if (!met) return 3;
  std::printf("shared-accessor: %g\n", sum.load());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Two threads even on a one-core machine: an arena of two slots, and a limit that allows them.
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, 2);
  tbb::task_arena arena(2);
  const bool isClean = argc == 2 && std::strcmp(argv[1], "clean") == 0;
  const bool isRace = argc == 2 && std::strcmp(argv[1], "race") == 0;
  const bool isAccessor = argc == 2 && std::strcmp(argv[1], "shared-accessor") == 0;
  if (!isClean && !isRace && !isAccessor) {
    std::fprintf(stderr, "usage: tsan_canary clean|race|shared-accessor\n");
    return 2;
  }
  int rc = 0;
  arena.execute([&] { rc = isClean ? clean() : isRace ? race() : sharedAccessor(); });
  return rc;
}
