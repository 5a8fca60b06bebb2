#pragma once
// Scene procedures on top of dem::Simulation: the mill run (insert, settle, spin up to a
// steady state, sample with impact logging) and single-impact scenes. Plain values in and
// out; the apps layer writes them to files.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "dem/scene.hpp"
#include "dem/simulation.hpp"
#include "dem/spectrum.hpp"
#include "dem/state.hpp"

namespace millsim::dem {

// Energy ledger over an interval (science.md §3, issue 3): work done by the walls =
// dissipation (normal damping, tangential damping, Coulomb sliding, rolling) + change of the
// mechanical energy (kinetic + gravitational potential + elastic energy stored in contacts).
struct Ledger {
  double w_wall = 0, d_normal = 0, d_tangential = 0, d_sliding = 0, d_rolling = 0;
  MechanicalEnergy start, end;
  double dissipated() const { return d_normal + d_tangential + d_sliding + d_rolling; }
  double delta_mechanical() const { return end.total() - start.total(); }
  double residual() const { return w_wall - dissipated() - delta_mechanical(); }
  // |residual| relative to the largest of the input work and the dissipation.
  double relative_residual() const;
};
Ledger ledger_between(const EnergyTotals& a, const MechanicalEnergy& ma, const EnergyTotals& b,
                      const MechanicalEnergy& mb);

struct PhaseTiming {  // wall-clock seconds
  double insert = 0, settle = 0, spinup = 0, sample = 0;
};

struct RunResult {
  Spectrum spectrum;
  Ledger ledger;              // over the sampled time
  double power = 0;           // W, mean drum power draw over the sampled time
  double torque = 0;          // N m, mean motor torque about the drum axis
  double dt = 0;
  std::int64_t n_particles = 0;
  int threads = 1;
  bool settled = false, steady = false;
  double t_settled = 0, t_steady = 0, t_end = 0;  // simulated times, s
  double steady_speed = 0;    // m/s, mean particle speed of the last spin-up window
  std::vector<double> window_speed_time, window_speed;  // spin-up window means
  std::int64_t steps_settle = 0, steps_spinup = 0, steps_sample = 0, rebuilds = 0;
  PhaseTiming wall;
  double particle_steps_per_s = 0;   // sampling phase
  std::vector<double> raw_events;    // rows of kEventColumns (effect raw_events)
  std::int64_t n_events = 0, n_dropped_early = 0;
  double max_excursion = 0;          // m, 0: no particle centre ever left the vessel
};

// Where a mill run is, for a progress display (RunHooks::progress): passed between step
// chunks. Read only: the run does not depend on whether or how it is reported.
enum class RunPhase : int { Insert = 0, Settle = 1, Spinup = 2, Sample = 3 };
const char* run_phase_name(RunPhase p);  // "insert", "settle", "spin-up", "sample"
struct RunProgress {
  RunPhase phase = RunPhase::Insert;
  bool phase_done = false;   // the phase's last call: it has just ended
  bool up_to = false;        // t_total is the phase's maximum: settle and spin-up end early,
                             // once settled / steady (a spin-up window begun before the
                             // maximum is finished, so t_done may pass it by < one window)
  double t_done = 0;         // s simulated in the phase (settle: since t = 0)
  double t_total = 0;        // s: the phase's length (sample), its maximum (up_to), 0 (insert)
  double t_sim = 0;          // s, the simulation's clock
  std::int64_t steps = 0;    // steps done in the phase
  std::int64_t particles = 0;
  double wall = 0;           // wall-clock s spent in the phase so far (resumed: before it too)
  // Over the phase so far; 0 while unknown.
  double particle_steps_per_s() const {
    return wall > 0 ? static_cast<double>(steps) * static_cast<double>(particles) / wall : 0;
  }
};

struct RunHooks {
  // Called at the start of sampling and then every procedure.snapshot_interval (effect
  // snapshots), with the phase name.
  std::function<void(const Simulation&, const std::string&)> snapshot;
  // Progress: at the start of each phase, after every step chunk, and at its end
  // (phase_done). Cheap when unset (no call, no clock read, no allocation).
  std::function<void(const RunProgress&)> progress;
  // The rare events as text: "settled at t = ...", "steady at t = ...", "resumed at ...".
  std::function<void(const std::string&)> message;
  // Checkpoints and stops (issue 6; dem/state.hpp), all polled between step chunks:
  // should_checkpoint() true -> checkpoint(state) gets the full state at that chunk boundary;
  // stop_requested() true -> a final checkpoint(state), then RunStopped is thrown.
  std::function<bool()> should_checkpoint;
  std::function<void(const MillCheckpoint&)> checkpoint;
  std::function<bool()> stop_requested;
  // Numerical guards (Simulation::find_fault) once per step chunk; a fault throws
  // NumericalFault before any checkpoint of the bad state is taken.
  bool guards = true;
  FaultLimits limits;
};

// Whole mill procedure of science.md §5. resume: continue from a checkpoint taken by
// RunHooks::checkpoint for the same scene (bit-identical result, on any thread count).
RunResult run_mill(const Scene& scene, const RunHooks& hooks = {}, int threads = 0,
                   const MillCheckpoint* resume = nullptr);

// Single-impact scenes: bodies launched at t = 0 (after an optional settled bed).
struct ImpactBody {
  int species = 0;
  Vec3 x, v, w;
};
struct ImpactBed {
  int species = -1;          // -1: no bed
  std::int64_t count = 0;
  Vec3 lo, hi;               // insertion box
  double settle_time = 0.2;  // s, settled under gravity before the launch
};
struct ImpactSpec {
  std::vector<ImpactBody> bodies;
  ImpactBed bed;
  double end_time = 0.05;     // s after the launch, at most
  bool stop_on_separation = true;  // stop once every contact of the launched bodies ended
};
struct BodyState {
  int id = 0, species = 0;
  Vec3 x, v, w;
};
struct ImpactResult {
  std::vector<ContactEvent> events;  // every contact that ended after the launch
  std::vector<BodyState> bodies;     // launched bodies at the end
  std::vector<BodyState> bed;        // bed particles at the end
  std::vector<int> body_ids;
  double time = 0;                   // s after the launch
  std::int64_t steps = 0;
  double dt = 0;
};
ImpactResult run_impact(const Scene& scene, const ImpactSpec& spec, int threads = 1);

}  // namespace millsim::dem
