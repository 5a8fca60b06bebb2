// The refresh loop driving the real PBM (pbm::Solver, CVODE).
#include <gtest/gtest.h>

#include <cmath>

#include "coupling/refresh.hpp"
#include "pbm/breakage.hpp"
#include "pbm/reference.hpp"
#include "pbm/solver.hpp"

using namespace millsim;

namespace {
pbm::Model model(const std::vector<double>& k) {
  auto grid = pbm::make_geometric_grid(4e-3, std::sqrt(2.0), 12);
  auto b = pbm::AustinLuckie({0.4, 0.9, 3.5}).matrix(grid);
  return pbm::Model(grid, b, k);
}
std::vector<double> rates(double scale) {
  std::vector<double> k;
  for (int i = 0; i < 12; ++i) k.push_back(scale * 0.02 * std::pow(0.7, i));  // 1/s
  return k;
}

coupling::RefreshHistory refresh_run(pbm::Solver& s, const std::vector<double>& m0,
                                     const std::vector<double>& times, double interval,
                                     const coupling::MeasureRates& measure) {
  return coupling::integrate_with_refresh(
      m0, times, interval, measure,
      [&](double t, const std::vector<double>& k) {
        if (t > 0) s.set_rates(k);  // at t = 0 the solver was built with them
      },
      [&](double t) {
        s.advance_to(t);
        return std::vector<double>(s.state().data(), s.state().data() + s.state().size());
      });
}
const std::vector<double> kTimes = {0, 60, 120, 300};
}  // namespace

// Issue 5, must show 1: a refresh whose DEM returns the same k reproduces the first-order PBM.
TEST(RefreshPbm, SameRatesReproduceFirstOrderPbm) {
  std::vector<double> m0(12, 0.0);
  m0[0] = 1.0;
  const auto k = rates(1.0);
  pbm::SolverOptions opt;
  opt.rtol = 1e-10;
  pbm::Solver s(model(k), m0, 0.0, opt);
  const auto h = refresh_run(s, m0, kTimes, 30.0, [&](double, const std::vector<double>&) { return k; });
  EXPECT_EQ(h.refreshes.size(), 10u);  // t = 0, 30, ..., 270
  EXPECT_EQ(s.stats().reinits, 0);     // same k: the solver is never re-initialised
  const auto first_order = pbm::solve(model(k), m0, kTimes, opt);
  const pbm::MatrixExponential ex(model(k));
  const Eigen::Map<const Eigen::VectorXd> v0(m0.data(), 12);
  for (std::size_t i = 0; i < kTimes.size(); ++i) {
    const Eigen::VectorXd ref = ex.at(v0, kTimes[i]);
    for (int c = 0; c < 12; ++c) {
      EXPECT_NEAR(h.mass[i][c], first_order.mass(i, c), 1e-9) << "t=" << kTimes[i] << " c=" << c;
      EXPECT_NEAR(h.mass[i][c], ref(c), 1e-8) << "t=" << kTimes[i] << " c=" << c;
    }
  }
}

// A DEM whose k changes with the PSD: the loop's result equals pbm::solve with the same
// rate changes at the same times (the PBM's own, independent, re-initialisation path).
TEST(RefreshPbm, ChangingRatesMatchPbmRateChanges) {
  std::vector<double> m0(12, 0.0);
  m0[0] = 0.7;
  m0[1] = 0.3;
  pbm::SolverOptions opt;
  opt.rtol = 1e-10;
  auto measure = [](double, const std::vector<double>& m) { return rates(0.5 + m[0]); };
  pbm::Solver s(model(measure(0, m0)), m0, 0.0, opt);
  const auto h = refresh_run(s, m0, kTimes, 50.0, measure);
  std::vector<pbm::RateChange> changes;
  for (std::size_t r = 1; r < h.refreshes.size(); ++r) {
    EXPECT_TRUE(h.refreshes[r].changed);
    changes.push_back({h.refreshes[r].time, h.refreshes[r].k});
  }
  EXPECT_EQ(changes.size(), 5u);  // 50, 100, ..., 250
  const auto ref = pbm::solve(model(measure(0, m0)), m0, kTimes, opt, changes);
  for (std::size_t i = 0; i < kTimes.size(); ++i)
    for (int c = 0; c < 12; ++c) EXPECT_NEAR(h.mass[i][c], ref.mass(i, c), 1e-9);
  // and it departs from first order (k fell as the coarse class emptied)
  const auto fo = pbm::solve(model(measure(0, m0)), m0, kTimes, opt);
  EXPECT_GT(h.mass.back()[0] - fo.mass(3, 0), 1e-3);
}
