#include "core/atomic_file.h"

#include <fcntl.h>
#include <sys/types.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <unistd.h>

#include "core/error.h"

namespace fs = std::filesystem;

namespace sdfkit {
namespace {

// Registry of temporary files, removed by the signal handler. The handler only calls
// unlink() (async-signal-safe) on a fixed-size array of C strings.
constexpr int kMaxTemps = 16;
char g_temps[kMaxTemps][4096];
volatile sig_atomic_t g_tempUsed[kMaxTemps];
std::mutex g_tempMutex;
bool g_handlersInstalled = false;

void onSignal(int sig) {
  for (int i = 0; i < kMaxTemps; ++i)
    if (g_tempUsed[i]) unlink(g_temps[i]);
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

int registerTemp(const std::string& path) {
  std::lock_guard<std::mutex> lock(g_tempMutex);
  if (!g_handlersInstalled) {
    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    g_handlersInstalled = true;
  }
  for (int i = 0; i < kMaxTemps; ++i) {
    if (!g_tempUsed[i] && path.size() < sizeof(g_temps[i])) {
      std::memcpy(g_temps[i], path.c_str(), path.size() + 1);
      g_tempUsed[i] = 1;
      return i;
    }
  }
  return -1;
}

void unregisterTemp(int slot) {
  if (slot < 0) return;
  std::lock_guard<std::mutex> lock(g_tempMutex);
  g_tempUsed[slot] = 0;
}

/// The test hook (docs/testing.md): SDFKIT_TEST_KILL_AT=<point> makes the process kill
/// itself with SIGKILL when a write reaches that point, so tests stop a run at a known place
/// instead of after a guessed delay. SIGKILL runs no handler and no cleanup, as a crash or
/// the OOM killer would.
void killPoint(const char* point) {
  static const char* const wanted = std::getenv("SDFKIT_TEST_KILL_AT");
  if (wanted && std::strcmp(wanted, point) == 0) ::kill(::getpid(), SIGKILL);
}

constexpr const char* kTempMarker = ".sdfkit-tmp-";

std::string tempName(const fs::path& target, long pid) {
  return "." + target.stem().string() + kTempMarker + std::to_string(pid) + target.extension().string();
}

/// Removes the temporary files of earlier writes of this target whose process is gone (a
/// run killed with SIGKILL cannot remove its own): ".<stem>.sdfkit-tmp-<pid><ext>" in the
/// target's folder, where no process <pid> exists. A temporary of a live process (another
/// run writing the same target right now) is left alone.
void removeStaleTemps(const fs::path& dir, const fs::path& target) {
  const std::string prefix = "." + target.stem().string() + kTempMarker;
  const std::string suffix = target.extension().string();
  std::error_code ec;
  fs::directory_iterator it(dir, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() <= prefix.size() + suffix.size() || name.compare(0, prefix.size(), prefix) != 0 ||
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
      continue;
    const std::string digits = name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
    if (digits.empty() || digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const long pid = std::stol(digits);
    if (pid <= 0 || pid == long(::getpid())) continue;
    if (::kill(pid_t(pid), 0) == 0 || errno != ESRCH) continue;  // alive (or not ours to judge)
    std::error_code rm;
    fs::remove(it->path(), rm);
  }
}

}  // namespace

void checkWritableTarget(const std::string& targetPath) {
  fs::path target(targetPath);
  fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw Error(ErrorKind::Io, targetPath + ": cannot write: folder '" + dir.string() + "' does not exist");
  if (access(dir.c_str(), W_OK) != 0)
    throw Error(ErrorKind::Io, targetPath + ": cannot write: folder '" + dir.string() + "' is not writable");
  if (fs::is_directory(target, ec))
    throw Error(ErrorKind::Io, targetPath + ": cannot write: is a directory");
}

void writeFilesAtomically(const std::vector<std::string>& targetPaths,
                          const std::function<void(const std::vector<std::string>& tmpPaths)>& write) {
  std::vector<std::string> tmpPaths;
  std::vector<int> slots;
  auto removeTemps = [&] {
    std::error_code ec;
    for (const std::string& t : tmpPaths) fs::remove(t, ec);
    for (int slot : slots) unregisterTemp(slot);
  };
  try {
    for (const std::string& targetPath : targetPaths) {
      checkWritableTarget(targetPath);
      fs::path target(targetPath);
      fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
      removeStaleTemps(dir, target);
      tmpPaths.push_back((dir / tempName(target, long(getpid()))).string());
      slots.push_back(registerTemp(tmpPaths.back()));
      // The temporary exists (empty) before the writer runs, so every kill point below finds it.
      const int fd = ::open(tmpPaths.back().c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
      if (fd < 0) throw Error(ErrorKind::Io, targetPath + ": cannot write: " + std::strerror(errno));
      ::close(fd);
    }
    killPoint("after-temp-open");
    write(tmpPaths);
    const char* kill = std::getenv("SDFKIT_TEST_KILL_AT");
    for (size_t i = 0; i < tmpPaths.size(); ++i) {
      std::error_code ec;
      const auto size = fs::file_size(tmpPaths[i], ec);
      if (ec) throw Error(ErrorKind::Io, targetPaths[i] + ": cannot write: the writer produced no file");
      if (i + 1 == tmpPaths.size() && kill && std::strcmp(kill, "mid-write") == 0) {
        // A writer killed half-way: the last temporary holds the first half of its bytes.
        fs::resize_file(tmpPaths[i], size / 2, ec);
        killPoint("mid-write");
      }
    }
    killPoint("before-rename");
    // Every file is complete before the first rename; the main file (the last) goes last.
    for (size_t i = 0; i < tmpPaths.size(); ++i) {
      std::error_code ec;
      fs::rename(tmpPaths[i], targetPaths[i], ec);
      if (ec) throw Error(ErrorKind::Io, targetPaths[i] + ": cannot write: " + ec.message());
    }
    killPoint("after-rename");
  } catch (...) {
    removeTemps();
    throw;
  }
  for (int slot : slots) unregisterTemp(slot);
}

void writeFileAtomically(const std::string& targetPath,
                         const std::function<void(const std::string& tmpPath)>& write) {
  writeFilesAtomically({targetPath}, [&](const std::vector<std::string>& tmpPaths) { write(tmpPaths[0]); });
}

void writeBytesAtomically(const std::string& targetPath, const std::string& bytes) {
  writeFileAtomically(targetPath, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw Error(ErrorKind::Io, targetPath + ": cannot open for writing");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) throw Error(ErrorKind::Io, targetPath + ": write failed (disk full?)");
  });
}

}  // namespace sdfkit
