#include "dem/run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

namespace millsim::dem {

namespace {
double now() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}
std::int64_t steps_for(double time, double dt) {
  return std::max<std::int64_t>(1, static_cast<std::int64_t>(std::llround(time / dt)));
}
}  // namespace

double Ledger::relative_residual() const {
  const double scale = std::max({std::fabs(w_wall), dissipated(), 1e-300});
  return std::fabs(residual()) / scale;
}

Ledger ledger_between(const EnergyTotals& a, const MechanicalEnergy& ma, const EnergyTotals& b,
                      const MechanicalEnergy& mb) {
  Ledger l;
  l.w_wall = b.w_wall - a.w_wall;
  l.d_normal = b.d_normal - a.d_normal;
  l.d_tangential = b.d_tangential - a.d_tangential;
  l.d_sliding = b.d_sliding - a.d_sliding;
  l.d_rolling = b.d_rolling - a.d_rolling;
  l.start = ma;
  l.end = mb;
  return l;
}

RunResult run_mill(const Scene& scene, const RunHooks& hooks, int threads) {
  if (!scene.mill.enabled) throw SceneError("mill", "a mill run needs [dem.mill]");
  RunResult res;
  Simulation sim(scene, threads);
  res.threads = sim.threads();
  res.dt = sim.dt();
  const auto& pr = scene.procedure;
  auto say = [&](const std::string& s) { if (hooks.progress) hooks.progress(s); };

  double t0 = now();
  sim.insert_in_mill(scene.seed);
  res.n_particles = static_cast<std::int64_t>(sim.size());
  res.wall.insert = now() - t0;

  // Settle at rest (no rotation).
  t0 = now();
  const std::int64_t chunk = steps_for(0.01, sim.dt());
  std::int64_t s0 = sim.steps_done();
  while (sim.time() < pr.settle_max_time) {
    sim.step(chunk);
    if (sim.time() >= 0.05 && sim.mean_speed() < pr.settle_speed) { res.settled = true; break; }
  }
  res.t_settled = sim.time();
  res.steps_settle = sim.steps_done() - s0;
  res.wall.settle = now() - t0;
  say("settled at t = " + std::to_string(sim.time()) + " s");

  // Spin up to a steady state: windowed mean particle speed, consecutive windows within the
  // relative tolerance, after the start-up ramp.
  t0 = now();
  s0 = sim.steps_done();
  const double trot = sim.time();
  sim.start_rotation(trot);
  const std::int64_t wsteps = steps_for(pr.steady_window, sim.dt());
  const std::int64_t every = std::max<std::int64_t>(1, wsteps / 50);
  double prev = -1;
  while (sim.time() - trot < pr.spinup_max_time) {
    double sum = 0;
    int n = 0;
    for (std::int64_t k = 0; k < wsteps; k += every) {
      sim.step(std::min(every, wsteps - k));
      sum += sim.mean_speed();
      ++n;
    }
    const double m = sum / n;
    res.window_speed_time.push_back(sim.time());
    res.window_speed.push_back(m);
    res.steady_speed = m;
    const bool ramp_done = sim.time() - trot >= scene.mill.ramp_time + pr.steady_window;
    if (ramp_done && prev > 0 && std::fabs(m - prev) <= pr.steady_tolerance * m) {
      res.steady = true;
      break;
    }
    prev = m;
  }
  res.t_steady = sim.time();
  res.steps_spinup = sim.steps_done() - s0;
  res.wall.spinup = now() - t0;
  say("steady at t = " + std::to_string(sim.time()) + " s, mean speed " + std::to_string(res.steady_speed) + " m/s");

  // Sample.
  t0 = now();
  s0 = sim.steps_done();
  sim.init_spectrum(res.spectrum, pr.windows);
  const double wl = pr.sample_time / pr.windows;
  for (int w = 0; w < pr.windows; ++w) res.spectrum.window_time[w] = wl;
  const double ts = sim.time();
  sim.begin_sampling(&res.spectrum, ts, wl > 0 ? wl : 1.0, scene.effects.raw_events);
  const EnergyTotals ea = sim.energy();
  const MechanicalEnergy ma = sim.mechanical_energy();
  const double tq0 = sim.torque_integral();
  const bool snaps = scene.effects.snapshots && pr.snapshot_interval > 0 && hooks.snapshot;
  if (snaps) hooks.snapshot(sim, "sample");
  const std::int64_t total = pr.sample_time > 0 ? steps_for(pr.sample_time, sim.dt()) : 0;
  const std::int64_t snap_steps = snaps ? steps_for(pr.snapshot_interval, sim.dt()) : total;
  const std::int64_t pchunk = std::max<std::int64_t>(1, std::min(snap_steps, steps_for(0.1, sim.dt())));
  std::int64_t done = 0, next_snap = snap_steps;
  while (done < total) {
    const std::int64_t n = std::min(pchunk, total - done);
    sim.step(n);
    done += n;
    if (snaps && done >= next_snap) { hooks.snapshot(sim, "sample"); next_snap += snap_steps; }
    if (hooks.progress && done % steps_for(1.0, sim.dt()) < n) say("sampled " + std::to_string(sim.time() - ts) + " s");
  }
  sim.flush_open_contacts();
  sim.end_sampling();
  res.ledger = ledger_between(ea, ma, sim.energy(), sim.mechanical_energy());
  res.steps_sample = sim.steps_done() - s0;
  res.wall.sample = now() - t0;
  const double tsamp = sim.time() - ts;
  if (tsamp > 0) {
    res.power = res.ledger.w_wall / tsamp;
    res.torque = (sim.torque_integral() - tq0) / tsamp;
  }
  res.particle_steps_per_s = res.wall.sample > 0
      ? static_cast<double>(res.steps_sample) * static_cast<double>(sim.size()) / res.wall.sample : 0;
  res.t_end = sim.time();
  res.rebuilds = sim.rebuilds();
  res.raw_events = sim.raw_event_rows();
  res.n_events = sim.logged_contacts();
  res.n_dropped_early = sim.dropped_early_contacts();
  res.max_excursion = sim.max_excursion();
  return res;
}

