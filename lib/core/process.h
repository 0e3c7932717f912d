#pragma once
// Process-level measurements: wall clock and peak memory.
#include <chrono>

namespace sdfkit {

/// Peak resident set size of this process so far, in MiB (getrusage).
double peakRssMb();

/// Wall-clock stopwatch.
class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  void reset() { start_ = std::chrono::steady_clock::now(); }

 private:
  std::chrono::steady_clock::time_point start_;
};

}  // namespace sdfkit
