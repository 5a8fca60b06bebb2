// The engine's pair loop (neighbour list, candidate pass, batched and vectorised contact
// step, history pools, per-row sums) against an independent brute-force reference: every
// pair of a dense, colliding cluster visited one at a time with the scalar contact law
// eval_contact (contact.hpp, Eqs. 8, 12, 15, 18), its own history map keyed by the pair of
// ids, its own pair parameters computed here from science.md §4, and its own velocity
// Verlet integration (the same scheme as the engine: half kick, drift, forces with the
// half-step velocities, half kick; rolling resistance type A, Eq. 15, as a torque opposing
// the particle's spin). The two differ only in the order of summation (round-off), so they
// must agree to round-off amplified by the collisions: positions to 1e-12 m, velocities to
// 1e-9 of the largest speed, energies to 1e-9 relative.
#include <gtest/gtest.h>

#include <type_traits>

#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "dem/contact.hpp"
#include "dem/simulation.hpp"

using namespace millsim::dem;

namespace {

// A scene of feed beads (material 0) and media (material 1) with one interaction for every
// pair of materials, the effects of the kernel tests on.
Scene two_species_scene(const Material& feed, const Material& media, const Interaction& in, double r_feed,
                        double r_media) {
  Scene s;
  s.materials.push_back(feed);
  s.materials.push_back(media);
  s.set_interaction(0, 0, in);
  s.set_interaction(0, 1, in);
  s.set_interaction(1, 1, in);
  s.species.push_back({"feed", 0, Role::Feed, r_feed, 0});
  s.species.push_back({"media", 1, Role::Media, r_media, 0});
  s.effects.tangential = s.effects.rolling = s.effects.impact_log = true;
  return s;
}

// science.md §4 (Eqs. 8, 12, 17) for bodies of materials ma, mb with reduced radius R* and
// reduced mass m*, and the paper's m_R (Eq. 17).
PairParams ref_params_star(const Material& ma, const Material& mb, double rstar, double mstar, double m_R,
                           const Interaction& in) {
  const double pi = std::numbers::pi;
  const double estar = 1.0 / ((1 - ma.poisson * ma.poisson) / (2 * ma.shear_modulus * (1 + ma.poisson)) +
                              (1 - mb.poisson * mb.poisson) / (2 * mb.shear_modulus * (1 + mb.poisson)));
  const double gstar = 1.0 / ((2 - ma.poisson) / ma.shear_modulus + (2 - mb.poisson) / mb.shear_modulus);
  const double le = std::log(in.restitution);
  const double beta = le / std::sqrt(le * le + pi * pi);
  PairParams p;
  p.kn = 4.0 / 3.0 * estar * std::sqrt(rstar);
  p.cn = -2.0 * std::sqrt(5.0 / 6.0) * beta * std::sqrt(2.0 * estar * std::sqrt(rstar) * mstar);
  p.kt = 8.0 * gstar * std::sqrt(rstar);
  p.ct = -2.0 * std::sqrt(5.0 / 6.0) * beta * std::sqrt(8.0 * gstar * std::sqrt(rstar) * mstar);
  p.mu_s = in.sliding_friction;
  p.mu_r = in.rolling_friction;
  p.m_R = m_R;
  return p;
}

// Spheres a, b.
PairParams ref_params(const Material& ma, const Material& mb, double ra, double rb, double mass_a,
                      double mass_b, const Interaction& in) {
  return ref_params_star(ma, mb, ra * rb / (ra + rb), mass_a * mass_b / (mass_a + mass_b),
                         2.0 * mass_a * mass_b / (mass_a + mass_b), in);
}

using RefHist = std::map<std::pair<int, int>, std::pair<ContactHist, LogHist>>;

// The references' pair forces: every pair once, by brute force, with eval_contact and a
// history keyed by the pair of ids; f, tq, roll are added to (rolling: sum of mu_r |F_n| R).
// Counts the contacts that start (started) and the sliding contact-steps (sliding).
template <class F>
void ref_pair_forces(const std::vector<Vec3>& x, const std::vector<Vec3>& v, const std::vector<Vec3>& w,
                     const std::vector<double>& r, const std::vector<int>& sp,
                     const std::vector<PairParams>& pp, int nsp, double dt, double t, RefHist& hist,
                     EnergyAcc& acc, std::vector<Vec3>& f, std::vector<Vec3>& tq, std::vector<double>& roll,
                     std::size_t& started, std::size_t& sliding) {
  const int N = static_cast<int>(x.size());
  for (int a = 0; a < N; ++a)
    for (int b = a + 1; b < N; ++b) {
      const Vec3 d = x[a] - x[b];
      const double r2 = dot(d, d), sr = r[a] + r[b];
      const auto key = std::make_pair(a, b);
      auto it = hist.find(key);
      if (r2 >= sr * sr) {
        if (it != hist.end()) {
          const Vec3 n = d * (1.0 / std::sqrt(r2));
          const Vec3 vrel = (v[a] - v[b]) - cross(r[a] * w[a] + r[b] * w[b], n);
          end_contact<F>(n, vrel, dt, it->second.first, &it->second.second, acc);
          hist.erase(it);
        }
        continue;
      }
      if (it == hist.end()) {
        it = hist.emplace(key, std::pair<ContactHist, LogHist>{}).first;
        ++started;
      }
      const double dist = std::sqrt(r2);
      const Vec3 n = d * (1.0 / dist);
      const Vec3 vrel = (v[a] - v[b]) - cross(r[a] * w[a] + r[b] * w[b], n);
      const PairParams& p = pp[sp[a] * nsp + sp[b]];
      const ContactOut o = eval_contact<F>(p, n, sr - dist, vrel, dt, t, it->second.first, &it->second.second, acc);
      if (std::fabs(dot(o.ft, o.ft) - p.mu_s * p.mu_s * o.fn * o.fn) < 1e-9 * o.fn * o.fn) ++sliding;
      f[a] += o.force;
      f[b] -= o.force;
      const Vec3 c = cross(n, o.ft);
      tq[a] -= r[a] * c;
      tq[b] -= r[b] * c;
      const double mr = p.mu_r * std::fabs(o.fn);
      roll[a] += mr * r[a];
      roll[b] += mr * r[b];
    }
}

// A reference's own copy of the engine's initial state (by id: positions, velocities, spins,
// radii, masses, inertias from the scene) and its own velocity Verlet (the engine's scheme:
// half kick, drift, forces with the half-step velocities, rolling torque, half kick; the
// rolling dissipation with the full-step spin).
struct RefBed {
  int N;
  std::vector<Vec3> x, v, w, f, tq, wh;
  std::vector<double> r, m, I, roll;
  std::vector<int> sp;
  double t = 0, d_rolling = 0;
  RefBed(const Simulation& sim, const Scene& s)
      : N(static_cast<int>(sim.size())), x(N), v(N), w(N), f(N), tq(N), wh(N), r(N), m(N), I(N), roll(N), sp(N) {
    for (int id = 0; id < N; ++id) {
      const std::size_t k = sim.index_of(id);
      x[id] = sim.positions()[k];
      v[id] = sim.velocities()[k];
      w[id] = sim.angular_velocities()[k];
      sp[id] = sim.species()[k];
      r[id] = s.species[sp[id]].radius;
      m[id] = 4.0 / 3.0 * std::numbers::pi * r[id] * r[id] * r[id] * s.materials[s.species[sp[id]].material].density;
      I[id] = 0.4 * m[id] * r[id] * r[id];
    }
  }
  // Rolling resistance type A (Eq. 15): torque sum(mu_r |F_n| R) opposing the spin.
  void rolling_torque() {
    for (int i = 0; i < N; ++i) {
      wh[i] = Vec3{};
      const double wn = norm(w[i]);
      if (roll[i] > 0 && wn > 0) {
        wh[i] = w[i] * (1.0 / wn);
        tq[i] -= roll[i] * wh[i];
      }
    }
  }
  // steps of dt; forces() adds to f, tq, roll (zeroed before) at time t; after() ends a step.
  template <class Forces, class After>
  void run(int steps, double dt, Forces&& forces, After&& after) {
    const double hdt = 0.5 * dt;
    auto eval = [&] {
      for (int i = 0; i < N; ++i) { f[i] = Vec3{}; tq[i] = Vec3{}; roll[i] = 0; }
      forces();
      rolling_torque();
    };
    eval();
    for (int n = 0; n < steps; ++n) {
      for (int i = 0; i < N; ++i) {
        v[i] += (hdt / m[i]) * f[i];
        w[i] += (hdt / I[i]) * tq[i];
        x[i] += dt * v[i];
      }
      t = (n + 1) * dt;
      eval();
      for (int i = 0; i < N; ++i) {
        v[i] += (hdt / m[i]) * f[i];
        w[i] += (hdt / I[i]) * tq[i];
        d_rolling += roll[i] * dot(wh[i], w[i]) * dt;
      }
      after();
    }
  }
};

// The engine's state and energies against a reference's: largest deviations by id, scales.
struct Compared {
  double max_dx = 0, max_dv = 0, max_dw = 0, vscale = 0, wscale = 0;
  EnergyTotals eng, ref;
};
void compare(const Simulation& sim, const RefBed& bed, const EnergyAcc& acc, Compared& out) {
  for (int id = 0; id < bed.N; ++id) {
    const std::size_t k = sim.index_of(id);
    out.max_dx = std::max(out.max_dx, norm(sim.positions()[k] - bed.x[id]));
    out.max_dv = std::max(out.max_dv, norm(sim.velocities()[k] - bed.v[id]));
    out.max_dw = std::max(out.max_dw, norm(sim.angular_velocities()[k] - bed.w[id]));
    out.vscale = std::max(out.vscale, norm(bed.v[id]));
    out.wscale = std::max(out.wscale, norm(bed.w[id]));
  }
  out.eng = sim.energy();
  out.ref.d_normal = acc.d_normal;
  out.ref.d_tangential = acc.d_tangential;
  out.ref.d_sliding = acc.d_sliding;
  out.ref.d_rolling = bed.d_rolling;
}

// Agreement to round-off amplified by the collisions: positions 1e-12 m, velocities and spins
// 1e-9 of the largest, every dissipation channel 1e-9 relative.
double rel(double a, double b) { return std::fabs(a - b) / std::max(std::fabs(b), 1e-300); }
void expect_agreement(const Compared& o) {
  EXPECT_LT(o.max_dx, 1e-12);
  EXPECT_LT(o.max_dv, 1e-9 * o.vscale);
  EXPECT_LT(o.max_dw, 1e-9 * o.wscale);
  EXPECT_LT(rel(o.eng.d_normal, o.ref.d_normal), 1e-9) << o.eng.d_normal << " vs " << o.ref.d_normal;
  EXPECT_LT(rel(o.eng.d_tangential, o.ref.d_tangential), 1e-9) << o.eng.d_tangential << " vs " << o.ref.d_tangential;
  EXPECT_LT(rel(o.eng.d_sliding, o.ref.d_sliding), 1e-9) << o.eng.d_sliding << " vs " << o.ref.d_sliding;
  EXPECT_LT(rel(o.eng.d_rolling, o.ref.d_rolling), 1e-9) << o.eng.d_rolling << " vs " << o.ref.d_rolling;
}

struct Outcome : Compared {
  std::size_t touching_eng = 0, touching_ref = 0, contacts_seen = 0, sliding_seen = 0;
  std::size_t partitions = 0;  // distinct row partitions seen (at the ends of 10-step chunks)
  std::vector<int> last_split;
  std::size_t beyond_yield = 0;  // thornton_ning: touching contacts at the end loaded past delta_y
};

// Law: the normal law of the engine and of the reference (the reference's constants are
// written here from science.md, not taken from the law's params()).
template <bool Clip, class Law = ViscousHertz>
Outcome run_cluster(int threads, int steps, Balance balance, const std::vector<double>& shares) {
  const Interaction in{0.7, 0.5, 0.02};
  // Feed beads of 1 mm and media of 2.5 mm radius (ratio 2.5: the list's large-particle rows).
  Scene s = two_species_scene({"glass", 1e7, 0.3, 2500}, {"alumina", 2e7, 0.25, 4000}, in, 0.001, 0.0025);
  s.balance = balance;
  s.effects.gravity = false;
  s.attraction = Clip ? Attraction::Clip : Attraction::Allow;
  s.normal_law = law_index(Law::name);
  s.yield_pressure = 1e6;  // thornton_ning: yield speed ~0.15 m/s, below the cluster's impacts
  s.dt = 2e-6;
  Simulation sim(s, threads);
  if (!shares.empty()) sim.set_fixed_shares(shares);
  const Vec3 lo{-0.009, -0.009, -0.009}, hi{0.009, 0.009, 0.009};
  sim.insert_in_box(1, 12, lo, hi, 7);
  sim.insert_in_box(0, 200, lo, hi, 11);
  const int N = static_cast<int>(sim.size());
  // Converging velocities with a random part, random spins: many contacts start, slide, end.
  std::mt19937_64 g(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int id = 0; id < N; ++id) {
    const Vec3 x = sim.position_of(id);
    sim.velocity_of(id) = -40.0 * x + 0.3 * Vec3{u(g), u(g), u(g)};
    sim.angular_velocity_of(id) = 300.0 * Vec3{u(g), u(g), u(g)};
  }
  // The reference's own copy of the initial state, by id.
  RefBed bed(sim, s);
  const auto &x = bed.x, &v = bed.v, &w = bed.w;
  const auto& r = bed.r;
  const auto& sp = bed.sp;
  std::vector<PairParams> pp(4);
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b) {
      const double ra = s.species[a].radius, rb = s.species[b].radius;
      const Material& ma = s.materials[s.species[a].material];
      const Material& mb = s.materials[s.species[b].material];
      pp[a * 2 + b] = ref_params(ma, mb, ra, rb, 4.0 / 3.0 * std::numbers::pi * ra * ra * ra * ma.density,
                                 4.0 / 3.0 * std::numbers::pi * rb * rb * rb * mb.density, in);
      // science.md §4b: Hertz loading (the same kn), delta_p = (1 - e^2) delta_max.
      if constexpr (std::is_same_v<Law, HysteresisHertz>) pp[a * 2 + b].cn = 1.0 - in.restitution * in.restitution;
      // Thornton & Ning: the viscous kn, cn; delta_y = R* (pi p_y / 2 E*)^2, kp = pi p_y R*.
      if constexpr (std::is_same_v<Law, ThorntonNing>) {
        const double estar = 1.0 / ((1 - ma.poisson * ma.poisson) / ma.youngs() + (1 - mb.poisson * mb.poisson) / mb.youngs());
        const double rstar = ra * rb / (ra + rb), q = std::numbers::pi * s.yield_pressure / (2.0 * estar);
        pp[a * 2 + b].c3 = rstar * q * q;
        pp[a * 2 + b].c4 = std::numbers::pi * s.yield_pressure * rstar;
      }
    }
  using F = Flags<true, true, true, Clip, Law>;
  RefHist hist;
  EnergyAcc acc;
  Outcome out;
  const double dt = s.dt;
  bed.run(
      steps, dt,
      [&] {
        ref_pair_forces<F>(x, v, w, r, sp, pp, 2, dt, bed.t, hist, acc, bed.f, bed.tq, bed.roll, out.contacts_seen,
                           out.sliding_seen);
      },
      [] {});
  // In chunks, noting the thread partitions the engine used.
  std::set<std::vector<int>> splits;
  for (int done = 0; done < steps; done += 10) {
    sim.step(std::min(10, steps - done));
    splits.insert(sim.row_split());
  }
  out.partitions = splits.size();
  out.last_split = sim.row_split();
  compare(sim, bed, acc, out);
  out.touching_eng = sim.touching_contacts();
  out.touching_ref = hist.size();
  for (const auto& [ids, hl] : hist)
    if (hl.first.touching && hl.first.dmax > pp[static_cast<std::size_t>(sp[ids.first]) * 2 + sp[ids.second]].c3 &&
        pp[static_cast<std::size_t>(sp[ids.first]) * 2 + sp[ids.second]].c3 > 0)
      ++out.beyond_yield;
  return out;
}

