#include "core/progress.h"

#include <chrono>

namespace sdfkit {

namespace {
std::atomic<ProgressSink*> gSink{nullptr};
std::atomic<bool> gStageOpen{false};

int64_t nowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
constexpr int64_t kIntervalNs = 100'000'000;  // 100 ms
}  // namespace

void setProgressSink(ProgressSink* sink) { gSink.store(sink); }
ProgressSink* progressSink() { return gSink.load(); }

ProgressStage::ProgressStage(const char* name, uint64_t total) {
  ProgressSink* sink = gSink.load();
  bool expected = false;
  if (!sink || !gStageOpen.compare_exchange_strong(expected, true)) return;
  sink_ = sink;
  nextUpdateNs_.store(nowNs() + kIntervalNs, std::memory_order_relaxed);
  sink_->begin(name, total);
}

ProgressStage::~ProgressStage() {
  if (!sink_) return;
  while (updating_.exchange(true, std::memory_order_acquire)) {
  }
  sink_->end();
  updating_.store(false, std::memory_order_release);
  gStageOpen.store(false);
}

void ProgressStage::add(uint64_t n) {
  const uint64_t done = done_.fetch_add(n, std::memory_order_relaxed) + n;
  if (!sink_) return;
  const int64_t now = nowNs();
  if (now < nextUpdateNs_.load(std::memory_order_relaxed)) return;
  if (updating_.exchange(true, std::memory_order_acquire)) return;  // another thread draws
  nextUpdateNs_.store(now + kIntervalNs, std::memory_order_relaxed);
  sink_->update(done);
  updating_.store(false, std::memory_order_release);
}

}  // namespace sdfkit
