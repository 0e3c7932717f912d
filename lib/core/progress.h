#pragma once
// Progress of long stages (sampling, meshing, decimation, writing, rendering, checking). The
// library only counts; a sink installed by the application shows it (the command line draws a
// bar on a terminal, apps/sdfkit/progress_bar.cpp). Without a sink a stage costs one relaxed
// atomic add per add() call. Progress never changes what a job computes.
#include <atomic>
#include <cstdint>
#include <string>

namespace sdfkit {

class ProgressSink {
 public:
  virtual ~ProgressSink() = default;
  /// A stage starts; total 0 = unknown (the sink shows the elapsed time only).
  virtual void begin(const std::string& stage, uint64_t total) = 0;
  /// Called from any thread, at most every 100 ms per stage, never concurrently.
  virtual void update(uint64_t done) = 0;
  /// The stage ended (also when it throws).
  virtual void end() = 0;
};

/// Advances the open stage, if any, by n: for code inside a stage that does not hold its
/// ProgressStage (a writer inside "writing", the decimater's observer inside "decimating").
/// Safe from any thread at any time, also while the open stage ends (it may then count toward
/// another job's stage: the bar is process-wide).
void progressAdvance(uint64_t n);

/// The process-wide sink; nullptr (the default) = none. Not owned.
void setProgressSink(ProgressSink* sink);
ProgressSink* progressSink();

/// One stage: begin() in the constructor, end() in the destructor; add() from any thread.
/// Stages do not nest: a stage begun while another runs is not reported. The sink is updated at
/// most every 100 ms, except for steps of at least 1 % of the total, which it always gets.
class ProgressStage {
 public:
  ProgressStage(const char* name, uint64_t total);
  ~ProgressStage();
  ProgressStage(const ProgressStage&) = delete;
  ProgressStage& operator=(const ProgressStage&) = delete;
  void add(uint64_t n = 1);

 private:
  ProgressSink* sink_ = nullptr;
  uint64_t bigStep_ = 0;  ///< 1 % of the total: a step at least this large is always shown
  std::atomic<uint64_t> done_{0};
  std::atomic<int64_t> nextUpdateNs_{0};
  std::atomic<bool> updating_{false};
};

}  // namespace sdfkit