template <bool Clip, class Law = ViscousHertz>
void check(int threads, Balance balance = Balance::Work, const std::vector<double>& shares = {}) {
  const Outcome o = run_cluster<Clip, Law>(threads, 1500, balance, shares);
  SCOPED_TRACE(::testing::Message() << "threads " << threads << ", clip " << Clip << ", measured balance "
                                    << (balance == Balance::Measured) << ", fixed shares " << shares.size());
  // The cluster must exercise the kernel: contacts starting, ending and sliding.
  EXPECT_GT(o.contacts_seen, 300u);
  EXPECT_GT(o.sliding_seen, 100u);
  EXPECT_GT(o.touching_ref, 10u);
  std::printf("partitions %zu, contacts %zu, sliding steps %zu, touching at the end %zu; |dx| %.2e m, |dv| %.2e (of %.2e), |dw| %.2e (of %.2e); energies %.3e %.3e %.3e %.3e J\n", o.partitions, o.contacts_seen, o.sliding_seen, o.touching_ref, o.max_dx, o.max_dv, o.vscale, o.max_dw, o.wscale, o.ref.d_normal, o.ref.d_tangential, o.ref.d_sliding, o.ref.d_rolling);
  std::printf("  last row partition:");
  for (const int b : o.last_split) std::printf(" %d", b);
  std::printf("\n");
  // Fixed shares: the first thread's rows follow its share (within the granularity of rows).
  if (!shares.empty()) {
    const double n = o.last_split.back();
    EXPECT_LT(std::fabs(o.last_split[1] / n - shares[0]), 0.15) << "first thread's rows " << o.last_split[1];
  }
  EXPECT_EQ(o.touching_eng, o.touching_ref);
  if constexpr (std::is_same_v<Law, ThorntonNing>) {
    EXPECT_GT(o.beyond_yield, 0u) << "no contact reached the yield";
  }
  expect_agreement(o);
  EXPECT_GT(o.ref.d_normal, 0);
  EXPECT_GT(o.ref.d_sliding, 0);
  EXPECT_GT(o.ref.d_rolling, 0);
}

}  // namespace

