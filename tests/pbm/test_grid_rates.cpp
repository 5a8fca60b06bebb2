// Size grid and rate laws: validation and closed-form values.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "pbm/error.hpp"
#include "pbm/grid.hpp"
#include "pbm/rates.hpp"

using namespace millsim::pbm;

TEST(Grid, GeometricSizesAreTopTimesRatioPowers) {
  const SizeGrid g = make_geometric_grid(4e-3, std::sqrt(2.0), 20);
  ASSERT_EQ(g.size(), 20u);
  for (std::size_t i = 0; i < g.size(); ++i)
    EXPECT_NEAR(g.x[i], 4e-3 * std::pow(2.0, -0.5 * double(i)), 1e-18) << "class " << i + 1;
}

TEST(Grid, ExplicitSizesMustBeStrictlyDecreasing) {
  EXPECT_NO_THROW(make_grid({4e-3, 2e-3, 1e-3}));
  try {
    make_grid({4e-3, 2e-3, 2e-3, 1e-3});
    FAIL() << "equal sizes accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("class 3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(make_grid({1e-3, 2e-3}), Error);                // fine -> coarse
  EXPECT_THROW(make_grid({1e-3}), Error);                      // one class
  EXPECT_THROW(make_grid({2e-3, -1e-3}), Error);               // negative
  EXPECT_THROW(make_grid({std::nan(""), 1e-3}), Error);        // NaN
  EXPECT_THROW(make_geometric_grid(4e-3, 1.0, 10), Error);     // ratio 1
  EXPECT_THROW(make_geometric_grid(0.0, 2.0, 10), Error);      // top 0
}

TEST(Grid, MassFractionsValidated) {
  EXPECT_NO_THROW(validate_mass_fractions({0.5, 0.5, 0.0}, 3));
  EXPECT_THROW(validate_mass_fractions({0.5, 0.6, 0.0}, 3), Error);
  EXPECT_THROW(validate_mass_fractions({1.5, -0.5, 0.0}, 3), Error);
  EXPECT_THROW(validate_mass_fractions({1.0, 0.0}, 3), Error);
}

TEST(Rates, AustinClosedForm) {
  AustinParams p;
  p.a = 0.01;
  p.alpha = 1.2;
  p.x_ref = 1e-3;
  p.mu = 2e-3;
  p.Lambda = 2.5;
  const AustinRates law(p);
  const SizeGrid g = make_grid({4e-3, 2e-3, 1e-3});
  const auto k = law.rates(g);
  for (std::size_t i = 0; i < 3; ++i) {
    const double x = g.x[i];
    const double want = 0.01 * std::pow(x / 1e-3, 1.2) / (1.0 + std::pow(x / 2e-3, 2.5));
    EXPECT_NEAR(k[i], want, 1e-15 * want) << "class " << i + 1;
  }
  // At x = mu the denominator is exactly 2.
  EXPECT_NEAR(law.rate(2e-3), 0.5 * 0.01 * std::pow(2.0, 1.2), 1e-16);
  // No maximum: mu = infinity -> pure power law.
  p.mu = std::numeric_limits<double>::infinity();
  EXPECT_NEAR(AustinRates(p).rate(4e-3), 0.01 * std::pow(4.0, 1.2), 1e-15);
}

TEST(Rates, NegativeOrNaNRatesRefusedNamingTheClass) {
  try {
    TableRates({0.1, -0.2, 0.0});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("class 2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(TableRates({0.1, std::nan(""), 0.0}), Error);
  EXPECT_THROW(TableRates({0.1, std::numeric_limits<double>::infinity()}), Error);
  EXPECT_THROW(TableRates({0.1, 0.2}).rates(make_grid({3e-3, 2e-3, 1e-3})), Error);  // size mismatch
  AustinParams p;
  p.a = -1.0;
  p.mu = 1e-3;
  EXPECT_THROW(AustinRates{p}, Error);
}
