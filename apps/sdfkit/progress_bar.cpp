// A one-line progress bar on stderr: "sampling [##########--------------]  41%  1.6 s, about 2.3 s
// left". Drawn only when stderr is a terminal (isatty), redrawn 5 times a second, erased when the
// stage ends, so what is printed after it (reports, warnings) starts on a clean line.
#include "progress_bar.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <cstdio>
#include <string>

#include "core/progress.h"

namespace sdfkit::app {

namespace {

bool gQuiet = false;

/// Draws from its own thread, 5 times a second while a stage is open, so that the time goes on
/// while a long step inside a stage runs, and stages with an unknown total (decimation to an
/// error bound) show their count and time.
class TerminalBar final : public ProgressSink {
 public:
  void begin(const std::string& stage, uint64_t total) override {
    std::lock_guard<std::mutex> lock(mutex_);
    stage_ = stage;
    total_ = total;
    done_ = 0;
    start_ = std::chrono::steady_clock::now();
    open_ = true;
    if (!thread_.joinable()) thread_ = std::thread([this] { run(); });
    if (after_ <= 0) draw();
    wake_.notify_all();
  }
  void update(uint64_t done) override {
    std::lock_guard<std::mutex> lock(mutex_);
    done_ = done;
    if (after_ <= 0) draw();
  }
  /// Seconds a stage runs before its bar appears: 0.3, or SDFKIT_PROGRESS_AFTER (tests set 0:
  /// then every update draws, whatever the machine's speed).
  double after_ = [] {
    const char* v = std::getenv("SDFKIT_PROGRESS_AFTER");
    return v ? std::atof(v) : 0.3;
  }();
  void end() override {
    std::lock_guard<std::mutex> lock(mutex_);
    open_ = false;
    if (drawn_) {
      std::fputs("\r\033[K", stderr);
      std::fflush(stderr);
    }
    drawn_ = false;
  }

 private:
  void run() {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      wake_.wait_for(lock, std::chrono::milliseconds(200));
      if (open_) draw();
    }
  }
  void draw() {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (elapsed < after_) return;  // short stages draw nothing
    char line[200];
    if (total_ > 0) {
      const double f = std::min(1.0, double(done_) / double(total_));
      const int width = 24, filled = int(f * width + 0.5);
      std::string bar(size_t(filled), '#');
      bar.append(size_t(width - filled), '-');
      if (f > 0.02)
        std::snprintf(line, sizeof line, "\r\033[K%s [%s] %3d%%  %.1f s, about %.1f s left", stage_.c_str(), bar.c_str(),
                      int(f * 100), elapsed, elapsed * (1.0 - f) / f);
      else
        std::snprintf(line, sizeof line, "\r\033[K%s [%s] %3d%%  %.1f s", stage_.c_str(), bar.c_str(), int(f * 100), elapsed);
    } else if (done_ > 0) {  // an unknown total: the count so far
      std::snprintf(line, sizeof line, "\r\033[K%s ...  %llu done  %.1f s", stage_.c_str(), (unsigned long long)done_, elapsed);
    } else {
      std::snprintf(line, sizeof line, "\r\033[K%s ...  %.1f s", stage_.c_str(), elapsed);
    }
    std::fputs(line, stderr);
    std::fflush(stderr);
    drawn_ = true;
  }

  std::mutex mutex_;
  std::condition_variable wake_;
  std::thread thread_;
  std::string stage_;
  uint64_t total_ = 0, done_ = 0;
  std::chrono::steady_clock::time_point start_;
  bool open_ = false, drawn_ = false;
};

}  // namespace

void setUpProgress(bool quiet) {
  gQuiet = quiet;
  static TerminalBar bar;
  setProgressSink(!quiet && ::isatty(STDERR_FILENO) ? &bar : nullptr);
}

bool warningsEnabled() { return !gQuiet; }

}  // namespace sdfkit::app