TEST(Kernel, PairLoopEqualsBruteForceScalarKernel) {
  check<false>(1);
  check<false>(2);
}

// The hysteretic law (science.md §4b) through the batched pair loop equals the scalar
// eval_contact with the same law: delta_max carried across steps, rebuilds and thread
// partitions.
TEST(Kernel, PairLoopEqualsBruteForceHysteretic) {
  check<false, HysteresisHertz>(1);
  check<false, HysteresisHertz>(2);
}

// Thornton & Ning (extra constants c3, c4 gathered; the clipped variant too).
TEST(Kernel, PairLoopEqualsBruteForceThorntonNing) {
  check<false, ThorntonNing>(2);
  check<true, ThorntonNing>(1);
}

TEST(Kernel, PairLoopEqualsBruteForceScalarKernelClipped) {
  check<true>(1);
  check<true>(3);
}

// Balance::Measured moves the thread partition at every rebuild with the measured thread
// speeds (timing-dependent, so each run here takes other splits), and fixed skewed shares give
// partitions far from the equal split (a thread with a fifth of the work, or a tenth): the
// pair loop, its own/foreign force writes and the history carried across the partitions must
// still give the brute-force answer.
TEST(Kernel, PairLoopEqualsBruteForceWithMeasuredOrSkewedBalance) {
  check<false>(2, Balance::Measured);
  check<true>(3, Balance::Measured);
  check<false>(2, Balance::Work, {0.2, 0.8});
  check<true>(3, Balance::Work, {0.6, 0.1, 0.3});
}

