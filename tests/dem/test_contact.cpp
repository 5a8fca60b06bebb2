// Verification of the contact law and the single-impact engine (issue 3, "must show" 1-6).
// Every scene runs through dem::Simulation, the same kernel the mill uses.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "dem/run.hpp"
#include "tests/dem/dem_test_util.hpp"

using namespace millsim::dem;
using namespace millsim::dem::test;

namespace {

constexpr double kR = 0.005;      // m
constexpr double kG = 1e9;        // Pa shear modulus
constexpr double kNu = 0.3;
constexpr double kRho = 2500;

// Independent reference: restitution of the clipped Hertz + Tsuji damping contact (science.md
// §4, Eq. 8 with F_n >= 0) by classical RK4 in scaled variables with a tiny step. In units
// where m* = kn = v_in = 1 the equation is x'' = -max(0, x^1.5 + c x^0.25 x'), with
// c = cn / sqrt(kn^(1/2)... ) reduced to its dimensionless value below.
double clipped_restitution(double e) {
  const double le = std::log(e);
  const double beta = le / std::sqrt(le * le + std::numbers::pi * std::numbers::pi);
  // Physical: m x'' = -kn x^1.5 - cn x^0.25 x', kn = 4/3 E* sqrt(R*), cn = -2 sqrt(5/6) beta
  // sqrt(2 E* sqrt(R*) m*). Scale x = X L, t = T tau with kn L^1.5 = m L / T^2 and
  // L = v T: the dimensionless damping is cn L^0.25 / (m/T) = -2 sqrt(5/6) beta sqrt(2*3/4),
  // independent of the speed (hence the speed-independent e).
  const double c = -2.0 * std::sqrt(5.0 / 6.0) * beta * std::sqrt(1.5);
  auto acc = [&](double x, double v) {
    if (x <= 0) return 0.0;
    const double f = std::pow(x, 1.5) + c * std::pow(x, 0.25) * v;
    return f > 0 ? -f : 0.0;
  };
  double x = 0, v = 1, h = 1e-5;
  for (int it = 0; it < 100000000; ++it) {
    const double k1x = v, k1v = acc(x, v);
    const double k2x = v + 0.5 * h * k1v, k2v = acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v);
    const double k3x = v + 0.5 * h * k2v, k3v = acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v);
    const double k4x = v + h * k3v, k4v = acc(x + h * k3x, v + h * k3v);
    const double xn = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    const double vn = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    if (xn <= 0 && it > 10) {
      // linear interpolation to x = 0 changes v by O(h) * a ~ 0 (force is 0 when clipped)
      return -vn;
    }
    x = xn;
    v = vn;
  }
  return -1;
}

struct HeadOn {
  double e_meas, ed, ecoll, mstar, mR;
};

HeadOn head_on(double e, double v, bool wall, bool clip) {
  Scene s = one_material_scene(kG, kNu, kRho, kR, e);
  s.attraction = clip ? Attraction::Clip : Attraction::Allow;
  s.effects.gravity = false;
  const double m = sphere_mass(kR, kRho);
  const Material& mat = s.materials[0];
  const double estar = estar_pair(mat, mat);
  const double mstar = wall ? m : 0.5 * m;
  const double rstar = wall ? kR : 0.5 * kR;
  const HertzClosed hc = hertz_closed(estar, rstar, mstar, v);
  s.dt = hc.t_c / 2000.0;
  ImpactSpec spec;
  const double gap = 3 * v * s.dt;
  if (wall) {
    s.planes.push_back({{0, 0, 0}, {0, 0, 1}, {}, 0});
    spec.bodies.push_back({0, {0, 0, kR + gap}, {0, 0, -v}, {}});
  } else {
    spec.bodies.push_back({0, {-kR - gap, 0, 0}, {0.5 * v, 0, 0}, {}});
    spec.bodies.push_back({0, {kR + gap, 0, 0}, {-0.5 * v, 0, 0}, {}});
  }
  spec.end_time = 10 * hc.t_c;
  const ImpactResult r = run_impact(s, spec);
  HeadOn h{};
  h.mstar = mstar;
  h.mR = wall ? 2 * m : m;
  if (wall) h.e_meas = r.bodies[0].v.z / v;
  else h.e_meas = (r.bodies[1].v.x - r.bodies[0].v.x) / v;
  EXPECT_EQ(r.events.size(), 1u);
  if (!r.events.empty()) {
    h.ed = r.events[0].ed_n + r.events[0].ed_t;
    h.ecoll = r.events[0].e_coll;
  }
  return h;
}

}  // namespace

