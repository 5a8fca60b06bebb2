// Mill scenes (issue 3, "must show" 7-8): containment, energy ledger, determinism, bad scenes.
#include <gtest/gtest.h>

#include <cmath>

#include "dem/run.hpp"
#include "tests/dem/dem_test_util.hpp"

using namespace millsim::dem;
using namespace millsim::dem::test;

// 7a/7b and the spectrum bookkeeping, on one quick-drum run (one process under ctest).
TEST(QuickDrum, ContainmentLedgerSpectrum) {
  const Scene scene = quick_drum_scene();
  const RunResult r = run_mill(scene, {}, 1);
  // 7a. No particle centre ever leaves the vessel.
  EXPECT_EQ(r.n_particles, 154);
  EXPECT_EQ(r.max_excursion, 0.0);
  // 7b. Energy ledger over the sampled time: wall work = dissipation + change of mechanical
  // energy, within 1 %.
  const Ledger& l = r.ledger;
  EXPECT_GT(l.w_wall, 0.0);
  EXPECT_GT(l.d_normal, 0.0);
  EXPECT_GT(l.d_tangential, 0.0);
  EXPECT_GT(l.d_sliding, 0.0);
  EXPECT_GT(l.d_rolling, 0.0);
  EXPECT_LT(l.relative_residual(), 0.01)
      << "w_wall " << l.w_wall << " dissipated " << l.dissipated() << " dE " << l.delta_mechanical();
  // Power draw = mean motor torque x drum speed (two independent accumulations).
  EXPECT_NEAR(r.power, r.torque * scene.mill.speed, 0.01 * std::fabs(r.power));
  // Spectrum bookkeeping: binned impacts = 2 x feed-feed contacts + other feed contacts, and
  // the binned E_d sums equal the contacts' damping work (whole charging).
  const Spectrum& s = r.spectrum;
  ASSERT_EQ(s.n_classes, 1);
  EXPECT_EQ(s.class_count[0], 150);
  for (int t = 0; t < kNumContactTypes; ++t) {
    double impacts = 0, energy = 0, contacts = 0, ed = 0;
    for (int w = 0; w < s.n_windows; ++w) {
      const auto ti = s.type_index(w, EnergyMeasure::Dissipated, 0, static_cast<ContactType>(t));
      impacts += s.overflow_impacts[ti] + s.underflow_impacts[ti];
      energy += s.overflow_energy[ti] + s.underflow_energy[ti];
      for (int b = 0; b < s.bins.n_bins; ++b) {
        const auto bi = s.bin_index(w, EnergyMeasure::Dissipated, 0, static_cast<ContactType>(t), b);
        impacts += s.impacts[bi];
        energy += s.energy[bi];
      }
      const auto ci = s.contact_index(w, 0, static_cast<ContactType>(t));
      contacts += s.contacts[ci];
      ed += s.ed_normal[ci] + s.ed_tangential[ci];
    }
    const double per = t == 0 ? 2.0 : 1.0;  // a feed-feed contact is an impact for both
    EXPECT_GT(contacts, 0) << t;
    EXPECT_DOUBLE_EQ(impacts, per * contacts) << t;
    EXPECT_NEAR(energy, per * ed, 1e-9 * energy + 1e-300) << t;
  }
}

// 7c. Same seed -> the same spectrum, bit for bit; 2 threads too (a short
// stretch through the engine: the 2-thread run is the same code path).
TEST(QuickDrum, SameSeedSameSpectrum) {
  Scene s = quick_drum_scene();
  s.procedure.settle_max_time = 0.06;
  s.procedure.spinup_max_time = 0.02;
  s.procedure.steady_window = 0.01;
  s.procedure.sample_time = 0.04;
  s.procedure.windows = 1;
  const RunResult a = run_mill(s, {}, 1);
  const RunResult b = run_mill(s, {}, 1);
  EXPECT_EQ(a.spectrum.impacts, b.spectrum.impacts);
  EXPECT_EQ(a.spectrum.energy, b.spectrum.energy);
  EXPECT_EQ(a.ledger.w_wall, b.ledger.w_wall);
  double n = 0;
  for (double v : a.spectrum.impacts) n += v;
  EXPECT_GT(n, 0);
  auto two_threads = [&]() {
    Simulation sim(s, 2);
    sim.insert_in_mill(s.seed);
    sim.step(1500);  // falling and first contacts
    sim.start_rotation(sim.time());
    Spectrum spec;
    sim.init_spectrum(spec, 1);
    sim.begin_sampling(&spec, 0.0, 1.0, false);
    sim.step(1500);
    sim.flush_open_contacts();
    return std::make_pair(spec, sim.positions());
  };
  const auto x = two_threads(), y = two_threads();
  EXPECT_EQ(x.first.impacts, y.first.impacts);
  EXPECT_EQ(x.first.energy, y.first.energy);
  ASSERT_EQ(x.second.size(), y.second.size());
  for (std::size_t i = 0; i < x.second.size(); ++i) {
    EXPECT_EQ(x.second[i].x, y.second[i].x);
    EXPECT_EQ(x.second[i].y, y.second[i].y);
    EXPECT_EQ(x.second[i].z, y.second[i].z);
  }
  double m = 0;
  for (double v : x.first.impacts) m += v;
  EXPECT_GT(m, 0);
}

