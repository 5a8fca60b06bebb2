// Eq. 7 on synthetic spectra with hand-computed answers; threshold handling; batch means.
#include <gtest/gtest.h>

#include <cmath>

#include "coupling/rates.hpp"
#include "synthetic.hpp"

using namespace millsim;
using coupling::MaterialConstants;
using dem::ContactType;

namespace {
constexpr auto FF = ContactType::FeedFeed;
constexpr auto FM = ContactType::FeedMedia;
constexpr auto FV = ContactType::FeedVessel;
constexpr int iFF = 0, iFM = 1, iFV = 2;
}  // namespace

// x = 3 mm, m = 1e-5 kg, N = 100, two windows of 5 s (T = 10 s); f_Mat = 0.945, xE = 0.1.
// Threshold E_m,min = 0.1 / 3e-3 = 33.333 J/kg (3.333e-4 J on this particle).
//   feed-media : 10 + 10 impacts of 1e-3 J (E_m = 100 J/kg)        f = 20/(100*10) = 0.02 /s
//   feed-vessel: 4 impacts of 2e-3 J in window 0 (E_m = 200)       f = 0.004 /s
//   feed-feed  : 1000 impacts of 1e-5 J (E_m = 1, below)           f = 1 /s
//   overflow   : 1 feed-media impact of 1.5 J in window 1 (E_m = 1.5e5, above e_top = 1 J)
TEST(Eq7, HandComputedSyntheticSpectrum) {
  auto s = test::make_spectrum(2, 1);
  test::add_n(s, 0, 0, FM, 1e-3, 10);
  test::add_n(s, 1, 0, FM, 1e-3, 10);
  test::add_n(s, 0, 0, FV, 2e-3, 4);
  test::add_n(s, 0, 0, FF, 1e-5, 500);
  test::add_n(s, 1, 0, FF, 1e-5, 500);
  test::add_n(s, 1, 0, FM, 1.5, 1);
  // The collision-energy spectrum gets something else entirely: it must not leak in.
  test::add_n(s, 0, 0, FM, 0.5, 7, dem::EnergyMeasure::Collision);

  const MaterialConstants mc{0.945, 0.1};
  const auto r = coupling::breakage_rates(s, mc).classes.at(0);
  const double emin = 0.1 / 3e-3;
  EXPECT_DOUBLE_EQ(r.e_m_min, emin);
  EXPECT_NEAR(r.e_m_max, 1.5e5, 1e-9);  // the overflow impact, 1.5 J / 1e-5 kg
  const double c_fm = 0.02 * (100 - emin) + 0.001 * (1.5e5 - emin);
  const double c_fv = 0.004 * (200 - emin);
  const double tol = 1e-12;
  EXPECT_NEAR(r.contributing.by_type[iFM], c_fm, tol * c_fm);
  EXPECT_NEAR(r.contributing.by_type[iFV], c_fv, tol * c_fv);
  EXPECT_EQ(r.contributing.by_type[iFF], 0.0);
  const double k = 0.945 * 3e-3 * (c_fm + c_fv);  // Eq. 7, 1/s
  EXPECT_NEAR(r.k, k, tol * k);
  // Energy rates above / below the threshold, and frequencies.
  EXPECT_NEAR(r.energy_above.by_type[iFM], 0.02 * 100 + 0.001 * 1.5e5, 1e-9);
  EXPECT_NEAR(r.energy_above.by_type[iFV], 0.004 * 200, 1e-12);
  EXPECT_NEAR(r.energy_below.by_type[iFF], 1.0 * 1.0, 1e-12);
  EXPECT_NEAR(r.freq_above.total(), 0.02 + 0.004 + 0.001, 1e-14);
  EXPECT_NEAR(r.freq_below.by_type[iFF], 1.0, 1e-14);
  EXPECT_EQ(r.freq_below.by_type[iFM], 0.0);
  // Windows: k_w = f x sum n_w (E_m - E_min) / (N t_w).
  const double k0 = 0.945 * 3e-3 * (10 * (100 - emin) + 4 * (200 - emin)) / (100 * 5.0);
  const double k1 = 0.945 * 3e-3 * (10 * (100 - emin) + 1 * (1.5e5 - emin)) / (100 * 5.0);
  ASSERT_EQ(r.k_window.size(), 2u);
  EXPECT_NEAR(r.k_window[0], k0, tol * k0);
  EXPECT_NEAR(r.k_window[1], k1, tol * k1);
  // Two windows: half-width = t_{1,0.975} * |k0 - k1| / 2  (12.7062047 from t tables).
  EXPECT_NEAR(r.k_ci, 12.7062047 * std::abs(k0 - k1) / 2.0, 1e-6 * r.k_ci);

  // E_coll spectrum: 7 feed-media impacts of 0.5 J, E_m = 5e4, f = 0.007.
  coupling::RateOptions oc;
  oc.measure = dem::EnergyMeasure::Collision;
  const auto rc = coupling::breakage_rates(s, mc, oc).classes.at(0);
  const double kc = 0.945 * 3e-3 * 0.007 * (5e4 - emin);
  EXPECT_NEAR(rc.k, kc, tol * kc);
}

