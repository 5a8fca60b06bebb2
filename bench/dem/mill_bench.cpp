// Throughput of the DEM engine on a Kotake mill (science.md §5) from a steady state:
//   dem_mill_bench CASE STEPS THREADS [REPEATS] [effects-off...]
// CASE: 30-3 | 20-3 | 10-3 | 5-3 | 30-6 | 3-1.5. Prints particle-steps per second per
// repeat and the median. Effects named after the repeats are switched off for the timing
// (tangential, rolling, impact_log).
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "dem/run.hpp"
#include "tests/dem/dem_test_util.hpp"

using namespace millsim::dem;

int main(int argc, char** argv) {
  const std::string name = argc > 1 ? argv[1] : "30-3";
  const long steps = argc > 2 ? std::atol(argv[2]) : 20000;
  const int threads = argc > 3 ? std::atoi(argv[3]) : 1;
  const int repeats = argc > 4 ? std::atoi(argv[4]) : 3;
  struct C { const char* n; double md; long mn; double fd; long fn; };
  const C cases[] = {{"30-3", 0.030, 17, 0.003, 3290},  {"20-3", 0.020, 60, 0.003, 3290},
                     {"10-3", 0.010, 478, 0.003, 3290}, {"5-3", 0.005, 3820, 0.003, 3290},
                     {"30-6", 0.030, 17, 0.006, 411},   {"3-1.5", 0.003, 17684, 0.0015, 26320}};
  const C* c = nullptr;
  for (const auto& x : cases) if (name == x.n) c = &x;
  if (!c) { std::fprintf(stderr, "unknown case %s\n", name.c_str()); return 2; }
  Scene s = test::kotake_scene(c->md, c->mn, c->fd, c->fn);
  for (int a = 5; a < argc; ++a) {
    const std::string off = argv[a];
    if (off == "tangential") s.effects.tangential = false;
    else if (off == "rolling") s.effects.rolling = false;
    else if (off == "impact_log") s.effects.impact_log = false;
  }
  Simulation sim(s, threads);
  auto t0 = std::chrono::steady_clock::now();
  sim.insert_in_mill(1);
  sim.step(static_cast<long>((std::getenv("PREP_SETTLE") ? std::atof(std::getenv("PREP_SETTLE")) : 0.3) / s.dt));
  sim.start_rotation(sim.time());
  sim.step(static_cast<long>((std::getenv("PREP_SPIN") ? std::atof(std::getenv("PREP_SPIN")) : 0.5) / s.dt));
  Spectrum spec;
  sim.init_spectrum(spec, 1);
  sim.begin_sampling(&spec, sim.time(), 1e9, false);
  const double prep = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("case %s: %zu particles, threads %d, prep %.1f s, mean speed %.3f m/s\n", name.c_str(),
              sim.size(), threads, prep, sim.mean_speed());
  std::vector<double> rates;
  for (int r = 0; r < repeats; ++r) {
    const long rb0 = sim.rebuilds();
    auto a = std::chrono::steady_clock::now();
    sim.step(steps);
    const double w = std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
    rates.push_back(static_cast<double>(steps) * sim.size() / w);
    std::printf("  repeat %d: %.3f M particle-steps/s (%.2f s, %ld rebuilds)\n", r, rates.back() / 1e6,
                w, sim.rebuilds() - rb0);
  }
  std::sort(rates.begin(), rates.end());
  std::printf("median %.3f M particle-steps/s, logged contacts %lld\n", rates[rates.size() / 2] / 1e6,
              static_cast<long long>(sim.logged_contacts()));
  return 0;
}
