#pragma once
// The evaluation counter shared by a program and its pruned copies. Threads add to their own
// cache-line-sized slot (a shared atomic would bounce between cores on every batch).
#include <atomic>
#include <cstdint>

namespace sdfkit::eval {
struct Counter {
  static constexpr unsigned kSlots = 16;
  struct alignas(64) Slot {
    std::atomic<uint64_t> n{0};
  };
  Slot slots[kSlots];
  static unsigned threadSlot() {
    static std::atomic<unsigned> next{0};
    thread_local const unsigned slot = next.fetch_add(1, std::memory_order_relaxed) % kSlots;
    return slot;
  }
  void add(uint64_t v) { slots[threadSlot()].n.fetch_add(v, std::memory_order_relaxed); }
  uint64_t total() const {
    uint64_t t = 0;
    for (const Slot& s : slots) t += s.n.load(std::memory_order_relaxed);
    return t;
  }
  void reset() {
    for (Slot& s : slots) s.n.store(0, std::memory_order_relaxed);
  }
};
}  // namespace sdfkit::eval
