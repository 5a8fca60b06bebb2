// The refresh loop, feed rebuild from a PSD, and rates for classes the DEM did not simulate.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>
#include <cmath>

#include "coupling/feed.hpp"
#include "coupling/refresh.hpp"
#include "synthetic.hpp"

using namespace millsim;

namespace {
// Eq. 1 system matrix: A_ii = -k_i, A_ij = b_ij k_j (j < i); b from a simple normalised rule
// (b_ij = 2^{-(i-j)} with the remainder in the finest class), finest class a sink (k_N = 0).
Eigen::MatrixXd system_matrix(const std::vector<double>& k) {
  const int n = static_cast<int>(k.size());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  for (int j = 0; j < n; ++j) {
    const double kj = j == n - 1 ? 0.0 : k[j];
    A(j, j) = -kj;
    double rest = 1.0;
    for (int i = j + 1; i < n; ++i) {
      const double b = i == n - 1 ? rest : std::pow(0.5, i - j);
      rest -= b;
      A(i, j) = b * kj;
    }
  }
  return A;
}

// An exact PBM "solver" for the loop: the matrix exponential from the last state.
struct ExpmSolver {
  Eigen::VectorXd m;
  double t = 0;
  Eigen::MatrixXd A;
  int set_calls = 0;
  void set_rates(const std::vector<double>& k) { A = system_matrix(k); ++set_calls; }
  std::vector<double> advance_to(double tt) {
    m = (A * (tt - t)).exp() * m;
    t = tt;
    return {m.data(), m.data() + m.size()};
  }
};

coupling::RefreshHistory run(ExpmSolver& s, const std::vector<double>& m0,
                             const std::vector<double>& times, double interval,
                             const coupling::MeasureRates& measure) {
  s.m = Eigen::Map<const Eigen::VectorXd>(m0.data(), static_cast<Eigen::Index>(m0.size()));
  s.t = 0;
  return coupling::integrate_with_refresh(
      m0, times, interval, measure, [&](double, const std::vector<double>& k) { s.set_rates(k); },
      [&](double t) { return s.advance_to(t); });
}
}  // namespace

// A refresh whose "DEM" returns the same k reproduces the first-order PBM: compared with one
// matrix exponential from t = 0, and the solver is never re-initialised.
TEST(Refresh, ConstantRatesReproduceFirstOrderPbm) {
  const std::vector<double> k = {0.5, 0.3, 0.2, 0.1, 0.05, 0.0};
  const std::vector<double> m0 = {0.6, 0.3, 0.1, 0, 0, 0};
  const std::vector<double> times = {0, 1, 2.5, 4, 10};
  int calls = 0;
  auto constant = [&](double, const std::vector<double>&) { ++calls; return k; };
  ExpmSolver s;
  const auto h = run(s, m0, times, 0.7, constant);
  EXPECT_EQ(calls, 15);  // t = 0 and 0.7, 1.4, ..., 9.8
  EXPECT_EQ(s.set_calls, 1);
  ASSERT_EQ(h.refreshes.size(), 15u);
  for (std::size_t r = 1; r < h.refreshes.size(); ++r) EXPECT_FALSE(h.refreshes[r].changed);
  const Eigen::MatrixXd A = system_matrix(k);
  const Eigen::Map<const Eigen::VectorXd> v0(m0.data(), 6);
  for (std::size_t i = 0; i < times.size(); ++i) {
    const Eigen::VectorXd ref = (A * times[i]).exp() * v0;
    for (int c = 0; c < 6; ++c) EXPECT_NEAR(h.mass[i][c], ref(c), 1e-12) << "t=" << times[i];
  }
  // Without refresh: identical output.
  ExpmSolver s2;
  const auto h2 = run(s2, m0, times, 0.0, constant);
  for (std::size_t i = 0; i < times.size(); ++i)
    for (int c = 0; c < 6; ++c) EXPECT_NEAR(h2.mass[i][c], h.mass[i][c], 1e-12);
}