// With xE_m,min = 0 every impact contributes: k = f_Mat x (total dissipation rate per mass).
TEST(Eq7, ZeroThresholdIsTotalDissipationRate) {
  auto s = test::make_spectrum(1, 1);
  test::add_n(s, 0, 0, FF, 1e-7, 300);
  test::add_n(s, 0, 0, FM, 4e-4, 3);
  test::add_n(s, 0, 0, FV, 1e-19, 2);  // ... including the underflow bin
  const auto r = coupling::breakage_rates(s, {2.0, 0.0}).classes.at(0);
  const double total = (300 * 1e-7 + 3 * 4e-4 + 2 * 1e-19) / 1e-5 / (100 * 5.0);  // J/(kg s)
  EXPECT_NEAR(r.contributing.total(), total, 1e-12 * total);
  EXPECT_NEAR(r.k, 2.0 * 3e-3 * total, 1e-12 * r.k);
  EXPECT_EQ(r.energy_below.total(), 0.0);
  EXPECT_TRUE(std::isnan(r.k_ci));  // one window: no interval
}

// A bin whose (mean) energy is exactly the threshold contributes nothing and counts as below.
TEST(Eq7Threshold, BinExactlyAtThresholdContributesZero) {
  auto s = test::make_spectrum(1, 1);
  s.class_size[0] = 0.5;   // powers of two: E_m,min = 0.25 / 0.5 = 0.5 J/kg exactly
  s.class_mass[0] = 0.5;   // E = 0.25 J -> E_m = 0.5 J/kg exactly
  test::add_n(s, 0, 0, FM, 0.25, 4);
  test::add_n(s, 0, 0, FV, 0.5, 2);     // E_m = 1: contributes f (1 - 0.5)
  const auto r = coupling::breakage_rates(s, {1.0, 0.25}).classes.at(0);
  EXPECT_EQ(r.contributing.by_type[iFM], 0.0);
  EXPECT_EQ(r.freq_above.by_type[iFM], 0.0);
  EXPECT_DOUBLE_EQ(r.freq_below.by_type[iFM], 4.0 / (100 * 5.0));
  const double f_fv = 2.0 / (100 * 5.0);
  EXPECT_DOUBLE_EQ(r.contributing.by_type[iFV], f_fv * 0.5);
  EXPECT_DOUBLE_EQ(r.k, 1.0 * 0.5 * f_fv * 0.5);
}

TEST(Eq7Threshold, AllBinsBelowGiveZero) {
  auto s = test::make_spectrum(3, 1);
  for (int w = 0; w < 3; ++w) {
    test::add_n(s, w, 0, FF, 1e-6, 100);
    test::add_n(s, w, 0, FM, 3e-4, 5);  // E_m = 30 < 33.33
  }
  const auto r = coupling::breakage_rates(s, {0.945, 0.1}).classes.at(0);
  EXPECT_EQ(r.k, 0.0);
  EXPECT_EQ(r.contributing.total(), 0.0);
  EXPECT_EQ(r.energy_above.total(), 0.0);
  EXPECT_EQ(r.k_ci, 0.0);
  const double below = 3 * (100 * 1e-6 + 5 * 3e-4) / 1e-5 / (100 * 15.0);
  EXPECT_NEAR(r.energy_below.total(), below, 1e-12 * below);
}

// A bin that straddles the threshold is taken at its exact mean energy (rates.hpp).
TEST(Eq7Threshold, StraddlingBinUsesItsMeanEnergy) {
  auto s = test::make_spectrum(1, 1);
  const double m = s.class_mass[0], x = s.class_size[0];
  const int l = 400;
  const double centre = s.bins.upper_edge(l) * std::exp2(-s.bins.log2_ratio / 2);
  const double e1 = centre * (1 - 0.005), e2 = centre * (1 + 0.01);
  ASSERT_EQ(s.bins.index(e1), l);
  ASSERT_EQ(s.bins.index(e2), l);
  test::add_n(s, 0, 0, FM, e1, 1);
  test::add_n(s, 0, 0, FM, e2, 1);
  const double xe = centre / m * x;  // threshold at the bin centre
  const auto r = coupling::breakage_rates(s, {1.0, xe}).classes.at(0);
  const double f = 2.0 / (100 * 5.0), mean = 0.5 * (e1 + e2) / m;
  EXPECT_NEAR(r.contributing.total(), f * (mean - centre / m), 1e-9 * f * centre / m);
  EXPECT_NEAR(r.freq_above.total(), f, 1e-15);
  // Raising the threshold just above the mean switches the bin off, continuously.
  const auto r2 = coupling::breakage_rates(s, {1.0, mean * x * (1 + 1e-12)}).classes.at(0);
  EXPECT_EQ(r2.k, 0.0);
}