// The mill's walls (shell and end caps; wall_forces_mill, the batched path of a mill without
// lifters) against a brute-force reference of their own: a small drum turning at a constant
// speed, particles thrown at the shell and the caps with random spins, gravity on. The
// reference computes each wall contact from its own geometry (the shell as the local tangent
// plane at the particle, R* = R of the particle, m* = its mass; science.md §4) with eval_contact,
// its own history per (particle, wall), the pairs by brute force as above, its own velocity
// Verlet, and its own wall work (trapezoid of F · v_wall) and drum torque integral. Agreement
// to round-off amplified by the collisions, as for the pair loop.
namespace {

// Sphere a against a wall of material mw (infinite radius and mass: R* = R_a, m* = m_a).
PairParams ref_wall_params(const Material& ma, const Material& mw, double ra, double mass_a,
                           const Interaction& in) {
  return ref_params_star(ma, mw, ra, mass_a, 2.0 * mass_a, in);
}

struct WallOutcome : Compared {
  double torque_eng = 0, torque_ref = 0;
  std::size_t wall_contacts = 0, wall_sliding = 0, wall_touching_max = 0, pair_contacts = 0;
};

template <class Law = ViscousHertz>
WallOutcome run_drum(int threads, int steps) {
  const Interaction in{0.7, 0.5, 0.02};
  Scene s = two_species_scene({"glass", 1e7, 0.3, 2500}, {"steel", 3e7, 0.28, 7800}, in, 0.001, 0.002);
  s.normal_law = law_index(Law::name);
  s.effects.gravity = true;
  s.mill.enabled = true;
  s.mill.radius = 0.012;
  s.mill.length = 0.01;
  s.mill.speed = 50.0;  // rad/s: the shell moves at 0.6 m/s
  s.mill.ramp_time = 0.0;
  s.mill.material = 1;
  s.dt = 2e-6;
  Simulation sim(s, threads);
  sim.insert_in_box(1, 6, Vec3{-0.008, -0.008, -0.0045}, Vec3{0.008, 0.008, 0.0045}, 3);
  sim.insert_in_box(0, 80, Vec3{-0.0085, -0.0085, -0.0045}, Vec3{0.0085, 0.0085, 0.0045}, 9);
  sim.start_rotation(0.0);
  const int N = static_cast<int>(sim.size());
  // Outward velocities (at the shell and the caps within a few hundred steps) with a random
  // part, random spins.
  std::mt19937_64 g(17);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int id = 0; id < N; ++id) {
    const Vec3 x = sim.position_of(id);
    sim.velocity_of(id) = 150.0 * x + 0.3 * Vec3{u(g), u(g), u(g)};
    sim.angular_velocity_of(id) = 300.0 * Vec3{u(g), u(g), u(g)};
  }
  RefBed bed(sim, s);
  const auto &x = bed.x, &v = bed.v, &w = bed.w;
  const auto &r = bed.r, &m = bed.m;
  const auto& sp = bed.sp;
  auto &f = bed.f, &tq = bed.tq;
  auto& roll = bed.roll;
  std::vector<PairParams> pp(4), wp(2);
  for (int a = 0; a < 2; ++a) {
    const double ra = s.species[a].radius;
    const Material& ma = s.materials[s.species[a].material];
    const double mass_a = 4.0 / 3.0 * std::numbers::pi * ra * ra * ra * ma.density;
    wp[a] = ref_wall_params(ma, s.materials[1], ra, mass_a, in);
    if constexpr (Law::memory) wp[a].cn = 1.0 - in.restitution * in.restitution;  // science.md §4b
    for (int b = 0; b < 2; ++b) {
      const double rb = s.species[b].radius;
      const Material& mb = s.materials[s.species[b].material];
      pp[a * 2 + b] = ref_params(ma, mb, ra, rb, mass_a, 4.0 / 3.0 * std::numbers::pi * rb * rb * rb * mb.density, in);
      if constexpr (Law::memory) pp[a * 2 + b].cn = 1.0 - in.restitution * in.restitution;
    }
  }
  using F = Flags<true, true, true, false, Law>;
  RefHist hist, whist;  // pairs; (id, wall)
  EnergyAcc acc;
  double w_wall = 0, torque = 0;
  WallOutcome out;
  const double dt = s.dt, om = s.mill.speed, R = s.mill.radius, hl = 0.5 * s.mill.length;
  const double& t = bed.t;
  // Wall q of particle a: unit normal n (wall to particle), overlap, contact point c on the wall.
  auto wall_geometry = [&](int a, int q, Vec3& n, double& delta, Vec3& c) {
    if (q == 0) {  // shell: the plane tangent to the cylinder at the particle's azimuth
      const double rho = std::hypot(x[a].x, x[a].y);
      const Vec3 e{x[a].x / rho, x[a].y / rho, 0.0};
      n = -1.0 * e;
      delta = rho + r[a] - R;
      c = Vec3{R * e.x, R * e.y, x[a].z};
    } else {  // caps z = -hl (q = 1), z = +hl (q = 2)
      const double zc = q == 1 ? -hl : hl;
      n = Vec3{0, 0, q == 1 ? 1.0 : -1.0};
      delta = r[a] - std::fabs(x[a].z - zc);
      c = Vec3{x[a].x, x[a].y, zc};
    }
  };
  std::size_t pair_sliding = 0;
  auto forces = [&]() {
    ref_pair_forces<F>(x, v, w, r, sp, pp, 2, dt, t, hist, acc, f, tq, roll, out.pair_contacts, pair_sliding);
    for (int a = 0; a < N; ++a)
      for (int q = 0; q < 3; ++q) {
        Vec3 n, c;
        double delta;
        wall_geometry(a, q, n, delta, c);
        const Vec3 vw{-om * c.y, om * c.x, 0.0};  // the wall's velocity at c (drum turning about z)
        const Vec3 vrel = v[a] - r[a] * cross(w[a], n) - vw;
        const auto key = std::make_pair(a, q);
        auto it = whist.find(key);
        if (delta <= 0) {
          if (it != whist.end()) {
            w_wall += 0.5 * dot(it->second.first.f_prev, vw) * dt;
            end_contact<F>(n, vrel, dt, it->second.first, &it->second.second, acc);
            whist.erase(it);
          }
          continue;
        }
        if (it == whist.end()) {
          it = whist.emplace(key, std::pair<ContactHist, LogHist>{}).first;
          ++out.wall_contacts;
        }
        const PairParams& p = wp[sp[a]];
        ContactHist& h = it->second.first;
        const Vec3 f_prev = h.touching ? h.f_prev : Vec3{};
        const ContactOut o = eval_contact<F>(p, n, delta, vrel, dt, t, h, &it->second.second, acc);
        if (std::fabs(dot(o.ft, o.ft) - p.mu_s * p.mu_s * o.fn * o.fn) < 1e-9 * o.fn * o.fn) ++out.wall_sliding;
        w_wall += 0.5 * dot(f_prev + o.force, vw) * dt;
        h.f_prev = o.force;
        torque += cross(c, o.force).z * dt;
        f[a] += o.force;
        tq[a] -= r[a] * cross(n, o.ft);
        roll[a] += p.mu_r * std::fabs(o.fn) * r[a];
      }
    for (int i = 0; i < N; ++i) f[i] += m[i] * s.gravity;
  };
  bed.run(steps, dt, forces, [&] { out.wall_touching_max = std::max(out.wall_touching_max, whist.size()); });
  // In chunks of 10 steps (wall histories carried across the calls).
  for (int done = 0; done < steps; done += 10) sim.step(std::min(10, steps - done));
  compare(sim, bed, acc, out);
  out.ref.w_wall = w_wall;
  out.torque_eng = sim.torque_integral();
  out.torque_ref = torque;
  return out;
}

}  // namespace

