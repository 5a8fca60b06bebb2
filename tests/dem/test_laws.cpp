// The normal contact laws of dem/contact_laws.hpp against their closed forms (science.md §4,
// §4b): the hysteretic Hertz law and the linear spring-dashpot, each through the engine
// (run_impact, the same kernels a mill uses) and the hysteretic cycle through eval_contact.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "dem/contact.hpp"
#include "dem/contact_laws.hpp"
#include "dem/run.hpp"
#include "tests/dem/dem_test_util.hpp"

using namespace millsim::dem;
using namespace millsim::dem::test;

namespace {

constexpr double kR = 0.0015;  // m, a 3 mm bead
constexpr double kG = 1e7;     // Pa, the Kotake cases' softened shear modulus
constexpr double kNu = 0.3;
constexpr double kRho = 2150;

struct Impact {
  double e_meas = 0, ed = 0, d_peak = 0, duration = 0, mstar = 0, estar = 0, rstar = 0;
};

// A free head-on impact at speed v of two beads (or a bead onto a plane), no gravity, no
// friction, dt a 2000th of the Hertz duration.
Impact head_on(const char* law, double e, double v, bool wall, double vchar = 1.0, double p_y = 0.0) {
  Scene s = one_material_scene(kG, kNu, kRho, kR, e);
  s.normal_law = law_index(law);
  s.char_velocity = vchar;
  s.yield_pressure = p_y;
  s.effects.gravity = false;
  const double m = sphere_mass(kR, kRho);
  Impact out;
  out.estar = estar_pair(s.materials[0], s.materials[0]);
  out.mstar = wall ? m : 0.5 * m;
  out.rstar = wall ? kR : 0.5 * kR;
  const HertzClosed hc = hertz_closed(out.estar, out.rstar, out.mstar, v);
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
  spec.end_time = 20 * hc.t_c;
  const ImpactResult r = run_impact(s, spec);
  out.e_meas = wall ? r.bodies[0].v.z / v : (r.bodies[1].v.x - r.bodies[0].v.x) / v;
  EXPECT_EQ(r.events.size(), 1u);
  if (!r.events.empty()) {
    out.ed = r.events[0].ed_n + r.events[0].ed_t;
    out.d_peak = r.events[0].d_peak;
    out.duration = r.events[0].t_end - r.events[0].t_start;
  }
  return out;
}

// The linear stiffness that gives Hertz's peak overlap at impact speed V (law_linear.hpp),
// from the closed form, for the pair of an impact.
double linear_k(const Impact& h, double V) {
  const double sr = std::sqrt(h.rstar);
  return 16.0 / 15.0 * sr * h.estar * std::pow(15.0 * h.mstar * V * V / (16.0 * sr * h.estar), 0.2);
}

}  // namespace

TEST(Laws, ListNamesAndIndices) {
  EXPECT_EQ(Laws::size, 5);
  EXPECT_EQ(law_index("viscous"), 0);
  EXPECT_EQ(law_index("hysteretic"), 1);
  EXPECT_EQ(law_index("linear"), 2);
  EXPECT_EQ(law_index("walton_braun"), 4);
  EXPECT_EQ(law_index("thornton_ning"), 3);
  EXPECT_EQ(law_index("Hysteretic"), -1);
}

// Hysteretic Hertz, free head-on impact: rebound e at every speed, E_d = (1 - e^2) 1/2 m* v^2,
// and a peak overlap that is Hertz's elastic one (loading follows Hertz), each within 0.5 %.
TEST(Laws, HysteresisHeadOnReboundDissipationPeak) {
  for (bool wall : {false, true})
    for (double e : {0.05, 0.25, 0.5, 0.75, 0.95})
      for (double v : {0.1, 1.0, 5.0}) {
        SCOPED_TRACE(testing::Message() << "wall " << wall << " e " << e << " v " << v);
        const Impact h = head_on("hysteretic", e, v, wall);
        EXPECT_NEAR(h.e_meas, e, 0.005 * e);
        const double ed = (1 - e * e) * 0.5 * h.mstar * v * v;
        EXPECT_NEAR(h.ed, ed, 0.005 * ed);
        const HertzClosed hc = hertz_closed(h.estar, h.rstar, h.mstar, v);
        EXPECT_NEAR(h.d_peak, hc.d_max, 0.005 * hc.d_max);
      }
}

