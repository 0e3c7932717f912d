#pragma once
// Process-level measurements: wall clock and peak memory.
#include <chrono>

namespace sdfkit {

/// Peak resident set size of this process so far, in MiB (getrusage).
double peakRssMb();

/// Large meshes and grids touch hundreds of MB of fresh memory, and on kernels whose
/// transparent huge pages are in "madvise" mode each 4 KiB page costs a fault (14-17 % of a
/// 512^3 mesh run). glibc's malloc asks for huge pages only when the tunable
/// glibc.malloc.hugetlb=1 is set at process start, so this re-executes the program once with
/// it set (and with malloc keeping freed memory for reuse: mmap_threshold 32 MiB, no trim). No-op when GLIBC_TUNABLES or SDFKIT_NO_HUGEPAGES is already set, when THP is
/// "always" or "never", or when exec fails. Call first thing in main().
void reexecWithHugePages(char** argv);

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
