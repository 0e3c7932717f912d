#include "core/atomic_file.h"

#include <csignal>
#include <cstdio>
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

void writeFileAtomically(const std::string& targetPath,
                         const std::function<void(const std::string& tmpPath)>& write) {
  checkWritableTarget(targetPath);
  fs::path target(targetPath);
  fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::string tmpName = "." + target.stem().string() + ".sdfkit-tmp-" + std::to_string(getpid()) +
                        target.extension().string();
  std::string tmpPath = (dir / tmpName).string();
  int slot = registerTemp(tmpPath);
  try {
    write(tmpPath);
    std::error_code ec;
    if (!fs::exists(tmpPath, ec))
      throw Error(ErrorKind::Io, targetPath + ": cannot write: the writer produced no file");
    fs::rename(tmpPath, target, ec);
    if (ec) throw Error(ErrorKind::Io, targetPath + ": cannot write: " + ec.message());
  } catch (...) {
    std::error_code ec;
    fs::remove(tmpPath, ec);
    unregisterTemp(slot);
    throw;
  }
  unregisterTemp(slot);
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
