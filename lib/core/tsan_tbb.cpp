// ThreadSanitizer builds only (lib/CMakeLists.txt adds this file when SDFKIT_SANITIZE has
// "thread"): TBB's two blocking waits, wrapped so that TSan sees the edge that ends them.
//
// Every TBB algorithm (sdfkit's loops in core/parallel.h and OpenVDB's own loops and reductions,
// run from OpenVDB's inline headers) keeps a wait node on the calling thread's stack: a
// reference count (4 bytes, partitioner.h's node) followed by a wait_context. The worker that
// finishes the last piece decrements both, in inline TBB code compiled into the caller's
// (instrumented) translation unit; the caller learns of it inside Debian's libtbb, which is not
// instrumented. TSan then takes the caller's next use of that stack memory (after the algorithm
// returned) for a race with the worker's decrement: "Previous atomic write of size 4 ... by
// thread T5: [failed to restore the stack] ... Location is stack of main thread", in 9 of 30
// runs of Sampling.DenseModeGivesTheSameGrid (after OpenVDB's activeVoxelCount) and, by the
// suppression it replaces, about one in four of Render.RegionPruningGivesTheSameImage.
//
// The wrappers call libtbb's functions (dlsym RTLD_NEXT) and then acquire every address of the
// wait context and of the wait node around it: the decrements are atomic read-modify-writes on
// those addresses, so the acquire orders them before whatever the caller does next. Only the
// end of a wait gains an edge; the tasks' bodies get none from each other, so races between
// them are still reported (tests/sanitizers/tsan_canary.cpp). Nothing here exists in normal builds.
#include <dlfcn.h>
#include <oneapi/tbb/detail/_task.h>
#include <oneapi/tbb/partitioner.h>
#include <sanitizer/tsan_interface.h>  // __tsan_acquire

#include <cstdio>
#include <cstdlib>

namespace {
namespace d1 = tbb::detail::d1;

template <class Fn>
Fn realFunction(const char* name) {
  void* f = dlsym(RTLD_NEXT, name);
  if (!f) {
    std::fprintf(stderr, "sdfkit (TSan build): libtbb has no %s\n", name);
    std::abort();
  }
  return reinterpret_cast<Fn>(f);
}

// Where a wait node begins relative to its wait_context (a negative offset), measured on a real
// node: offsetof is not defined for it (its fields are split between node and wait_node).
struct NodeLayout {
  std::ptrdiff_t begin = 0;
  NodeLayout() {
    d1::wait_node probe;
    begin = reinterpret_cast<char*>(&probe) - reinterpret_cast<char*>(&probe.m_wait);
  }
};

// The bytes from the start of the node a wait_context may sit in to the end of the context.
// A wait_context that is not in a wait node (task_group's) gets the bytes before it acquired
// too: only addresses that carry a sync object (an atomic or a mutex) have anything to acquire.
void acquireWaitEnd(d1::wait_context& w) {
  static const NodeLayout layout;
  char* const end = reinterpret_cast<char*>(&w) + sizeof(d1::wait_context);
  for (char* p = reinterpret_cast<char*>(&w) + layout.begin; p < end; ++p) __tsan_acquire(p);
}

}  // namespace

extern "C" void sdfkit_tsan_tbb_waits() {}  // the link anchor (lib/CMakeLists.txt)

namespace tbb::detail::r1 {

void __TBB_EXPORTED_FUNC execute_and_wait(d1::task& t, d1::task_group_context& t_ctx, d1::wait_context& w,
                                          d1::task_group_context& w_ctx) {
  using Fn = void (*)(d1::task&, d1::task_group_context&, d1::wait_context&, d1::task_group_context&);
  static const Fn real =
      realFunction<Fn>("_ZN3tbb6detail2r116execute_and_waitERNS0_2d14taskERNS2_18task_group_contextERNS2_12wait_contextES6_");
  real(t, t_ctx, w, w_ctx);
  acquireWaitEnd(w);
}

void __TBB_EXPORTED_FUNC wait(d1::wait_context& w, d1::task_group_context& ctx) {
  using Fn = void (*)(d1::wait_context&, d1::task_group_context&);
  static const Fn real = realFunction<Fn>("_ZN3tbb6detail2r14waitERNS0_2d112wait_contextERNS2_18task_group_contextE");
  real(w, ctx);
  acquireWaitEnd(w);
}

}  // namespace tbb::detail::r1
