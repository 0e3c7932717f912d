#include "core/progress.h"

#include <chrono>

namespace sdfkit {

namespace {
std::atomic<ProgressSink*> gSink{nullptr};
std::atomic<bool> gStageOpen{false};
std::atomic<ProgressStage*> gOpenStage{nullptr};  // the stage that is reported, for progressAdvance
// progressAdvance calls that may hold gOpenStage's old value: a stage's end waits for them, so
// that an advance from another job's thread never reaches a stage being destroyed. (Sequentially
// consistent: an advance counted after the end cleared gOpenStage reads the cleared value.)
std::atomic<int> gAdvancing{0};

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
  bigStep_ = total / 100;
  nextUpdateNs_.store(nowNs() + kIntervalNs, std::memory_order_relaxed);
  sink_->begin(name, total);
  gOpenStage.store(this);
}

ProgressStage::~ProgressStage() {
  if (!sink_) return;
  gOpenStage.store(nullptr);
  while (gAdvancing.load() != 0) {
  }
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
  // Small steps at most every 100 ms; a step of 1 % or more of a known total always (the
  // phases of a stage measured by shares: what the bar shows does not depend on the speed).
  const bool big = bigStep_ > 0 && n >= bigStep_;
  if (!big && now < nextUpdateNs_.load(std::memory_order_relaxed)) return;
  if (updating_.exchange(true, std::memory_order_acquire)) return;  // another thread draws
  nextUpdateNs_.store(now + kIntervalNs, std::memory_order_relaxed);
  sink_->update(done);
  updating_.store(false, std::memory_order_release);
}

void progressAdvance(uint64_t n) {
  gAdvancing.fetch_add(1);
  if (ProgressStage* stage = gOpenStage.load()) stage->add(n);
  gAdvancing.fetch_sub(1);
}

}  // namespace sdfkit
