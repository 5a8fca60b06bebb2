// Cost of moving cache lines between two cores, the traffic a 2-thread DEM step makes at the
// boundary of its partition (docs/performance-history.md, "2 threads on this VM"):
//   (1) round trip: two threads pinned to CPUs A and B hand a flag back and forth (one line,
//       two transfers per round trip; nothing overlaps);
//   (2) write after a remote read: thread B reads L lines, then thread A writes them (as the
//       integration writes the positions another thread's pair loop has just read), against
//       A writing lines only it touches. Streaming stores, so the transfers overlap.
// The two vary several-fold on this project's VM with the host's placement of the vCPUs (the
// round trip measured 117 ns and 470 ns on different hours of one day); printed beside a
// benchmark run, they say which kind of hour it ran in.
//   dem_core_to_core [CPU_A=0] [CPU_B=1] [ROUND_TRIPS=200000] [LINES=1000]
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

#include "bench/dem/round_trip.hpp"

using millsim::bench::Flag;
using millsim::bench::now_ns;
using millsim::bench::pin_to;

int main(int argc, char** argv) {
  const int a = argc > 1 ? std::atoi(argv[1]) : 0, b = argc > 2 ? std::atoi(argv[2]) : 1;
  const long trips = argc > 3 ? std::atol(argv[3]) : 200000;
  const int lines = argc > 4 ? std::atoi(argv[4]) : 1000;
  if (a < 0 || b < 0 || a == b || trips < 1 || lines < 1) {
    std::fprintf(stderr, "dem_core_to_core: CPU_A and CPU_B must be two different CPUs (>= 0), "
                         "ROUND_TRIPS and LINES >= 1\n");
    return 1;
  }
  const double rt = millsim::bench::round_trip_ns(a, b, trips);
  if (rt < 0) {
    std::fprintf(stderr, "dem_core_to_core: cannot run on CPUs %d and %d\n", a, b);
    return 1;
  }
  // (2): B reads every line, then A writes every line; repeated.
  if (!pin_to(a)) {
    std::fprintf(stderr, "dem_core_to_core: cannot run on CPU %d\n", a);
    return 1;
  }
  const int reps = 2000;
  std::vector<double> buf(static_cast<std::size_t>(lines) * 8, 0.0);
  Flag phase;
  std::atomic<double> sink{0};
  std::thread tr([&] {
    pin_to(b);
    for (int r = 0; r < reps; ++r) {
      while (phase.v.load(std::memory_order_acquire) != 2 * r + 1) {}
      double x = 0;
      for (int l = 0; l < lines; ++l) x += buf[static_cast<std::size_t>(l) * 8];
      sink.store(x, std::memory_order_relaxed);
      phase.v.store(2 * r + 2, std::memory_order_release);
    }
  });
  double shared = 0, local = 0;
  for (int r = 0; r < reps; ++r) {
    const double c = now_ns();
    for (int l = 0; l < lines; ++l) buf[static_cast<std::size_t>(l) * 8] += 1;
    shared += now_ns() - c;
    phase.v.store(2 * r + 1, std::memory_order_release);
    while (phase.v.load(std::memory_order_acquire) != 2 * r + 2) {}
  }
  tr.join();
  for (int r = 0; r < reps; ++r) {
    const double c = now_ns();
    for (int l = 0; l < lines; ++l) buf[static_cast<std::size_t>(l) * 8] += 1;
    local += now_ns() - c;
  }
  std::printf("CPUs %d and %d: round trip %.1f ns (mean of %ld); write of %d lines: %.1f ns a line "
              "after a read on CPU %d, %.1f ns a line unshared\n",
              a, b, rt, trips, lines, shared / reps / lines, b, local / reps / lines);
  return 0;
}