// 1. Head-on impacts: e and E_d = (1 - e^2) 1/2 m* v^2 within 0.5 %, sphere-sphere and wall.
TEST(HeadOn, RestitutionAndDissipationAllow) {
  for (bool wall : {false, true})
    for (double e : {0.05, 0.25, 0.5, 0.75, 0.95})
      for (double v : {0.1, 1.0, 5.0}) {
        const HeadOn h = head_on(e, v, wall, false);
        SCOPED_TRACE(testing::Message() << "wall " << wall << " e " << e << " v " << v);
        EXPECT_NEAR(h.e_meas, e, 0.005 * e);
        const double ed = (1 - e * e) * 0.5 * h.mstar * v * v;
        EXPECT_NEAR(h.ed, ed, 0.005 * ed);
        // Eqs. 16-17 with the paper's m_R = 2 m_a m_b / (m_a + m_b) (2 m for a wall).
        EXPECT_NEAR(h.ecoll, 0.5 * h.mR * v * v, 1e-9 * h.mR * v * v);
      }
}

// Clipped normal force: a higher rebound e, against an independent RK4 integration of the
// clipped contact ODE (and roughly Thornton et al. 2013: ~0.55 for 0.5, ~0.25 for 0.1).
TEST(HeadOn, ClippedModelRestitution) {
  EXPECT_NEAR(clipped_restitution(0.5), 0.55, 0.01);
  EXPECT_NEAR(clipped_restitution(0.1), 0.25, 0.01);
  for (bool wall : {false, true})
    for (double e : {0.05, 0.25, 0.5, 0.75, 0.95}) {
      const double ref = clipped_restitution(e);
      for (double v : {0.1, 1.0, 5.0}) {
        const HeadOn h = head_on(e, v, wall, true);
        SCOPED_TRACE(testing::Message() << "wall " << wall << " e " << e << " v " << v);
        EXPECT_NEAR(h.e_meas, ref, 0.005 * ref);
        EXPECT_GT(h.e_meas, e);
        const double ed = (1 - ref * ref) * 0.5 * h.mstar * v * v;
        EXPECT_NEAR(h.ed, ed, 0.005 * ed);
      }
    }
}

// 2. Hertz elastic peak overlap, peak force, duration within 1 % (Chung & Ooi 2011, tests
// 1-3; their materials).
TEST(Hertz, ChungOoiPeakOverlapForceDuration) {
  struct CO { const char* name; double E, nu, rho, R, v; bool wall; };
  const CO cases[] = {
      {"test1 alumina sphere-sphere", 3.8e11, 0.23, 4000, 0.0025, 10.0, false},
      {"test1 cast iron sphere-sphere", 1.0e11, 0.25, 7000, 0.0025, 10.0, false},
      {"test2 aluminium alloy sphere-wall", 7.0e10, 0.33, 2700, 0.1, 0.2, true},
      {"test2 magnesium alloy sphere-wall", 4.5e10, 0.35, 1800, 0.1, 0.2, true},
      {"test3 glass sphere-wall", 4.8e10, 0.2, 2800, 0.005, 3.9, true},
      {"test3 limestone sphere-wall", 2.0e10, 0.25, 2500, 0.005, 3.9, true},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const double G = c.E / (2 * (1 + c.nu));
    Scene s = one_material_scene(G, c.nu, c.rho, c.R, 1.0);  // e = 1: elastic
    s.effects.gravity = false;
    const double m = sphere_mass(c.R, c.rho);
    const double estar = estar_pair(s.materials[0], s.materials[0]);
    const double mstar = c.wall ? m : 0.5 * m;
    const double rstar = c.wall ? c.R : 0.5 * c.R;
    const HertzClosed hc = hertz_closed(estar, rstar, mstar, c.v);
    s.dt = hc.t_c / 4000.0;
    ImpactSpec spec;
    const double gap = 2 * c.v * s.dt;
    if (c.wall) {
      s.planes.push_back({{0, 0, 0}, {0, 0, 1}, {}, 0});
      spec.bodies.push_back({0, {0, 0, c.R + gap}, {0, 0, -c.v}, {}});
    } else {
      spec.bodies.push_back({0, {-c.R - gap, 0, 0}, {0.5 * c.v, 0, 0}, {}});
      spec.bodies.push_back({0, {c.R + gap, 0, 0}, {-0.5 * c.v, 0, 0}, {}});
    }
    spec.end_time = 5 * hc.t_c;
    const ImpactResult r = run_impact(s, spec);
    ASSERT_EQ(r.events.size(), 1u);
    const auto& ev = r.events[0];
    EXPECT_NEAR(ev.d_peak, hc.d_max, 0.01 * hc.d_max);
    EXPECT_NEAR(ev.f_peak, hc.f_max, 0.01 * hc.f_max);
    EXPECT_NEAR(ev.t_end - ev.t_start, hc.t_c, 0.01 * hc.t_c);
    EXPECT_NEAR(ev.ed_n, 0.0, 1e-12);
  }
}

