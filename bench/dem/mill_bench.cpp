// Throughput of the DEM engine on a Kotake mill (science.md §5) from a spun-up state:
//   dem_mill_bench CASE STEPS REPEATS [off=EFFECT ...] [on=friction_log] [zero=EFFECT ...] [balance=measured|work] [skin=M[,M...]] [threads=N[,N...]]
//                  [integration=portable|avx2|avx512] [prefetch=auto|on|off] [law=NAME] [yield=PA]
// CASE: 30-3 | 20-3 | 10-3 | 5-3 | 30-6 | 3-1.5 | 3-1.5q (3-1.5 in a quarter of the drum's length). One simulation is prepared (insert, settle
// PREP_SETTLE s, rotate PREP_SPIN s; defaults 0.3 and 0.5) and its state exported; every
// timed block then starts from that same state (import_state), so repeats, thread counts,
// skins and effect settings all time the same stretch of the same bed. law=: the normal contact
// law of the timed blocks (the state is prepared with the viscous law), yield=: its yield
// pressure (thornton_ning). Order: for each
// repeat, for each skin, for each thread count (default 1,2). Impact logging is on unless
// off=impact_log. zero=rolling | zero=tangential: the effect stays on, with its coefficient
// (every pair's rolling or sliding friction) set to 0, so the bed moves as with off=EFFECT
// (the same trajectory; the "motion digest" line shows it) while the kernel still does the
// effect's work: off against zero prices that work alone, where off against on also
// prices the other bed it makes. integration=: the step loop's integration kernel (default: the widest the
// CPU has; Simulation::set_integration_kernel). prefetch=: the pair loop's stream prefetch
// (default auto: on from Simulation::kPrefetchStreamMin particles). BENCH_ONE_THREAD=1 is threads=1.
// PREP_CACHE=FILE keeps the prepared state in FILE (an HDF5 checkpoint, apps/checkpoint.hpp):
// written after preparing, read instead of preparing when it exists for the same case and
// prep times (for profiling sessions). PREP_THREADS=N prepares on N threads (default 1; a
// large bed's steady state, e.g. 3-1.5 after 1.5 s of rotation, then takes half the time).
// Before each block, the round trip of a cache line between the first two CPUs the process
// may run on (bench/dem/round_trip.hpp, 20,000 round trips, outside the timing): the price of
// the lines that cross between the threads, which moves with the host's placement of the VM's
// vCPUs and with it the 2-thread speed-up of the small beds.
// Prints particle-steps per second per block (wall clock, and per CPU second), the phase
// profile of the block (Simulation::phase_times, thread 0 and the slowest thread), the
// medians per configuration and the 2-thread speed-up (median of the per-repeat ratios), and
// the process's peak RSS at the end.
#include <omp.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "apps/checkpoint.hpp"
#include "bench/dem/round_trip.hpp"
#include "dem/run.hpp"
#include "tests/dem/dem_test_util.hpp"

using namespace millsim::dem;

namespace {
double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + 1e-6 * u.ru_utime.tv_usec + u.ru_stime.tv_sec + 1e-6 * u.ru_stime.tv_usec;
}
double peak_rss_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;  // Linux: KiB
}
double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}
// FNV-1a over the bytes of the positions, velocities and spins: equal digests, the same
// trajectory (the bits of the motion). Read in place: a copy of the state would add to the
// peak RSS that the benchmark reports.
unsigned long long motion_digest(const Simulation& sim) {
  unsigned long long h = 1469598103934665603ull;
  for (const auto* a : {&sim.positions(), &sim.velocities(), &sim.angular_velocities()}) {
    const auto* b = reinterpret_cast<const unsigned char*>(a->data());
    for (std::size_t k = 0; k < a->size() * sizeof(Vec3); ++k) h = (h ^ b[k]) * 1099511628211ull;
  }
  return h;
}
double env(const char* n, double d) { const char* s = std::getenv(n); return s ? std::atof(s) : d; }
std::vector<double> list_of(const std::string& s) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) v.push_back(std::atof(item.c_str()));
  return v;
}
}  // namespace