// A quasi-static cycle on eval_contact (the scalar path) with a prescribed overlap: load to
// d1, unload to d2 (above the plastic overlap), reload to d1, unload to zero.
//  - the whole cycle dissipates the loop area (1 - e^2) 2/5 kn d1^(5/2);
//  - the reload below delta_max is elastic: it dissipates nothing and returns to F_max;
//  - the work of the force equals the dissipation plus the stored energy at every step.
// The hysteretic law at its time step limit (dt = kHysteresisDtPerE e T_R, scene.cpp): a bead on
// a wall rebounds with e to 5 % at e = 0.05, 0.25, 0.5; and a time step above it is refused.
TEST(Laws, HysteresisAtItsTimeStepLimit) {
  for (double e : {0.05, 0.25, 0.5}) {
    Scene s = one_material_scene(kG, 0.3, kRho, kR, e);
    s.normal_law = law_index("hysteretic");
    s.effects.gravity = false;
    s.planes.push_back({{0, 0, 0}, {0, 0, 1}, {}, 0});
    const double tr = min_rayleigh_time(s);
    s.dt = kHysteresisDtPerE * e * tr;
    Simulation sim(s, 1);
    const double v = 1.0;
    const int id = sim.add_particle(0, {0, 0, kR + 3 * v * s.dt}, {0, 0, -v});
    sim.step(static_cast<std::int64_t>(0.01 / s.dt));
    const double vout = sim.velocities()[sim.index_of(id)].z;
    EXPECT_NEAR(vout, e * v, 0.05 * e * v) << "e " << e;
    s.dt *= 1.1;
    EXPECT_THROW(validate(s), SceneError) << "e " << e;
  }
}

TEST(Laws, HysteresisQuasiStaticCycle) {
  using F = Flags<false, false, false, false, HysteresisHertz>;
  const double e = 0.6, kn = 1.0e6, d1 = 1e-4, d2 = 0.8e-4;  // d_p = 0.64 d1 < d2
  PairParams p;
  p.kn = kn;
  p.cn = 1 - e * e;
  ContactHist h;
  EnergyAcc acc;
  const Vec3 n{0, 0, 1};
  const int steps = 20000;  // per segment
  const double dt = 1e-6;
  double d = 0, work = 0, f_prev = 0, ed_reload = 0, f_reload_peak = 0;
  auto go = [&](double to, bool reload) {
    const double from = d;
    for (int k = 1; k <= steps; ++k) {
      const double dn = from + (to - from) * k / steps;
      const double vn = -(dn - d) / dt;  // approaching: vn < 0
      d = dn;
      if (d <= 0) {
        end_contact<F>(n, vn * n, dt, h, nullptr, acc);
        work += -0.5 * f_prev * vn * dt;
        f_prev = 0;
        continue;
      }
      const double before = acc.d_normal;
      const ContactOut o = eval_contact<F>(p, n, d, vn * n, dt, 0.0, h, nullptr, acc);
      work += -0.5 * (f_prev + o.fn) * vn * dt;  // trapezoid work done on the contact
      f_prev = o.fn;
      if (reload) { ed_reload += acc.d_normal - before; f_reload_peak = o.fn; }
      EXPECT_NEAR(work, acc.d_normal + h.un, 1e-12 * kn * std::pow(d1, 2.5));
    }
  };
  go(d1, false);
  const double fmax = kn * std::pow(d1, 1.5);
  EXPECT_NEAR(f_prev, fmax, 1e-9 * fmax);
  go(d2, false);
  // Unloading curve (§4b): F = F_max ((d - d_p)/(d1 - d_p))^(3/2); 1e-6: delta_max is kept in
  // single precision (ContactHist::dmax, relative rounding 6e-8, amplified by the curve).
  const double dp = (1 - e * e) * d1;
  EXPECT_NEAR(f_prev, fmax * std::pow((d2 - dp) / (d1 - dp), 1.5), 1e-6 * fmax);
  go(d1, true);
  const double area = (1 - e * e) * 0.4 * kn * std::pow(d1, 2.5);
  EXPECT_LT(std::fabs(ed_reload), 1e-6 * area) << "reload below delta_max dissipated " << ed_reload;
  EXPECT_NEAR(f_reload_peak, fmax, 1e-6 * fmax);
  go(0.0, false);
  EXPECT_NEAR(acc.d_normal, area, 1e-6 * area);
  EXPECT_EQ(h.touching, 0);
}