// 8. Bad scenes: clear errors naming the field.
TEST(BadScene, ParticlesCannotFit) {
  Scene s = quick_drum_scene();
  s.species[1].count = 20000;
  try {
    run_mill(s, {}, 1);
    FAIL() << "no error";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.key, "species[1].count");
    EXPECT_NE(std::string(e.what()).find("cannot fit"), std::string::npos) << e.what();
  }
  s.species[1].count = 1400;  // below the volume check, but random insertion jams
  try {
    run_mill(s, {}, 1);
    FAIL() << "no error";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.key, "species[1].count");
  }
}

TEST(BadScene, NegativeRadiusRestitutionDtEffect) {
  auto key_of = [](const Scene& s) {
    try {
      validate(s);
    } catch (const SceneError& e) {
      return e.key;
    }
    return std::string("none");
  };
  Scene s = quick_drum_scene();
  EXPECT_EQ(key_of(s), "none");
  s.species[0].radius = -0.001;
  EXPECT_EQ(key_of(s), "species[0].radius");
  s = quick_drum_scene();
  s.set_interaction(0, 1, {1.2, 0.5, 0.01});
  EXPECT_EQ(key_of(s), "interactions.restitution");
  s.set_interaction(0, 1, {0.0, 0.5, 0.01});
  EXPECT_EQ(key_of(s), "interactions.restitution");
  s = quick_drum_scene();
  s.dt = 1e-4;  // T_R of a 3 mm glass bead with G = 1e7 Pa is 7.5e-5 s
  EXPECT_EQ(key_of(s), "dt");
  EXPECT_THROW(effects_from_names({"gravity", "magnetism"}), SceneError);
  try {
    effects_from_names({"gravity", "magnetism"});
  } catch (const SceneError& e) {
    EXPECT_EQ(e.key, "effects");
    EXPECT_NE(std::string(e.what()).find("magnetism"), std::string::npos);
  }
}

// Lifter bars (rotating analytic boxes): containment and the ledger still close.
TEST(QuickDrum, LiftersContainmentAndLedger) {
  Scene s = quick_drum_scene();
  s.effects.lifters = true;
  s.mill.lifters = {4, 0.004, 0.003};
  s.procedure.settle_max_time = 0.1;
  s.procedure.spinup_max_time = 0.15;
  s.procedure.steady_window = 0.05;
  s.procedure.sample_time = 0.15;
  s.procedure.windows = 1;
  const RunResult r = run_mill(s, {}, 1);
  EXPECT_EQ(r.max_excursion, 0.0);
  EXPECT_GT(r.ledger.w_wall, 0.0);
  EXPECT_LT(r.ledger.relative_residual(), 0.01);
}

// The shell's curvature (Mill::shell_curvature): a ball resting at the bottom of a drum that
// does not turn sinks into the shell by Hertz's static overlap, kn delta^(3/2) = m g with
// kn = 4/3 E* sqrt(R*): R* = r R_s / (R_s - r) for the concave shell, R* = r for the flat
// wall. A 20 mm ball in a 50 mm drum: R* = 33.3 mm against 20 mm, overlaps 0.84 : 1. Within 1 %.
TEST(Shell, CurvatureSetsTheRestingOverlap) {
  for (bool curved : {false, true}) {
    SCOPED_TRACE(curved ? "curved" : "flat");
    const double r = 0.02, Rs = 0.05, rho = 4000;
    Scene s = one_material_scene(1e7, 0.3, rho, r, 0.3, 0.5);  // a ball of one material, e 0.3, mu_s 0.5
    s.mill.enabled = true;
    s.mill.radius = Rs;
    s.mill.length = 0.1;
    s.mill.speed = 0;
    s.mill.material = 0;
    s.mill.shell_curvature = curved;
    s.gravity = {0, -9.81, 0};
    s.effects.gravity = s.effects.tangential = true;
    s.dt = 0.05 * min_rayleigh_time(s);
    Simulation sim(s, 1);
    const int id = sim.add_particle(0, {0, -(Rs - r) + 1e-4, 0}, {});
    sim.step(static_cast<std::int64_t>(0.5 / sim.dt()));
    const Vec3 x = sim.positions()[sim.index_of(id)];
    const double delta = std::hypot(x.x, x.y) + r - Rs;
    const double estar = estar_pair(s.materials[0], s.materials[0]);
    const double rstar = curved ? r * Rs / (Rs - r) : r;
    const double m = sphere_mass(r, rho);
    const double closed = std::pow(m * 9.81 / (4.0 / 3.0 * estar * std::sqrt(rstar)), 2.0 / 3.0);
    EXPECT_NEAR(delta, closed, 0.01 * closed);
  }
}
