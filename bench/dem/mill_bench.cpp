// Throughput of the DEM engine on a Kotake mill (science.md §5) from a spun-up state:
//   dem_mill_bench CASE STEPS REPEATS [off=EFFECT ...]
// CASE: 30-3 | 20-3 | 10-3 | 5-3 | 30-6 | 3-1.5. One simulation is prepared (insert, settle
// PREP_SETTLE s, rotate PREP_SPIN s; defaults 0.3 and 0.5), then 1 and 2 threads are timed
// in turn on the same state, REPEATS times each, with impact logging on (unless off=).
// BENCH_ONE_THREAD=1 times 1 thread only. Prints particle-steps per second per run (wall clock, and per CPU second), the medians
// and the 2-thread speed-up (median of the per-pair ratios).
#include <omp.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "dem/run.hpp"
#include "tests/dem/dem_test_util.hpp"

using namespace millsim::dem;

namespace {
double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + 1e-6 * u.ru_utime.tv_usec + u.ru_stime.tv_sec + 1e-6 * u.ru_stime.tv_usec;
}
double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}
double env(const char* n, double d) { const char* s = std::getenv(n); return s ? std::atof(s) : d; }
}  // namespace

int main(int argc, char** argv) {
  const std::string name = argc > 1 ? argv[1] : "30-3";
  const long steps = argc > 2 ? std::atol(argv[2]) : 20000;
  const int repeats = argc > 3 ? std::atoi(argv[3]) : 3;
  struct C { const char* n; double md; long mn; double fd; long fn; };
  const C cases[] = {{"30-3", 0.030, 17, 0.003, 3290},  {"20-3", 0.020, 60, 0.003, 3290},
                     {"10-3", 0.010, 478, 0.003, 3290}, {"5-3", 0.005, 3820, 0.003, 3290},
                     {"30-6", 0.030, 17, 0.006, 411},   {"3-1.5", 0.003, 17684, 0.0015, 26320}};
  const C* c = nullptr;
  for (const auto& x : cases) if (name == x.n) c = &x;
  if (!c) { std::fprintf(stderr, "unknown case %s\n", name.c_str()); return 2; }
  Scene s = test::kotake_scene(c->md, c->mn, c->fd, c->fn);
  std::string offs;
  for (int a = 4; a < argc; ++a) {
    const std::string off = argv[a];
    if (off == "off=tangential") s.effects.tangential = false;
    else if (off == "off=rolling") s.effects.rolling = false;
    else if (off == "off=impact_log") s.effects.impact_log = false;
    else { std::fprintf(stderr, "unknown option %s\n", off.c_str()); return 2; }
    offs += " " + off;
  }
  Simulation sim(s, 1);  // prepared on 1 thread (robust on a loaded machine)
  const double t0 = wall_seconds();
  sim.insert_in_mill(1);
  sim.step(static_cast<long>(env("PREP_SETTLE", 0.3) / s.dt));
  sim.start_rotation(sim.time());
  sim.step(static_cast<long>(env("PREP_SPIN", 0.5) / s.dt));
  Spectrum spec;
  sim.init_spectrum(spec, 1);
  sim.begin_sampling(&spec, sim.time(), 1e9, false);
  std::printf("case %s%s: %zu particles, %ld steps per run, prep %.1f s wall, mean speed %.3f m/s\n",
              name.c_str(), offs.c_str(), sim.size(), steps, wall_seconds() - t0, sim.mean_speed());
  std::vector<double> w1, w2, c1, ratio;
  for (int r = 0; r < repeats; ++r) {
    double rate[3] = {0, 0, 0};
    for (int th : {1, 2}) {
      if (th == 2 && env("BENCH_ONE_THREAD", 0) != 0) continue;
      sim.set_threads(th);
      sim.step(1);  // rebuild for the new partition outside the timing
      const long rb0 = sim.rebuilds();
      const double a = wall_seconds(), ca = cpu_seconds();
      sim.step(steps);
      const double w = wall_seconds() - a, cw = cpu_seconds() - ca;
      rate[th] = static_cast<double>(steps) * sim.size() / w;
      const double per_cpu = static_cast<double>(steps) * sim.size() / cw;
      if (th == 1) { w1.push_back(rate[1]); c1.push_back(per_cpu); } else w2.push_back(rate[2]);
      std::printf("  repeat %d, %d thread%s: %7.3f M particle-steps/s wall (%.2f s), %7.3f M per CPU-s, %ld rebuilds\n",
                  r, th, th > 1 ? "s" : " ", rate[th] / 1e6, w, per_cpu / 1e6, sim.rebuilds() - rb0);
    }
    if (rate[2] > 0) ratio.push_back(rate[2] / rate[1]);
  }
  std::printf("median: 1 thread %.3f M/s (%.3f M per CPU-s), 2 threads %.3f M/s, speed-up %.2f\n",
              median(w1) / 1e6, median(c1) / 1e6, median(w2) / 1e6, median(ratio));
  return 0;
}
