// The round trip of one cache line between two CPUs: two threads pinned to them hand a flag
// back and forth (two transfers a round trip; nothing overlaps). Its price on this project's
// VM moves several-fold with the host's placement of the vCPUs (117 and 470 ns on different
// hours of one day), and with it the 2-thread speed-up of the small beds, so dem_core_to_core
// prints it beside a benchmark run and dem_mill_bench before each timed block.
#pragma once

#include <pthread.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <thread>

namespace millsim::bench {

inline bool pin_to(int cpu) {
  cpu_set_t s;
  CPU_ZERO(&s);
  CPU_SET(cpu, &s);
  return pthread_setaffinity_np(pthread_self(), sizeof s, &s) == 0;
}

inline double now_ns() {
  return std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct alignas(64) Flag {
  std::atomic<long> v{0};
};

// Mean round trip in ns over `trips` round trips between CPUs a and b, on two threads of its
// own (the caller's affinity is untouched); -1 when either CPU cannot be used.
inline double round_trip_ns(int a, int b, long trips) {
  Flag flag, ready;
  std::atomic<int> failed{0};
  double rt = -1;
  auto start = [&](int cpu) {
    if (!pin_to(cpu)) failed.store(1);
    ready.v.fetch_add(1);
    while (ready.v.load() < 2) {}
    return failed.load() == 0;
  };
  std::thread tb([&] {
    if (!start(b)) return;
    for (long i = 0; i < trips; ++i) {
      while (flag.v.load(std::memory_order_acquire) != 2 * i + 1) {}
      flag.v.store(2 * i + 2, std::memory_order_release);
    }
  });
  std::thread ta([&] {
    if (!start(a)) return;
    const double t0 = now_ns();
    for (long i = 0; i < trips; ++i) {
      flag.v.store(2 * i + 1, std::memory_order_release);
      while (flag.v.load(std::memory_order_acquire) != 2 * i + 2) {}
    }
    rt = (now_ns() - t0) / static_cast<double>(trips);
  });
  ta.join();
  tb.join();
  return rt;
}

}  // namespace millsim::bench