// The linear spring-dashpot through the engine: rebound e at every speed, the duration
// pi / (omega_0 sqrt(1 - zeta^2)) (within 0.5 %), and, elastic (e = 1) at the characteristic
// speed, Hertz's peak overlap (the stiffness is chosen for it).
TEST(Laws, LinearSpringDashpotClosedForms) {
  for (bool wall : {false, true})
    for (double e : {0.1, 0.5, 0.75, 0.95})
      for (double v : {0.1, 1.0, 5.0}) {
        SCOPED_TRACE(testing::Message() << "wall " << wall << " e " << e << " v " << v);
        const Impact h = head_on("linear", e, v, wall, 1.0);
        EXPECT_NEAR(h.e_meas, e, 0.005 * e);
        const double ed = (1 - e * e) * 0.5 * h.mstar * v * v;
        EXPECT_NEAR(h.ed, ed, 0.005 * ed);
        const double kn = linear_k(h, 1.0);
        const double le = std::log(e);
        const double zeta = -le / std::sqrt(le * le + std::numbers::pi * std::numbers::pi);
        const double tc = std::numbers::pi / (std::sqrt(kn / h.mstar) * std::sqrt(1 - zeta * zeta));
        EXPECT_NEAR(h.duration, tc, 0.005 * tc);
      }
  for (double vc : {0.3, 2.0}) {
    const Impact h = head_on("linear", 1.0, vc, false, vc);
    const HertzClosed hc = hertz_closed(h.estar, h.rstar, h.mstar, vc);
    EXPECT_NEAR(h.d_peak, hc.d_max, 0.005 * hc.d_max) << "v " << vc;
    EXPECT_NEAR(h.e_meas, 1.0, 0.002);
  }
}

// Walton & Braun's linear hysteretic law through the engine (law_walton_braun.hpp): loading
// k1 (the linear law's stiffness), unloading k2 = k1 / e^2, so a free head-on impact rebounds
// with e at every speed, dissipates (1 - e^2) 1/2 m* v^2, reaches delta_max = v sqrt(m*/k1)
// and pushes for (1 + e) pi / (2 omega_1), omega_1 = sqrt(k1 / m*). Within 0.5 %.
TEST(Laws, WaltonBraunClosedForms) {
  for (bool wall : {false, true})
    for (double e : {0.1, 0.5, 0.75, 0.95})
      for (double v : {0.1, 1.0, 5.0}) {
        SCOPED_TRACE(testing::Message() << "wall " << wall << " e " << e << " v " << v);
        const Impact h = head_on("walton_braun", e, v, wall, 1.0);
        EXPECT_NEAR(h.e_meas, e, 0.005 * e);
        const double ed = (1 - e * e) * 0.5 * h.mstar * v * v;
        EXPECT_NEAR(h.ed, ed, 0.005 * ed);
        const double k1 = linear_k(h, 1.0);
        const double w1 = std::sqrt(k1 / h.mstar);
        EXPECT_NEAR(h.d_peak, v / w1, 0.005 * v / w1);
        // The force lasts (1 + e) pi / (2 omega_1); the bodies then leave the plastic overlap
        // delta_0 = (1 - e^2) delta_max at e v, so the contact (overlap > 0) lasts that longer.
        const double tc = (1 + e) * std::numbers::pi / (2 * w1) + (1 - e * e) / (e * w1);
        EXPECT_NEAR(h.duration, tc, 0.005 * tc);
      }
}