// 3. Oblique impact in the sliding regime (Chung & Ooi test 4):
// omega' = 5 mu (1 + e) v cos(theta) / (2 R) within 2 %.
TEST(Oblique, SlidingRegimeReboundSpin) {
  const double E = 3.8e11, nu = 0.23, rho = 4000, R = 0.0025, v = 3.9, mu = 0.092, e = 0.98;
  for (double theta_deg : {50.0, 70.0, 80.0}) {
    SCOPED_TRACE(theta_deg);
    const double th = theta_deg * std::numbers::pi / 180;
    Scene s = one_material_scene(E / (2 * (1 + nu)), nu, rho, R, e, mu, 0.0);
    s.effects.gravity = false;
    s.effects.tangential = true;
    s.planes.push_back({{0, 0, 0}, {0, 0, 1}, {}, 0});
    const double m = sphere_mass(R, rho);
    const HertzClosed hc = hertz_closed(estar_pair(s.materials[0], s.materials[0]), R, m, v * std::cos(th));
    s.dt = hc.t_c / 2000;
    ImpactSpec spec;
    spec.bodies.push_back({0, {0, 0, R + 2 * v * s.dt}, {v * std::sin(th), 0, -v * std::cos(th)}, {}});
    spec.end_time = 5 * hc.t_c;
    const ImpactResult r = run_impact(s, spec);
    const double expect = 5 * mu * (1 + e) * v * std::cos(th) / (2 * R);
    // Sliding along +x on a plane with normal +z: friction along -x spins the sphere about +y.
    EXPECT_NEAR(r.bodies[0].w.y, expect, 0.02 * expect);
  }
}

// 4. Slip-to-roll: a sphere sliding without spin ends rolling at 5/7 of its initial speed.
TEST(Rolling, SlipToRollFiveSevenths) {
  const double R = 0.005, v0 = 0.5, mu = 0.3;
  Scene s = one_material_scene(1e8, 0.3, 2500, R, 0.5, mu, 0.0);
  s.effects.gravity = true;
  s.effects.tangential = true;
  s.planes.push_back({{0, 0, 0}, {0, 0, 1}, {}, 0});
  s.dt = 0.05 * min_rayleigh_time(s);
  Simulation sim(s, 1);
  const double m = sphere_mass(R, 2500);
  // Resting overlap: kn delta^1.5 = m g, kn = 4/3 E* sqrt(R) (wall: R* = R).
  const double kn = 4.0 / 3.0 * estar_pair(s.materials[0], s.materials[0]) * std::sqrt(R);
  const double d_eq = std::pow(m * 9.81 / kn, 2.0 / 3.0);
  const int id = sim.add_particle(0, {0, 0, R - d_eq}, {v0, 0, 0});
  const double t_slide = 2 * v0 / (7 * mu * 9.81);
  sim.step(static_cast<std::int64_t>(3 * t_slide / sim.dt()));
  const Vec3 vel = sim.velocities()[sim.index_of(id)];
  const Vec3 w = sim.angular_velocities()[sim.index_of(id)];
  EXPECT_NEAR(vel.x, 5.0 / 7.0 * v0, 0.01 * 5.0 / 7.0 * v0);
  EXPECT_NEAR(w.y * R, vel.x, 0.01 * vel.x);  // rolling without slip: v = omega R
}