TEST(Eq7, PolydisperseClassesAreIndependent) {
  auto s = test::make_spectrum(1, 2);
  s.class_size[1] = 1.5e-3;
  s.class_mass[1] = 1.25e-6;
  s.class_count[1] = 800;
  test::add_n(s, 0, 0, FM, 1e-3, 10);
  test::add_n(s, 0, 1, FM, 1e-4, 40);  // E_m = 80, threshold 0.1/1.5e-3 = 66.67
  const auto res = coupling::breakage_rates(s, {1.0, 0.1});
  const double k1 = 1.0 * 1.5e-3 * (40.0 / (800 * 5.0)) * (80 - 0.1 / 1.5e-3);
  EXPECT_NEAR(res.classes[1].k, k1, 1e-12 * k1);
  const double k0 = 1.0 * 3e-3 * (10.0 / (100 * 5.0)) * (100 - 0.1 / 3e-3);
  EXPECT_NEAR(res.classes[0].k, k0, 1e-12 * k0);
}

TEST(Eq7, RejectsInconsistentSpectrum) {
  auto s = test::make_spectrum(1, 1);
  s.window_time[0] = 0;
  EXPECT_THROW(coupling::breakage_rates(s, {}), std::invalid_argument);
  auto s2 = test::make_spectrum(1, 1);
  s2.impacts.pop_back();
  EXPECT_THROW(coupling::breakage_rates(s2, {}), std::invalid_argument);
  auto s3 = test::make_spectrum(1, 2);
  s3.class_count[1] = 0;  // not simulated: NaN, not an error
  const auto r = coupling::breakage_rates(s3, {});
  EXPECT_TRUE(std::isnan(r.classes[1].k));
  EXPECT_EQ(r.classes[1].spectrum_class, -1);
}

// Batch means on synthetic windows with a known answer.
TEST(BatchMeans, StudentTQuantilesMatchTables) {
  EXPECT_NEAR(coupling::student_t_quantile(0.975, 1), 12.7062047, 1e-6);
  EXPECT_NEAR(coupling::student_t_quantile(0.975, 4), 2.7764451, 1e-6);
  EXPECT_NEAR(coupling::student_t_quantile(0.975, 10), 2.2281389, 1e-6);
  EXPECT_NEAR(coupling::student_t_quantile(0.95, 9), 1.8331129, 1e-6);
}

TEST(BatchMeans, EqualWindowsTextbookInterval) {
  // 1..5: mean 3, s = sqrt(2.5), half-width = t_{4,0.975} s / sqrt(5) = 2.7764451 * 0.7071068.
  const auto r = coupling::batch_means({1, 2, 3, 4, 5}, {2, 2, 2, 2, 2}, 0.95);
  EXPECT_DOUBLE_EQ(r[0], 3.0);
  EXPECT_NEAR(r[1], 2.7764451 * std::sqrt(0.5), 1e-6);
  const auto r90 = coupling::batch_means({1, 2, 3, 4, 5}, {2, 2, 2, 2, 2}, 0.90);
  EXPECT_NEAR(r90[1], 2.1318468 * std::sqrt(0.5), 1e-6);  // t_{4,0.95}
}

TEST(BatchMeans, UnequalWindowsWeightedMean) {
  // Windows of 1 s and 3 s with values 4 and 0: weighted mean 1; var = 2 * (1/16*9 + 9/16*1).
  const auto r = coupling::batch_means({4, 0}, {1, 3}, 0.95);
  EXPECT_DOUBLE_EQ(r[0], 1.0);
  EXPECT_NEAR(r[1], 12.7062047 * std::sqrt(2.0 * (9.0 / 16 + 9.0 / 16)), 1e-5);
}

// The interval of k from a spectrum: five windows whose k_w are 1..5 (times a constant).
TEST(BatchMeans, SpectrumWindowsGiveKnownInterval) {
  auto s = test::make_spectrum(5, 1);
  for (int w = 0; w < 5; ++w) test::add_n(s, w, 0, FM, 1e-3, 10 * (w + 1));
  const auto r = coupling::breakage_rates(s, {1.0, 0.0}).classes.at(0);
  const double unit = 1.0 * 3e-3 * 10 * 100.0 / (100 * 5.0);  // k of 10 impacts in a window
  EXPECT_NEAR(r.k, 3 * unit, 1e-12 * unit);
  EXPECT_NEAR(r.k_ci, 2.7764451 * std::sqrt(0.5) * unit, 1e-6 * unit);
}
