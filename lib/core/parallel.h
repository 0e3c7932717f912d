#pragma once
// Internal: sdfkit's parallel loops, one place between the library and TBB.
//
// parallelFor, parallelForIndex and parallelSort forward to tbb::parallel_for and tbb::parallel_sort unchanged
// (same ranges, grains, partitioners: the output bytes do not depend on this header). Under
// ThreadSanitizer (GCC and clang define __SANITIZE_THREAD__ or __has_feature(thread_sanitizer))
// they also tell TSan the two edges TBB's task hand-off creates, which TSan cannot see because
// Debian's libtbb is not instrumented:
//   fork: everything the caller did before the loop happens before every body call;
//   join: every body call happens before everything the caller does after the loop.
// Two separate sync addresses per loop (fork, join), so the body calls get no edge from each
// other: a race between two chunks of the same loop is still reported. parallelSort is serial
// under TSan (TBB's sort moves the elements inside its own templates, where no edge can be
// announced; the loops around it are what sdfkit has to get right). docs/testing.md.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cstddef>
#include <utility>

#if defined(__SANITIZE_THREAD__)
#define SDFKIT_TSAN 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define SDFKIT_TSAN 1
#endif
#endif

#if defined(SDFKIT_TSAN)
extern "C" {
void __tsan_acquire(void* addr);
void __tsan_release(void* addr);
void AnnotateIgnoreReadsBegin(const char* file, int line);
void AnnotateIgnoreReadsEnd(const char* file, int line);
void AnnotateIgnoreWritesBegin(const char* file, int line);
void AnnotateIgnoreWritesEnd(const char* file, int line);
}
#endif

namespace sdfkit::core {

#if defined(SDFKIT_TSAN)
namespace tsan_detail {

// The loop's two sync addresses, on the caller's stack for the duration of the loop.
struct LoopSync {
  char fork = 0;
  char join = 0;
};

// The body TBB copies into its tasks. TBB copies and splits it inside its own task code,
// before any body call could acquire the fork edge, so the wrapper's own two pointers are
// copied with TSan's read and write tracking off; what the body touches is tracked as usual.
template <class Body>
class AnnotatedBody {
 public:
  AnnotatedBody(const Body* body, LoopSync* sync) : body_(body), sync_(sync) {}
  AnnotatedBody(const AnnotatedBody& o) { copyFrom(o); }
  AnnotatedBody& operator=(const AnnotatedBody& o) {
    copyFrom(o);
    return *this;
  }
  template <class Arg>
  void operator()(Arg&& arg) const {
    AnnotateIgnoreReadsBegin(__FILE__, __LINE__);
    const Body* body = body_;
    LoopSync* sync = sync_;
    AnnotateIgnoreReadsEnd(__FILE__, __LINE__);
    __tsan_acquire(&sync->fork);
    (*body)(std::forward<Arg>(arg));
    __tsan_release(&sync->join);
  }

 private:
  void copyFrom(const AnnotatedBody& o) {
    AnnotateIgnoreReadsBegin(__FILE__, __LINE__);
    AnnotateIgnoreWritesBegin(__FILE__, __LINE__);
    body_ = o.body_;
    sync_ = o.sync_;
    AnnotateIgnoreWritesEnd(__FILE__, __LINE__);
    AnnotateIgnoreReadsEnd(__FILE__, __LINE__);
  }
  // No default member initializers: the copy constructor's writes must all be inside copyFrom.
  const Body* body_;
  LoopSync* sync_;
};

}  // namespace tsan_detail
#endif

// tbb::parallel_for(range, body[, partitioner]).
template <class Range, class Body, class... Partitioner>
void parallelFor(const Range& range, const Body& body, Partitioner&&... partitioner) {
#if defined(SDFKIT_TSAN)
  tsan_detail::LoopSync sync;
  __tsan_release(&sync.fork);
  tbb::parallel_for(range, tsan_detail::AnnotatedBody<Body>(&body, &sync), std::forward<Partitioner>(partitioner)...);
  __tsan_acquire(&sync.join);
#else
  tbb::parallel_for(range, body, std::forward<Partitioner>(partitioner)...);
#endif
}

// tbb::parallel_for(first, last, f): f(i) for every index in [first, last).
template <class Index, class Fn>
void parallelForIndex(Index first, Index last, const Fn& fn) {
#if defined(SDFKIT_TSAN)
  tsan_detail::LoopSync sync;
  __tsan_release(&sync.fork);
  tbb::parallel_for(first, last, tsan_detail::AnnotatedBody<Fn>(&fn, &sync));
  __tsan_acquire(&sync.join);
#else
  tbb::parallel_for(first, last, fn);
#endif
}

// tbb::parallel_sort(begin, end[, less]); std::sort under TSan (see the top of the file). The
// sorts sdfkit makes are of keys that are unique or whose order among equals does not matter,
// so the result is the same either way.
template <class It>
void parallelSort(It begin, It end) {
#if defined(SDFKIT_TSAN)
  std::sort(begin, end);
#else
  tbb::parallel_sort(begin, end);
#endif
}

template <class It, class Less>
void parallelSort(It begin, It end, const Less& less) {
#if defined(SDFKIT_TSAN)
  std::sort(begin, end, less);
#else
  tbb::parallel_sort(begin, end, less);
#endif
}

}  // namespace sdfkit::core
