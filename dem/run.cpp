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

const char* run_phase_name(RunPhase p) {
  switch (p) {
    case RunPhase::Insert: return "insert";
    case RunPhase::Settle: return "settle";
    case RunPhase::Spinup: return "spin-up";
    case RunPhase::Sample: return "sample";
  }
  return "?";
}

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

// The procedure is a resumable state machine (MillProgress, dem/state.hpp): every loop
// position lives in P, and between step chunks the guards run and a checkpoint may be taken,
// so a run resumed from a checkpoint replays the same chunk boundaries (bit-identical).
RunResult run_mill(const Scene& scene, const RunHooks& hooks, int threads, const MillCheckpoint* resume) {
  if (!scene.mill.enabled) throw SceneError("mill", "a mill run needs [dem.mill]");
  RunResult res;
  Simulation sim(scene, threads);
  res.threads = sim.threads();
  res.dt = sim.dt();
  const auto& pr = scene.procedure;
  auto say = [&](const std::string& s) { if (hooks.message) hooks.message(s); };

  MillProgress P;
  double tw = now();
  // Progress between chunks (read only; nothing of it enters P or the simulation).
  // wall: the phase's wall-clock time accounted in P, plus the time since the last tick.
  auto report = [&](RunPhase ph, double t_done, double t_total, bool up_to, bool done, double wall) {
    if (!hooks.progress) return;
    RunProgress g;
    g.phase = ph;
    g.phase_done = done;
    g.up_to = up_to;
    g.t_done = t_done;
    g.t_total = t_total;
    g.t_sim = sim.time();
    g.steps = sim.steps_done() - P.s0;
    g.particles = static_cast<std::int64_t>(sim.size());
    g.wall = wall + (now() - tw);
    hooks.progress(g);
  };
  if (resume != nullptr) {
    P = resume->progress;
    sim.import_state(resume->sim, P.phase == MillPhase::Sample ? &P.spectrum : nullptr);
    say("resumed at t = " + std::to_string(sim.time()) + " s (step " + std::to_string(sim.steps_done()) + ")");
  } else {
    report(RunPhase::Insert, 0, 0, false, false, 0);
    sim.insert_in_mill(scene.seed);
    P.n_particles = static_cast<std::int64_t>(sim.size());
    P.wall_insert = now() - tw;
    tw = now();
    P.s0 = sim.steps_done();
    report(RunPhase::Insert, 0, 0, false, true, P.wall_insert);
  }
  // Wall-clock time of the current phase so far.
  auto tick = [&]() {
    const double t1 = now();
    double& w = P.phase == MillPhase::Settle ? P.wall_settle
                : P.phase == MillPhase::Spinup ? P.wall_spinup : P.wall_sample;
    w += t1 - tw;
    tw = t1;
  };
  // Between step chunks: guards, then a checkpoint if asked for (or stopping), then stop.
  auto boundary = [&]() {
    if (hooks.guards) {
      Fault f;
      if (sim.find_fault(hooks.limits, f)) throw NumericalFault(f);
    }
    const bool stop = hooks.stop_requested && hooks.stop_requested();
    if (hooks.checkpoint && (stop || (hooks.should_checkpoint && hooks.should_checkpoint()))) {
      tick();
      MillCheckpoint c;
      sim.export_state(c.sim);
      c.progress = P;
      hooks.checkpoint(c);
    }
    if (stop) throw RunStopped("stopped on request", sim.time(), sim.steps_done());
  };

  // Settle at rest (no rotation).
  const std::int64_t chunk = steps_for(0.01, sim.dt());
  if (P.phase == MillPhase::Settle) {
    auto report_settle = [&](bool done) {
      report(RunPhase::Settle, sim.time(), pr.settle_max_time, true, done, P.wall_settle);
    };
    report_settle(false);
    while (sim.time() < pr.settle_max_time) {
      sim.step(chunk);
      if (sim.time() >= 0.05 && sim.mean_speed() < pr.settle_speed) { P.settled = true; break; }
      boundary();
      report_settle(false);
    }
    P.t_settled = sim.time();
    P.steps_settle = sim.steps_done() - P.s0;
    tick();
    report_settle(true);
    say((P.settled ? "settled at t = " : "not settled by t = ") + std::to_string(sim.time()) + " s");
    P.phase = MillPhase::Spinup;
    P.s0 = sim.steps_done();
    P.trot = sim.time();
    sim.start_rotation(P.trot);
    P.prev = -1;
    P.win_sum = 0;
    P.win_n = P.win_k = 0;
  }

  // Spin up to a steady state: windowed mean particle speed, consecutive windows within the
  // relative tolerance, after the start-up ramp.
  if (P.phase == MillPhase::Spinup) {
    const std::int64_t wsteps = steps_for(pr.steady_window, sim.dt());
    const std::int64_t every = std::max<std::int64_t>(1, wsteps / 50);
    auto report_spinup = [&](bool done) {
      report(RunPhase::Spinup, sim.time() - P.trot, pr.spinup_max_time, true, done, P.wall_spinup);
    };
    report_spinup(false);
    // A window started before a checkpoint is finished after it (the time test is made at
    // the start of a window only).
    while (P.win_k > 0 || sim.time() - P.trot < pr.spinup_max_time) {
      while (P.win_k < wsteps) {
        const std::int64_t n = std::min(every, wsteps - P.win_k);
        sim.step(n);
        P.win_sum += sim.mean_speed();
        ++P.win_n;
        P.win_k += n;
        if (P.win_k < wsteps) {
          boundary();
          report_spinup(false);
        }
      }
      const double m = P.win_sum / static_cast<double>(P.win_n);
      P.win_sum = 0;
      P.win_n = P.win_k = 0;
      P.window_speed_time.push_back(sim.time());
      P.window_speed.push_back(m);
      P.steady_speed = m;
      const bool ramp_done = sim.time() - P.trot >= scene.mill.ramp_time + pr.steady_window;
      if (ramp_done && P.prev > 0 && std::fabs(m - P.prev) <= pr.steady_tolerance * m) {
        P.steady = true;
        break;
      }
      P.prev = m;
      boundary();
      report_spinup(false);
    }
    P.t_steady = sim.time();
    P.steps_spinup = sim.steps_done() - P.s0;
    tick();
    report_spinup(true);
    say((P.steady ? "steady at t = " : "not steady by t = ") + std::to_string(sim.time()) + " s, mean speed " + std::to_string(P.steady_speed) + " m/s");
    P.phase = MillPhase::Sample;
    P.s0 = sim.steps_done();
    sim.init_spectrum(P.spectrum, pr.windows);
    const double wl = pr.sample_time / pr.windows;
    for (int w = 0; w < pr.windows; ++w) P.spectrum.window_time[w] = wl;
    P.ts = sim.time();
    sim.begin_sampling(&P.spectrum, P.ts, wl > 0 ? wl : 1.0, scene.effects.raw_events);
    const EnergyTotals ea = sim.energy();
    const MechanicalEnergy ma = sim.mechanical_energy();
    P.ea_w_wall = ea.w_wall;
    P.ea_d_normal = ea.d_normal;
    P.ea_d_tangential = ea.d_tangential;
    P.ea_d_sliding = ea.d_sliding;
    P.ea_d_rolling = ea.d_rolling;
    P.ma_kinetic = ma.kinetic;
    P.ma_potential = ma.potential;
    P.ma_elastic = ma.elastic;
    P.tq0 = sim.torque_integral();
    P.done = 0;
    P.next_snap = -1;
  }

  // Sample.
  const bool snaps = scene.effects.snapshots && pr.snapshot_interval > 0 && hooks.snapshot;
  const std::int64_t total = pr.sample_time > 0 ? steps_for(pr.sample_time, sim.dt()) : 0;
  const std::int64_t snap_steps = snaps ? steps_for(pr.snapshot_interval, sim.dt()) : total;
  const std::int64_t pchunk = std::max<std::int64_t>(1, std::min(snap_steps, steps_for(0.1, sim.dt())));
  auto report_sample = [&](bool done) {
    report(RunPhase::Sample, sim.time() - P.ts, pr.sample_time, false, done, P.wall_sample);
  };
  if (P.next_snap < 0) {  // start of sampling (not a resumed one)
    if (snaps) hooks.snapshot(sim, "sample");
    P.next_snap = snap_steps;
  }
  report_sample(false);
  while (P.done < total) {
    const std::int64_t n = std::min(pchunk, total - P.done);
    sim.step(n);
    P.done += n;
    if (snaps && P.done >= P.next_snap) { hooks.snapshot(sim, "sample"); P.next_snap += snap_steps; }
    if (P.done < total) {
      boundary();
      report_sample(false);
    }
  }
  sim.flush_open_contacts();
  sim.end_sampling();
  const EnergyTotals ea{P.ea_w_wall, P.ea_d_normal, P.ea_d_tangential, P.ea_d_sliding, P.ea_d_rolling};
  const MechanicalEnergy ma{P.ma_kinetic, P.ma_potential, P.ma_elastic};
  res.ledger = ledger_between(ea, ma, sim.energy(), sim.mechanical_energy());
  res.steps_sample = sim.steps_done() - P.s0;
  tick();
  report_sample(true);
  const double tsamp = sim.time() - P.ts;
  if (tsamp > 0) {
    res.power = res.ledger.w_wall / tsamp;
    res.torque = (sim.torque_integral() - P.tq0) / tsamp;
  }
  res.spectrum = std::move(P.spectrum);
  res.n_particles = P.n_particles;
  res.settled = P.settled;
  res.steady = P.steady;
  res.t_settled = P.t_settled;
  res.t_steady = P.t_steady;
  res.steady_speed = P.steady_speed;
  res.window_speed_time = std::move(P.window_speed_time);
  res.window_speed = std::move(P.window_speed);
  res.steps_settle = P.steps_settle;
  res.steps_spinup = P.steps_spinup;
  res.wall = PhaseTiming{P.wall_insert, P.wall_settle, P.wall_spinup, P.wall_sample};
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