TEST(Kernel, MillWallsEqualBruteForce) {
  for (const int threads : {1, 2}) {
    const WallOutcome o = run_drum<>(threads, 3000);
    SCOPED_TRACE(::testing::Message() << "threads " << threads);
    std::printf("threads %d: wall contacts %zu (sliding steps %zu, at most %zu touching at once), pair contacts %zu; "
                "|dx| %.2e m, |dv| %.2e (of %.2e), |dw| %.2e (of %.2e); wall work %.4e J, torque integral %.4e N m s\n",
                threads, o.wall_contacts, o.wall_sliding, o.wall_touching_max, o.pair_contacts, o.max_dx, o.max_dv,
                o.vscale, o.max_dw, o.wscale, o.ref.w_wall, o.torque_ref);
    // The drum must exercise the walls: contacts with the shell and caps starting, sliding, ending.
    EXPECT_GT(o.wall_contacts, 60u);
    EXPECT_GT(o.wall_sliding, 100u);
    EXPECT_GE(o.wall_touching_max, 8u);
    expect_agreement(o);
    EXPECT_LT(rel(o.eng.w_wall, o.ref.w_wall), 1e-9) << o.eng.w_wall << " vs " << o.ref.w_wall;
    EXPECT_LT(rel(o.torque_eng, o.torque_ref), 1e-9) << o.torque_eng << " vs " << o.torque_ref;
    EXPECT_NE(o.ref.w_wall, 0.0);
    EXPECT_GT(o.ref.d_sliding, 0);
  }
}

// The hysteretic law at the batched mill walls and pairs equals the scalar reference.
TEST(Kernel, MillWallsEqualBruteForceHysteretic) {
  const WallOutcome o = run_drum<HysteresisHertz>(2, 3000);
  EXPECT_GT(o.wall_contacts, 60u);
  expect_agreement(o);
  EXPECT_LT(rel(o.eng.w_wall, o.ref.w_wall), 1e-9) << o.eng.w_wall << " vs " << o.ref.w_wall;
  EXPECT_LT(rel(o.torque_eng, o.torque_ref), 1e-9) << o.torque_eng << " vs " << o.torque_ref;
}