ImpactResult run_impact(const Scene& scene0, const ImpactSpec& spec, int threads) {
  Scene scene = scene0;
  scene.log_all_contacts = true;
  Simulation sim(scene, threads);
  ImpactResult res;
  res.dt = sim.dt();
  std::vector<int> bed_ids;
  if (spec.bed.species >= 0 && spec.bed.count > 0) {
    sim.insert_in_box(spec.bed.species, spec.bed.count, spec.bed.lo, spec.bed.hi, scene.seed);
    for (std::size_t i = 0; i < sim.size(); ++i) bed_ids.push_back(static_cast<int>(i));
    sim.step(steps_for(spec.bed.settle_time, sim.dt()));
  }
  const double tl = sim.time();
  for (const auto& b : spec.bodies) res.body_ids.push_back(sim.add_particle(b.species, b.x, b.v, b.w));
  sim.set_collect_all(true);
  const std::int64_t chunk = 20;
  bool touched = false;
  const std::int64_t s0 = sim.steps_done();
  while (sim.time() - tl < spec.end_time) {
    sim.step(chunk);
    if (spec.stop_on_separation) {
      std::size_t open = 0;
      for (int id : res.body_ids) open += sim.touching_of(id);
      if (open > 0) touched = true;
      if (touched && open == 0) break;
    }
  }
  sim.flush_open_contacts();
  for (const auto& e : sim.events())
    if (e.t_end > tl) res.events.push_back(e);
  res.time = sim.time() - tl;
  res.steps = sim.steps_done() - s0;
  auto state = [&](int id) {
    const std::size_t i = sim.index_of(id);
    return BodyState{id, sim.species()[i], sim.positions()[i], sim.velocities()[i],
                     sim.angular_velocities()[i]};
  };
  for (int id : res.body_ids) res.bodies.push_back(state(id));
  for (int id : bed_ids) res.bed.push_back(state(id));
  return res;
}

}  // namespace millsim::dem