// A "DEM" whose k depends on the PSD: the loop hands the PSD reached at each refresh and the
// result is the piecewise-constant-k solution, built here independently.
TEST(Refresh, PsdDependentRatesArePiecewiseConstant) {
  const std::vector<double> m0 = {1, 0, 0, 0};
  auto measure = [](double, const std::vector<double>& m) {
    // coarse fraction cushions less: k scales with 1 + m_0
    const double f = 1.0 + m[0];
    return std::vector<double>{0.4 * f, 0.2 * f, 0.1 * f, 0.0};
  };
  ExpmSolver s;
  const auto h = run(s, m0, {3.0}, 1.0, measure);
  ASSERT_EQ(h.refreshes.size(), 3u);  // t = 0, 1, 2
  Eigen::VectorXd v = Eigen::Map<const Eigen::VectorXd>(m0.data(), 4);
  for (int step = 0; step < 3; ++step) {
    std::vector<double> mv(v.data(), v.data() + 4);
    v = (system_matrix(measure(0, mv)) * 1.0).exp() * v;
  }
  for (int c = 0; c < 4; ++c) EXPECT_NEAR(h.mass[0][c], v(c), 1e-12);
  EXPECT_NEAR(h.refreshes[1].k[0], 0.4 * (1 + std::exp(-0.8)), 1e-12);  // m_0(1) = exp(-0.8)
}

TEST(Refresh, FeedFromPsdKeepsTotalMassAboveCutoff) {
  const std::vector<double> w = {0.5, 0.3, 0.15, 0.05};
  const std::vector<double> x = {4e-3, 2e-3, 1e-3, 0.5e-3};
  std::vector<double> mp;
  for (double xi : x) mp.push_back(2150.0 * M_PI / 6 * xi * xi * xi);
  const auto f = coupling::feed_from_psd(w, x, mp, 0.1, 1e-3);
  // Classes >= 1 mm share 0.1 kg in proportion 0.5 : 0.3 : 0.15 (sum 0.95).
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(f.count[i], std::llround(w[i] / 0.95 * 0.1 / mp[i]));
  EXPECT_EQ(f.count[3], 0);
  EXPECT_FALSE(f.simulated[3]);
  EXPECT_NEAR(f.simulated_mass, 0.1, 0.5 * mp[0]);
  EXPECT_THROW(coupling::feed_from_psd(w, x, mp, 0.1, 1.0), std::invalid_argument);
}

TEST(Refresh, RepresentativeSizesAndClassMembership) {
  const std::vector<double> x = {4e-3, 2e-3, 1e-3, 0.5e-3};
  const auto d = coupling::representative_sizes(x);
  EXPECT_NEAR(d[0], std::sqrt(8e-6), 1e-15);
  EXPECT_NEAR(d[2], std::sqrt(0.5e-6), 1e-15);
  EXPECT_NEAR(d[3], 0.5e-3 / std::sqrt(2.0), 1e-15);  // pan: sqrt(x_N * x_N / ratio)
  EXPECT_EQ(coupling::pbm_class_of(x, 4e-3), 0);   // d <= x_0: the top class
  EXPECT_EQ(coupling::pbm_class_of(x, 4.1e-3), -1);
  EXPECT_EQ(coupling::pbm_class_of(x, 2e-3), 1);   // on a sieve: the class below it
  EXPECT_EQ(coupling::pbm_class_of(x, 2.1e-3), 0);
  EXPECT_EQ(coupling::pbm_class_of(x, 1e-4), 3);   // the pan
}

