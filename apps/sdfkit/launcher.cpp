// sdfkit: a tiny static launcher for sdfkit-core (next to it). Large meshes and grids touch
// hundreds of MB of fresh memory, and with transparent huge pages in "madvise" mode each 4 KiB
// page costs a fault (14-17 % of a 512^3 mesh run). glibc's malloc asks for huge pages only when
// GLIBC_TUNABLES says so at process start, so the launcher sets it (huge pages; blocks up to
// 32 MiB from the heap and freed memory kept, so later phases reuse mapped pages) and then
// becomes the core (exec: same process id, arguments, signals and exit code). Nothing is set
// when GLIBC_TUNABLES or SDFKIT_NO_HUGEPAGES is already set, or THP is "always" or "never".
#include <fcntl.h>
#include <unistd.h>

#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cerrno>
#include <cstring>

int main(int argc, char** argv) {
  (void)argc;
  char path[PATH_MAX];
  ssize_t n = readlink("/proc/self/exe", path, sizeof(path) - 16);
  if (n <= 0) {
    std::perror("sdfkit: internal error: cannot locate itself (/proc/self/exe)");
    return 4;
  }
  path[n] = '\0';
  char* slash = std::strrchr(path, '/');
  std::strcpy(slash ? slash + 1 : path, "sdfkit-core");
  if (!std::getenv("GLIBC_TUNABLES") && !std::getenv("SDFKIT_NO_HUGEPAGES")) {
    char mode[256] = {0};
    int fd = open("/sys/kernel/mm/transparent_hugepage/enabled", O_RDONLY);
    if (fd >= 0) {
      ssize_t got = read(fd, mode, sizeof(mode) - 1);
      close(fd);
      if (got > 0 && std::strstr(mode, "[madvise]"))
        setenv("GLIBC_TUNABLES",
               "glibc.malloc.hugetlb=1:glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=4294967296", 0);
    }
  }
  execv(path, argv);
  // Not the user's input (exit 2) but a broken installation: exit 4, the internal-error code.
  std::fprintf(stderr, "sdfkit: internal error: cannot run %s: %s (sdfkit-core belongs next to sdfkit; reinstall)\n",
               path, std::strerror(errno));
  return 4;
}
