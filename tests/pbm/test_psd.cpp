// Cumulative passing and d50 (log-linear interpolation), against hand-computed values.
#include <gtest/gtest.h>

#include <cmath>

#include "helpers.hpp"
#include "pbm/psd.hpp"

using namespace millsim::pbm;
using millsim::pbm::test::vec;

TEST(Psd, PassingIsMassFinerThanTheUpperEdge) {
  const Eigen::VectorXd P = cumulative_passing(vec({0.1, 0.2, 0.3, 0.4}));
  EXPECT_NEAR(P[0], 1.0, 1e-15);
  EXPECT_NEAR(P[1], 0.9, 1e-15);
  EXPECT_NEAR(P[2], 0.7, 1e-15);
  EXPECT_NEAR(P[3], 0.4, 1e-15);
}

TEST(Psd, D50LogLinearBetweenSieves) {
  const SizeGrid g = make_grid({8e-3, 4e-3, 2e-3, 1e-3});
  // P = 1, 0.9, 0.7, 0.4: half lies between x_3 = 2 mm (0.7) and x_4 = 1 mm (0.4):
  // ln d50 = ln 2mm + (0.5 - 0.7)/(0.4 - 0.7) (ln 1mm - ln 2mm) -> d50 = 2 mm * 2^(-2/3).
  const Eigen::VectorXd P = cumulative_passing(vec({0.1, 0.2, 0.3, 0.4}));
  EXPECT_NEAR(d50(g, P), 2e-3 * std::pow(2.0, -2.0 / 3.0), 1e-15);
  // Exactly at a sieve.
  EXPECT_NEAR(d50(g, cumulative_passing(vec({0.5, 0.25, 0.25, 0.0}))), 4e-3, 1e-15);
  // More than half in the pan: below the finest size, NaN.
  EXPECT_TRUE(std::isnan(d50(g, cumulative_passing(vec({0.1, 0.1, 0.1, 0.7})))));
  // d90-type quantile.
  EXPECT_NEAR(quantile_size(g, P, 0.95), 8e-3 * std::pow(0.5, 0.5), 1e-15);
}