// 5. Rolling resistance (Eq. 15, type A): a sphere spinning about the contact normal on a
// plane decelerates at mu_r F_n R / I.
TEST(Rolling, ResistanceDeceleration) {
  const double R = 0.005, mu_r = 0.05, w0 = 20.0;
  Scene s = one_material_scene(1e8, 0.3, 2500, R, 0.5, 0.5, mu_r);
  s.effects.gravity = true;
  s.effects.tangential = true;
  s.effects.rolling = true;
  s.planes.push_back({{0, 0, 0}, {0, 0, 1}, {}, 0});
  s.dt = 0.05 * min_rayleigh_time(s);
  Simulation sim(s, 1);
  const double m = sphere_mass(R, 2500), I = 0.4 * m * R * R;
  const double kn = 4.0 / 3.0 * estar_pair(s.materials[0], s.materials[0]) * std::sqrt(R);
  const double d_eq = std::pow(m * 9.81 / kn, 2.0 / 3.0);
  const int id = sim.add_particle(0, {0, 0, R - d_eq}, {}, {0, 0, w0});
  const double alpha = mu_r * m * 9.81 * R / I;
  const double t = 0.5 * w0 / alpha;
  const auto n = static_cast<std::int64_t>(t / sim.dt());
  sim.step(n);
  const double w = sim.angular_velocities()[sim.index_of(id)].z;
  const double measured = (w0 - w) / (n * sim.dt());
  EXPECT_NEAR(measured, alpha, 0.02 * alpha);
  // The rolling dissipation of the ledger is the spin energy lost (no other channel here
  // beyond the tiny damping of the settling contact).
  const double lost = 0.5 * I * (w0 * w0 - w * w);
  EXPECT_NEAR(sim.energy().d_rolling, lost, 0.01 * lost);
}

// 6. Linear momentum conserved to round-off in free pair collisions; free fall exact.
TEST(Conservation, MomentumInObliquePairCollision) {
  Scene s = one_material_scene(kG, kNu, kRho, kR, 0.6, 0.4, 0.05);
  s.effects.gravity = false;
  s.effects.tangential = true;
  s.effects.rolling = true;
  s.dt = 0.05 * min_rayleigh_time(s);
  Simulation sim(s, 1);
  const int a = sim.add_particle(0, {-kR - 1e-5, 0.3 * kR, 0}, {1.0, 0, 0.2}, {5, -3, 20});
  const int b = sim.add_particle(0, {kR + 1e-5, -0.2 * kR, 0.1 * kR}, {-0.7, 0.1, 0}, {-4, 8, 1});
  auto momentum = [&]() {
    const double m = sphere_mass(kR, kRho);
    return m * (sim.velocities()[sim.index_of(a)] + sim.velocities()[sim.index_of(b)]);
  };
  const Vec3 p0 = momentum();
  sim.step(20000);
  EXPECT_GT(sim.energy().d_normal, 0.0);  // they did collide
  const Vec3 p1 = momentum();
  const double scale = norm(p0) + 1e-300;
  EXPECT_NEAR(p1.x, p0.x, 1e-13 * scale);
  EXPECT_NEAR(p1.y, p0.y, 1e-13 * scale);
  EXPECT_NEAR(p1.z, p0.z, 1e-13 * scale);
}

TEST(Conservation, FreeFallExact) {
  Scene s = one_material_scene(kG, kNu, kRho, kR, 0.5);
  s.effects.gravity = true;
  s.gravity = {0.3, -1.1, -9.81};
  s.dt = 1e-5;                  // 0.37 T_R: no contact here, so no stability limit applies
  s.dt_limit_fraction = 0.4;    // (the default refuses steps above 0.3 T_R)
  Simulation sim(s, 1);
  const Vec3 x0{0.1, 0.2, 0.3}, v0{1.0, -0.5, 2.0};
  const int id = sim.add_particle(0, x0, v0);
  const std::int64_t n = 50000;
  sim.step(n);
  const double t = n * s.dt;
  const Vec3 xe = x0 + t * v0 + (0.5 * t * t) * s.gravity;
  const Vec3 ve = v0 + t * s.gravity;
  const Vec3 x = sim.position_of(id), v = sim.velocities()[sim.index_of(id)];
  EXPECT_NEAR(x.x, xe.x, 1e-11); EXPECT_NEAR(x.y, xe.y, 1e-11); EXPECT_NEAR(x.z, xe.z, 1e-11);
  EXPECT_NEAR(v.x, ve.x, 1e-11); EXPECT_NEAR(v.y, ve.y, 1e-11); EXPECT_NEAR(v.z, ve.z, 1e-11);
}

