#pragma once
// A spinning barrier for the team of a step region (run_steps: two barriers per step).
// libgomp's barrier took 1.4-1.6 us on this project's 2-vCPU VM against 0.26-0.46 us for
// this one (measured side by side, docs/performance.md "Barriers"); at 30-3 a 2-thread step
// is ~55 us. Sense-reversing, centralised: each thread adds itself to the count; the last one
// resets it and flips the sense the others wait on. The fetch_add (acq_rel) chain and the
// release/acquire of the sense make every thread's writes before the barrier visible to all
// after it. After a few thousand polls a waiter yields the core (more threads than cores).
#include <atomic>
#include <thread>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace millsim::dem {

class SpinBarrier {
 public:
  // The sense a thread starts a parallel region with (read before the region's first wait;
  // stable between regions: the region's join orders it).
  int sense() const { return sense_.load(std::memory_order_acquire); }
  // Called by each of the team's `team` threads; `local` is the thread's own sense, flipped.
  void wait(int team, int& local) {
    local ^= 1;
    if (count_.fetch_add(1, std::memory_order_acq_rel) == team - 1) {
      count_.store(0, std::memory_order_relaxed);
      sense_.store(local, std::memory_order_release);
      return;
    }
    for (int polls = 0; sense_.load(std::memory_order_acquire) != local; ++polls) {
      if (polls < 4096) pause();
      else std::this_thread::yield();
    }
  }

 private:
  static void pause() {
#if defined(__x86_64__) || defined(__i386__)
    _mm_pause();
#endif
  }
  alignas(64) std::atomic<int> count_{0};
  alignas(64) std::atomic<int> sense_{0};
};

}  // namespace millsim::dem
