// Fit of f_Mat and xE_m,min: recovers known constants from synthetic rates made with them.
#include <gtest/gtest.h>

#include <cmath>

#include "coupling/fit.hpp"
#include "synthetic.hpp"

using namespace millsim;
using test::synthetic_mills;

namespace {
std::vector<coupling::FitCase> cases_for(const std::vector<dem::Spectrum>& mills,
                                         const coupling::MaterialConstants& truth,
                                         const std::vector<double>& noise = {}) {
  std::vector<coupling::FitCase> cases;
  for (std::size_t c = 0; c < mills.size(); ++c) {
    coupling::FitCase fc;
    fc.name = "mill" + std::to_string(c);
    fc.contributions = coupling::class_contributions(mills[c], 0);
    fc.k_measured = coupling::breakage_rates(mills[c], truth).classes[0].k *
                    (noise.empty() ? 1.0 : noise[c]);
    cases.push_back(fc);
  }
  return cases;
}
}  // namespace

// The compact form used by the fit reproduces Eq. 7 exactly.
TEST(Fit, ContributionsReproduceEq7) {
  const auto mills = synthetic_mills();
  for (const auto& s : mills)
    for (double xe : {0.0, 0.01, 0.05, 0.3}) {
      const auto cc = coupling::class_contributions(s, 0);
      const double k = coupling::breakage_rates(s, {1.7, xe}).classes[0].k;
      EXPECT_NEAR(1.7 * cc.g(xe), k, 1e-12 * std::max(k, 1e-30));
    }
}

class FitRecovers : public ::testing::TestWithParam<coupling::Residual> {};

TEST_P(FitRecovers, KnownConstantsFromSyntheticRates) {
  const coupling::MaterialConstants truth{2.5, 0.04};
  const auto mills = synthetic_mills();
  const auto cases = cases_for(mills, truth);
  for (const auto& c : cases) ASSERT_GT(c.k_measured, 0.0);
  coupling::FitOptions opt;
  opt.residual = GetParam();
  const auto r = coupling::fit_constants(cases, opt);
  EXPECT_NEAR(r.best.f_mat, truth.f_mat, 1e-5 * truth.f_mat);
  EXPECT_NEAR(r.best.xe_min, truth.xe_min, 1e-5 * truth.xe_min);
  EXPECT_LT(r.best.ssr, 1e-16);
  // The profile (closed-form f_Mat + 1-D search) finds it on its own ...
  EXPECT_NEAR(r.methods[0].f_mat, truth.f_mat, 1e-5 * truth.f_mat);
  EXPECT_NEAR(r.methods[0].xe_min, truth.xe_min, 1e-5 * truth.xe_min);
  // ... and the independent NLopt global + local pass on both parameters agrees.
  EXPECT_NEAR(r.methods[1].f_mat, truth.f_mat, 1e-3 * truth.f_mat);
  EXPECT_NEAR(r.methods[1].xe_min, truth.xe_min, 1e-3 * truth.xe_min);
  for (std::size_t c = 0; c < cases.size(); ++c)
    EXPECT_NEAR(r.k_predicted[c], cases[c].k_measured, 1e-5 * cases[c].k_measured);
  // The literature start is worse, and the shape grid has its minimum at the centre.
  EXPECT_GT(r.start.ssr, 1e-6);
  ASSERT_EQ(r.ssr_grid.size(), 25u);
  for (std::size_t i = 0; i < 25; ++i) {
    EXPECT_TRUE(i == 12 || r.ssr_grid[i] > r.ssr_grid[12]) << i;
  }
}
INSTANTIATE_TEST_SUITE_P(Residuals, FitRecovers,
                         ::testing::Values(coupling::Residual::Relative, coupling::Residual::Absolute),
                         [](const auto& p) { return std::string(coupling::residual_name(p.param)); });

// With noisy "measurements": the closed-form f_Mat is the exact minimiser in f, and the
// profile and NLopt reach the same SSR.
TEST(Fit, NoisyRatesProfileAndNLoptAgree) {
  const auto mills = synthetic_mills();
  const auto cases = cases_for(mills, {2.5, 0.04}, {1.1, 0.93, 1.05, 0.97});
  const auto r = coupling::fit_constants(cases, {});
  const double f = coupling::best_f_mat(cases, coupling::Residual::Relative, r.best.xe_min, 1e-3, 1e3, 1.0);
  const double s0 = coupling::fit_ssr(cases, coupling::Residual::Relative, f, r.best.xe_min);
  for (double d : {1e-4, -1e-4, 1e-2, -1e-2})
    EXPECT_GT(coupling::fit_ssr(cases, coupling::Residual::Relative, f * (1 + d), r.best.xe_min), s0);
  EXPECT_NEAR(r.methods[0].ssr, r.best.ssr, 1e-6 * r.best.ssr + 1e-14);
  EXPECT_NEAR(r.methods[1].ssr, r.best.ssr, 1e-3 * r.best.ssr + 1e-14);
  EXPECT_GT(r.best.ssr, 0.0);
}

TEST(Fit, BadInput) {
  const auto mills = synthetic_mills();
  auto cases = cases_for(mills, {2.5, 0.04});
  EXPECT_THROW(coupling::fit_constants({}, {}), std::invalid_argument);
  coupling::FitOptions bad;
  bad.t_hi = -1;
  EXPECT_THROW(coupling::fit_constants(cases, bad), std::invalid_argument);
  cases[0].k_measured = 0;
  EXPECT_THROW(coupling::fit_constants(cases, {}), std::invalid_argument);
}