int main(int argc, char** argv) {
  const std::string name = argc > 1 ? argv[1] : "30-3";
  const long steps = argc > 2 ? std::atol(argv[2]) : 20000;
  const int repeats = argc > 3 ? std::atoi(argv[3]) : 3;
  // length: share of the Kotake drum's length (3-1.5q: a quarter of 3-1.5, the same bed in a
  // drum of the same radius, a quarter of the particles: cost per particle-step against N at
  // an equal bed, issue 4).
  struct C { const char* n; double md; long mn; double fd; long fn; double length = 1.0; };
  const C cases[] = {{"30-3", 0.030, 17, 0.003, 3290},  {"20-3", 0.020, 60, 0.003, 3290},
                     {"10-3", 0.010, 478, 0.003, 3290}, {"5-3", 0.005, 3820, 0.003, 3290},
                     {"30-6", 0.030, 17, 0.006, 411},   {"3-1.5", 0.003, 17684, 0.0015, 26320},
                     {"3-1.5q", 0.003, 4421, 0.0015, 6580, 0.25}};
  const C* c = nullptr;
  for (const auto& x : cases) if (name == x.n) c = &x;
  if (!c) { std::fprintf(stderr, "unknown case %s\n", name.c_str()); return 2; }
  Scene base_scene = test::kotake_scene(c->md, c->mn, c->fd, c->fn);
  base_scene.mill.length *= c->length;
  Scene s = base_scene;
  std::string offs;
  std::vector<double> skins{0.0};  // 0: the scene's default rule
  std::vector<double> threads{1, 2};
  if (env("BENCH_ONE_THREAD", 0) != 0) threads = {1};
  using Kernel = Simulation::IntegrationKernel;
  std::optional<Kernel> kernel;  // unset: the Simulation's default (the widest the CPU has)
  auto prefetch = Simulation::PrefetchStream::Auto;
  for (int a = 4; a < argc; ++a) {
    const std::string off = argv[a];
    if (off.rfind("integration=", 0) == 0) {
      const std::string k = off.substr(12);
      if (k == "portable") kernel = Kernel::Portable;
      else if (k == "avx2") kernel = Kernel::Avx2;
      else if (k == "avx512") kernel = Kernel::Avx512;
      else {
        std::fprintf(stderr, "unknown integration kernel %s (portable, avx2, avx512)\n", k.c_str());
        return 2;
      }
      offs += " " + off;
      continue;
    }
    if (off.rfind("prefetch=", 0) == 0) {
      const std::string k = off.substr(9);
      if (k == "on") prefetch = Simulation::PrefetchStream::On;
      else if (k == "off") prefetch = Simulation::PrefetchStream::Off;
      else if (k != "auto") {
        std::fprintf(stderr, "unknown prefetch setting %s (auto, on, off)\n", k.c_str());
        return 2;
      }
      offs += " " + off;
      continue;
    }
    if (off.rfind("law=", 0) == 0) {  // the normal contact law of the timed blocks (dem/contact_laws.hpp)
      s.normal_law = law_index(off.substr(4));
      if (s.normal_law < 0) { std::fprintf(stderr, "unknown normal law %s\n", off.c_str()); return 2; }
      offs += " " + off;
      continue;
    }
    if (off.rfind("yield=", 0) == 0) {  // thornton_ning's yield pressure, Pa
      s.yield_pressure = std::atof(off.c_str() + 6);
      offs += " " + off;
      continue;
    }
    if (off == "off=tangential") s.effects.tangential = false;
    else if (off == "off=rolling") s.effects.rolling = false;
    else if (off == "off=impact_log") s.effects.impact_log = false;
    else if (off == "on=friction_log") s.effects.friction_log = true;  // the log's sliding and rolling channels
    else if (off == "zero=rolling") { for (auto& in : s.interactions) in.rolling_friction = 0; }
    else if (off == "zero=tangential") { for (auto& in : s.interactions) in.sliding_friction = 0; }
    else if (off == "balance=measured") s.balance = Balance::Measured;
    else if (off == "balance=work") s.balance = Balance::Work;
    else if (off.rfind("skin=", 0) == 0) { skins = list_of(off.substr(5)); continue; }
    else if (off.rfind("threads=", 0) == 0) { threads = list_of(off.substr(8)); continue; }
    else { std::fprintf(stderr, "unknown option %s\n", off.c_str()); return 2; }
    offs += " " + off;
  }
  // Prepared with every effect on (the state then holds the impact-log history a logging
  // kernel reads), on 1 thread (or PREP_THREADS).
  SimulationState prepared;
  Spectrum spec;
  std::size_t np = 0;
  double prep_speed = 0;
  const double t0 = wall_seconds();
  const char* cache = std::getenv("PREP_CACHE");
  const int prep_threads = static_cast<int>(env("PREP_THREADS", 1));
  const std::string cache_key = "mill_bench " + name + " settle " + std::to_string(env("PREP_SETTLE", 0.3)) +
                                " spin " + std::to_string(env("PREP_SPIN", 0.5)) +
                                (prep_threads > 1 ? " threads " + std::to_string(prep_threads) : "");
  bool loaded = false;
  std::FILE* cf = cache ? std::fopen(cache, "rb") : nullptr;
  if (cf) {
    std::fclose(cf);
    MillCheckpoint ck = millsim::app::read_checkpoint(cache, cache_key);
    prepared = std::move(ck.sim);
    spec = std::move(ck.progress.spectrum);
    Simulation sim(base_scene, 1);
    sim.import_state(prepared, &spec);
    np = sim.size();
    prep_speed = sim.mean_speed();
    loaded = true;
  }
  if (!loaded) {
    Simulation sim(base_scene, prep_threads);
    sim.insert_in_mill(1);
    sim.step(static_cast<long>(env("PREP_SETTLE", 0.3) / base_scene.dt));
    sim.start_rotation(sim.time());
    sim.step(static_cast<long>(env("PREP_SPIN", 0.5) / base_scene.dt));
    sim.init_spectrum(spec, 1);
    sim.begin_sampling(&spec, sim.time(), 1e9, false);
    sim.export_state(prepared);
    np = sim.size();
    prep_speed = sim.mean_speed();
    if (cache) {
      MillCheckpoint ck;
      ck.sim = prepared;
      ck.progress.spectrum = spec;
      ck.progress.n_particles = static_cast<std::int64_t>(np);
      millsim::app::write_checkpoint(cache, ck, cache_key);
    }
  }
  std::printf("case %s%s: %zu particles, %ld steps per block, prep %.1f s wall, mean speed %.3f m/s, "
              "default skin %.3g m\n",
              name.c_str(), offs.c_str(), np, steps, wall_seconds() - t0, prep_speed,
              base_scene.skin_distance());
  struct Key { double skin; int th; bool operator<(const Key& o) const { return skin != o.skin ? skin < o.skin : th < o.th; } };
  std::map<Key, std::vector<double>> wall, cpu;
  std::map<double, std::vector<double>> ratio;
  std::vector<int> cpus;  // the CPUs this process may run on (for the round trip)
  {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof set, &set) == 0)
      for (int q = 0; q < CPU_SETSIZE && cpus.size() < 2; ++q)
        if (CPU_ISSET(q, &set)) cpus.push_back(q);
  }
  for (int r = 0; r < repeats; ++r)
    for (const double skin : skins) {
      double rate1 = 0;
      for (const double thd : threads) {
        const int th = static_cast<int>(thd);
        Scene sc = s;
        if (skin > 0) sc.skin = skin;
        Simulation sim(sc, th);
        Spectrum sp = spec;
        sim.import_state(prepared, &sp);
        if (kernel) {
          sim.set_integration_kernel(*kernel);
          if (sim.integration_kernel() != *kernel) {
            std::fprintf(stderr, "this CPU has not the integration kernel asked for\n");
            return 2;
          }
        }
        sim.set_prefetch_stream(prefetch);
        sim.request_rebuild();  // the list is rebuilt with this scene's skin, partitioned for th
        sim.step(1);          // ... outside the timing
        const double rt = cpus.size() >= 2 ? millsim::bench::round_trip_ns(cpus[0], cpus[1], 20000) : -1;
        sim.reset_phase_times();
        const long rb0 = sim.rebuilds();
        // Stepped to the engine's own region boundaries (every 1000 absolute steps, where
        // Simulation::step cuts a long call anyway, so the trajectory is the one a single call
        // gives: a cut elsewhere rounds the time and the drum angle otherwise), the touching
        // contacts counted at each (a scan of the list, ~1e-3 of a region's time): their mean
        // over the block is what the pair loop's time a contact divides by.
        double contacts_sum = 0;
        long chunks = 0;
        const double a = wall_seconds(), ca = cpu_seconds();
        for (long done = 0; done < steps;) {
          const long to_boundary = 1000 - static_cast<long>(sim.steps_done() % 1000);
          const long m = std::min<long>(to_boundary, steps - done);
          sim.step(m);
          done += m;
          contacts_sum += static_cast<double>(sim.touching_contacts());
          ++chunks;
        }
        const double w = wall_seconds() - a, cw = cpu_seconds() - ca;
        const double contacts_mean = chunks > 0 ? contacts_sum / static_cast<double>(chunks) : 0.0;
        const double rate = static_cast<double>(steps) * np / w;
        const double per_cpu = static_cast<double>(steps) * np / cw;
        wall[{skin, th}].push_back(rate);
        cpu[{skin, th}].push_back(per_cpu);
        if (th == 1) rate1 = rate;
        else if (th == 2 && rate1 > 0) ratio[skin].push_back(rate / rate1);
        std::printf("  repeat %d, skin %.3g mm, %d thread%s: %7.3f M particle-steps/s wall (%.2f s), "
                    "%7.3f M per CPU-s, %ld rebuilds, %zu contacts now, %zu list entries\n",
                    r, 1e3 * sim.scene().skin_distance(), th, th > 1 ? "s" : " ", rate / 1e6, w,
                    per_cpu / 1e6, sim.rebuilds() - rb0, sim.touching_contacts(), sim.list_entries());
        std::printf("    motion digest %016llx\n", motion_digest(sim));
        if (rt > 0) std::printf("    round trip between CPUs %d and %d before the block: %.1f ns\n", cpus[0], cpus[1], rt);
        if (th > 1) {
          std::printf("    partition: rows");
          for (const int v : sim.row_split()) std::printf(" %d", v);
          std::printf(", particles");
          for (const int v : sim.particle_split()) std::printf(" %d", v);
          std::printf("\n");
        }
        const auto& ph = sim.phase_times();
        if (th == 1 && contacts_mean > 0)
          std::printf("    pair loop %.1f ns a touching contact (thread 0's pair time / steps / mean touching contacts %.0f)\n",
                      1e9 * ph[0].pairs / (static_cast<double>(steps) * contacts_mean), contacts_mean);
        for (int q = 0; q < static_cast<int>(ph.size()); ++q) {
          const PhaseTimes& p = ph[q];
          const double tot = p.total() > 0 ? p.total() : 1;
          std::printf("    thread %d: pairs %4.1f %%  walls %4.1f %%  integrate %4.1f %%  rebuild %4.1f %%  "
                      "reduce %4.1f %%  wait %4.1f %%  events %4.1f %%  (%.2f s)\n",
                      q, 100 * p.pairs / tot, 100 * p.walls / tot, 100 * p.integrate / tot,
                      100 * p.rebuild / tot, 100 * p.reduce / tot, 100 * p.wait / tot,
                      100 * p.events / tot, p.total());
        }
      }
    }
  for (const auto& [k, v] : wall)
    std::printf("median: skin %.3g mm, %d thread%s: %.3f M/s wall (%.3f M per CPU-s), n=%zu\n",
                1e3 * (k.skin > 0 ? k.skin : base_scene.skin_distance()), k.th, k.th > 1 ? "s" : "",
                median(v) / 1e6, median(cpu[k]) / 1e6, v.size());
  for (const auto& [skin, v] : ratio)
    std::printf("median 2-thread speed-up, skin %.3g mm: %.2f\n",
                1e3 * (skin > 0 ? skin : base_scene.skin_distance()), median(v));
  std::printf("peak RSS %.1f MiB (%.2f KiB per particle)\n", peak_rss_mib(), peak_rss_mib() * 1024 / np);
  return 0;
}
