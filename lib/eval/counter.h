#pragma once
#include <atomic>
#include <cstdint>

namespace sdfkit::eval {
struct Counter {
  std::atomic<uint64_t> evaluations{0};
};
}  // namespace sdfkit::eval