// The energy ledger closes with the hysteretic law in a rotating drum (wall work =
// dissipation + change of the mechanical energy, the recoverable energy counted as stored),
// to a tenth of the viscous law's 1 % bound.
TEST(Laws, HysteresisLedgerClosesInTheQuickDrum) {
  Scene scene = quick_drum_scene();
  scene.normal_law = law_index("hysteretic");
  const RunResult r = run_mill(scene, {}, 1);
  EXPECT_EQ(r.max_excursion, 0.0);
  const Ledger& l = r.ledger;
  EXPECT_GT(l.d_normal, 0.0);
  EXPECT_LT(l.relative_residual(), 0.001)
      << "w_wall " << l.w_wall << " dissipated " << l.dissipated() << " dE " << l.delta_mechanical();
}

// Thornton & Ning (1998), their closed form of the rebound of an elastic-perfectly-plastic
// sphere above the yield speed v_y (no damping: the pair's e = 1):
//   e = sqrt(6 sqrt(3) / 5) sqrt(1 - (v_y/v)^2 / 6) [ (v_y/v) / (v_y/v + 2 sqrt(6/5 - (v_y/v)^2 / 5)) ]^(1/4)
// v_y from the elastic energy at the yield overlap, 1/2 m* v_y^2 = 8/15 E* sqrt(R*) delta_y^(5/2)
// (= 1.56 sqrt(p_y^5 / (E*^4 rho)) for a sphere on a wall). Below the yield the impact is
// elastic, and with the pair's e < 1 it rebounds with e (the viscous damping). Within 0.5 %.
TEST(Laws, ThorntonNingReboundAgainstClosedForm) {
  const double p_y = 4e6;  // Pa: delta_y = 0.19 R* with the Kotake cases' E*
  for (bool wall : {true, false}) {
    const Impact probe = head_on("thornton_ning", 1.0, 0.1, wall, 1.0, p_y);
    const double a = std::numbers::pi * p_y / (2.0 * probe.estar);
    const double dy = probe.rstar * a * a;
    const double vy = std::sqrt(16.0 / 15.0 * probe.estar * std::sqrt(probe.rstar) * std::pow(dy, 2.5) / probe.mstar);
    if (wall) {
      EXPECT_NEAR(vy, 1.56 * std::sqrt(std::pow(p_y, 5) / (std::pow(probe.estar, 4) * kRho)), 0.002 * vy);
    }
    for (double ratio : {1.5, 3.0, 10.0}) {  // (at 30 v_y the pair overlaps by more than a radius)
      const double v = ratio * vy, q = 1.0 / ratio;
      const double e_tn = std::sqrt(6.0 * std::sqrt(3.0) / 5.0) * std::sqrt(1.0 - q * q / 6.0) *
                          std::pow(q / (q + 2.0 * std::sqrt(6.0 / 5.0 - q * q / 5.0)), 0.25);
      const Impact h = head_on("thornton_ning", 1.0, v, wall, 1.0, p_y);
      SCOPED_TRACE(testing::Message() << "wall " << wall << " v/v_y " << ratio);
      EXPECT_NEAR(h.e_meas, e_tn, 0.005 * e_tn);
      const double ed = (1 - e_tn * e_tn) * 0.5 * h.mstar * v * v;
      EXPECT_NEAR(h.ed, ed, 0.01 * ed);
    }
    for (double e : {1.0, 0.75}) {
      const Impact h = head_on("thornton_ning", e, 0.5 * vy, wall, 1.0, p_y);
      EXPECT_NEAR(h.e_meas, e, 0.005 * e) << "below the yield, wall " << wall;
    }
  }
}
