#include "core/process.h"

#include <sys/resource.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

namespace sdfkit {

double peakRssMb() {
  struct rusage usage {};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
}

// Huge pages for malloc's memory; blocks up to 32 MiB (glibc's ceiling) from the heap, and freed
// memory kept (not trimmed), so the next phase reuses pages that are already mapped.
constexpr const char* kTunables =
    "glibc.malloc.hugetlb=1:glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=4294967296";

void reexecWithHugePages(char** argv) {
  if (std::getenv("GLIBC_TUNABLES") || std::getenv("SDFKIT_NO_HUGEPAGES")) return;  // set by the user, or already done
  std::ifstream thp("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string mode((std::istreambuf_iterator<char>(thp)), std::istreambuf_iterator<char>());
  if (mode.find("[madvise]") == std::string::npos) return;  // "always" needs nothing, "never" cannot help
  if (setenv("GLIBC_TUNABLES", kTunables, 0) != 0) return;
  execv("/proc/self/exe", argv);
  unsetenv("GLIBC_TUNABLES");  // exec failed: carry on with ordinary pages
}

}  // namespace sdfkit