// Classes the DEM did not simulate: Eq. 7 size scaling from the nearest simulated class.
TEST(Refresh, RatesForGridExtrapolateByEq7SizeScaling) {
  auto s = test::make_spectrum(1, 2);
  s.class_size = {3e-3, 1.2e-3};
  s.class_count = {100, 0};  // the fine class was not simulated
  test::add_n(s, 0, 0, dem::ContactType::FeedMedia, 1e-3, 10);  // E_m = 100 J/kg, f = 0.02
  const std::vector<double> x = {4e-3, 2e-3, 1e-3, 0.5e-3};
  const auto g = coupling::rates_for_grid(s, x, {1.0, 0.1});
  const std::vector<double> d = {std::sqrt(8e-6), std::sqrt(2e-6), std::sqrt(0.5e-6), 0.5e-3 / std::sqrt(2.0)};
  // Class 0 holds the 3 mm feed: measured, at 3 mm.
  EXPECT_FALSE(g.extrapolated[0]);
  EXPECT_NEAR(g.k[0], 1.0 * 3e-3 * 0.02 * (100 - 0.1 / 3e-3), 1e-14);
  for (int i = 1; i < 4; ++i) {
    EXPECT_TRUE(g.extrapolated[i]);
    EXPECT_EQ(g.source_class[i], 0);
    const double emin = 0.1 / d[i];
    const double k = emin < 100 ? 1.0 * d[i] * 0.02 * (100 - emin) : 0.0;
    EXPECT_NEAR(g.k[i], k, 1e-12 * std::max(k, 1e-30)) << i;
  }
  EXPECT_EQ(g.k[2], 0.0);  // d = 0.71 mm: E_m,min = 141 J/kg > 100
  s.class_size[0] = 5e-3;  // coarser than the top sieve: refused
  EXPECT_THROW(coupling::rates_for_grid(s, x, {1.0, 0.1}), std::invalid_argument);
}

// The refresh's DEM scene: feed rebuilt from the PSD, same total feed mass, media kept.
TEST(Refresh, SceneWithFeedFromPsd) {
  dem::Scene base;
  base.materials = {{"glass", 1e7, 0.3, 2150}, {"alumina", 1e7, 0.3, 4000}};
  base.species = {{"media", 1, dem::Role::Media, 0.015, 17}, {"feed", 0, dem::Role::Feed, 0.0015, 3290}};
  const double m_feed = 3290 * 2150 * M_PI / 6 * std::pow(3e-3, 3);
  EXPECT_NEAR(coupling::feed_mass(base), m_feed, 1e-12 * m_feed);
  std::vector<double> x;
  for (int i = 0; i < 8; ++i) x.push_back(4e-3 * std::pow(2.0, -0.5 * i));
  const std::vector<double> m = {0.5, 0.3, 0.1, 0.05, 0.03, 0.02, 0, 0};
  const auto fs = coupling::scene_with_feed(base, x, m, 1e-3);
  auto d = coupling::representative_sizes(x);
  d[0] = 3e-3;  // the base feed (3 mm, in class 1: 2.83 < 3 <= 4 mm) keeps its diameter
  // Classes with d_i >= 1 mm: 0..3 (d_3 = 1.19 mm; d_4 = sqrt(1e-3 * 0.707e-3) = 0.84 mm is below).
  double wsim = 0;
  int nsim = 0;
  for (int i = 0; i < 8; ++i)
    if (d[i] >= 1e-3 && m[i] > 0) { wsim += m[i]; ++nsim; }
  EXPECT_EQ(nsim, 4);
  ASSERT_EQ(fs.scene.species.size(), 1u + nsim);
  EXPECT_EQ(fs.scene.species[0].name, "media");
  EXPECT_EQ(fs.scene.species[0].count, 17);
  double mass = 0;
  for (int i = 0; i < 8; ++i) {
    const double pm = 2150 * M_PI / 6 * d[i] * d[i] * d[i];
    if (i < nsim) {
      ASSERT_GE(fs.species_of[i], 1);
      const auto& sp = fs.scene.species[fs.species_of[i]];
      EXPECT_EQ(sp.role, dem::Role::Feed);
      EXPECT_DOUBLE_EQ(sp.radius, 0.5 * d[i]);
      EXPECT_EQ(sp.count, std::llround(m[i] / wsim * m_feed / pm));
      mass += sp.count * pm;
    } else {
      EXPECT_EQ(fs.species_of[i], -1);
    }
  }
  EXPECT_NEAR(mass, m_feed, 0.01 * m_feed);  // rounding to whole particles
  EXPECT_NEAR(coupling::feed_mass(fs.scene), mass, 1e-12 * mass);
}
