#pragma once
// Internal: deterministic block parallelism. fn(begin, end) is called for fixed blocks of
// `block` indices; as long as fn writes only its own indices, results do not depend on
// the scheduling or the number of threads.
#include "core/parallel.h"
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstddef>

namespace sdfkit::validate {

template <class Fn>
void parallelBlocks(size_t n, size_t block, const Fn& fn) {
  if (n == 0) return;
  const size_t blocks = (n + block - 1) / block;
  sdfkit::core::parallelFor(tbb::blocked_range<size_t>(0, blocks), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t k = r.begin(); k != r.end(); ++k) fn(k * block, std::min(n, (k + 1) * block));
  });
}

}  // namespace sdfkit::validate