// Contact history (tangential spring, damping forces, log state) is carried across neighbour
// list rebuilds and particle re-sorting: a run rebuilding every step equals a run that never
// rebuilds, to round-off. The oblique, sticking collision depends on the spring history.
TEST(NeighbourList, HistoryCarriedAcrossRebuilds) {
  auto run = [](double skin) {
    Scene s = one_material_scene(kG, kNu, kRho, kR, 0.7, 0.8, 0.05);
    s.effects.gravity = false;
    s.effects.tangential = true;
    s.effects.rolling = true;
    s.effects.impact_log = true;
    s.skin = skin;
    s.dt = 0.02 * min_rayleigh_time(s);
    Simulation sim(s, 1);
    sim.set_collect_all(true);
    // Glancing contact: the bodies pass each other along y (their cell order swaps).
    const int a = sim.add_particle(0, {-0.8 * kR, -1.5 * kR, 0}, {0.02, 0.3, 0.0}, {0, 0, 3});
    const int b = sim.add_particle(0, {0.8 * kR, 1.5 * kR, 0.1 * kR}, {-0.02, -0.3, 0.0}, {1, 0, -2});
    sim.step(40000);
    struct Out { Vec3 va, vb, wa, wb; double ed; std::int64_t rebuilds; } o;
    o.va = sim.velocities()[sim.index_of(a)];
    o.vb = sim.velocities()[sim.index_of(b)];
    o.wa = sim.angular_velocities()[sim.index_of(a)];
    o.wb = sim.angular_velocities()[sim.index_of(b)];
    o.ed = sim.events().empty() ? -1 : sim.events()[0].ed_n + sim.events()[0].ed_t;
    o.rebuilds = sim.rebuilds();
    return o;
  };
  const auto once = run(20 * kR);
  const auto every = run(1e-12);
  EXPECT_LE(once.rebuilds, 2);
  EXPECT_GT(every.rebuilds, 30000);
  EXPECT_GT(once.ed, 0.0);
  EXPECT_NEAR(every.ed, once.ed, 1e-9 * once.ed);
  const Vec3 pairs[][2] = {{once.va, every.va}, {once.vb, every.vb}, {once.wa, every.wa}, {once.wb, every.wb}};
  for (const auto& p : pairs) {
    const double sc = norm(p[0]) + 1e-6;
    EXPECT_NEAR(p[0].x, p[1].x, 1e-9 * sc);
    EXPECT_NEAR(p[0].y, p[1].y, 1e-9 * sc);
    EXPECT_NEAR(p[0].z, p[1].z, 1e-9 * sc);
  }
  // Tangential friction acted (spins changed beyond the rolling resistance alone).
  EXPECT_GT(std::fabs(once.wa.x) + std::fabs(once.wa.y), 1e-3);
}

// Feed-feed charging (science.md §3): "whole" charges each of the two feed particles with the
// contact's whole E_d; "compliance" splits it by (1 - nu^2)/E (half each for equal beads).
TEST(ImpactLog, FeedFeedChargeWholeAndCompliance) {
  for (const char* mode : {"whole", "compliance"}) {
    SCOPED_TRACE(mode);
    Scene s = one_material_scene(kG, kNu, kRho, kR, 0.5);
    s.effects.gravity = false;
    s.effects.impact_log = true;
    s.feed_feed_charge = mode;
    s.dt = 0.02 * min_rayleigh_time(s);
    Simulation sim(s, 1);
    sim.add_particle(0, {-kR - 1e-6, 0, 0}, {0.5, 0, 0});
    sim.add_particle(0, {kR + 1e-6, 0, 0}, {-0.5, 0, 0});
    Spectrum spec;
    sim.init_spectrum(spec, 1);
    sim.begin_sampling(&spec, 0.0, 1.0, false);
    sim.set_collect_all(true);
    sim.step(5000);
    ASSERT_EQ(sim.events().size(), 1u);
    const double ed = sim.events()[0].ed_n + sim.events()[0].ed_t;
    const double m = sphere_mass(kR, kRho);
    EXPECT_NEAR(ed, (1 - 0.25) * 0.5 * (0.5 * m) * 1.0, 0.005 * ed);  // (1 - e^2) 1/2 m* v^2
    double impacts = 0, energy = 0;
    for (int l = 0; l < spec.bins.n_bins; ++l) {
      const auto bi = spec.bin_index(0, EnergyMeasure::Dissipated, 0, ContactType::FeedFeed, l);
      impacts += spec.impacts[bi];
      energy += spec.energy[bi];
    }
    EXPECT_EQ(impacts, 2.0);  // an impact for each feed particle
    EXPECT_NEAR(energy, std::string(mode) == "whole" ? 2 * ed : ed, 1e-12 * ed);
    EXPECT_EQ(spec.contacts[spec.contact_index(0, 0, ContactType::FeedFeed)], 1.0);
  }
}
