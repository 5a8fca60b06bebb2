// Breakage distributions: closed-form cumulative B values and the mass-conservation check.
#include <gtest/gtest.h>

#include <cmath>

#include "helpers.hpp"
#include "pbm/breakage.hpp"
#include "pbm/error.hpp"

using namespace millsim::pbm;
using millsim::pbm::test::sqrt2_grid;

namespace {
// science.md §1: B_ij = phi (x_{i-1}/x_j)^gamma + (1 - phi)(x_{i-1}/x_j)^beta (1-based, i > j).
// On a geometric grid of ratio r, x_{i-1}/x_j = r^-(i-1-j).
double B_closed(double phi, double gamma, double beta, double r, int i1, int j1) {
  const double q = std::pow(r, -(i1 - 1 - j1));
  return phi * std::pow(q, gamma) + (1.0 - phi) * std::pow(q, beta);
}
}  // namespace

TEST(Breakage, AustinLuckieCumulativeMatchesClosedForm) {
  const double phi = 0.4, gamma = 0.9, beta = 3.5;
  const auto g = sqrt2_grid(12);
  const Eigen::MatrixXd b = AustinLuckie({phi, gamma, beta}).matrix(g);
  const Eigen::MatrixXd B = cumulative(b);
  for (int j = 0; j < 11; ++j) {
    EXPECT_NEAR(B(j + 1, j), 1.0, 1e-15) << "all broken mass leaves class " << j + 1;
    for (int i = j + 1; i < 12; ++i)
      EXPECT_NEAR(B(i, j), B_closed(phi, gamma, beta, std::sqrt(2.0), i + 1, j + 1), 1e-14)
          << "B(" << i + 1 << "," << j + 1 << ")";
    EXPECT_NEAR(b.col(j).sum(), 1.0, 1e-14);
    EXPECT_EQ(b(j, j), 0.0);
  }
  EXPECT_EQ(b.col(11).norm(), 0.0);  // the pan breaks to nothing
  // Normalised: b depends only on i - j.
  EXPECT_NEAR(b(5, 2), b(8, 5), 1e-15);
  EXPECT_NEAR(b(3, 2), B_closed(phi, gamma, beta, std::sqrt(2.0), 4, 3) - B_closed(phi, gamma, beta, std::sqrt(2.0), 5, 3), 1e-15);
}

TEST(Breakage, NonNormalisedPhiDependsOnParentSize) {
  const double phi = 0.3, gamma = 0.8, beta = 3.0, delta = 0.2;
  const auto g = sqrt2_grid(10);
  const Eigen::MatrixXd B = cumulative(AustinLuckieNonNormalised({phi, gamma, beta, delta}).matrix(g));
  for (int j = 0; j < 9; ++j) {
    const double phij = phi * std::pow(g.x[j] / g.x[0], -delta);  // phi_j = phi (x_j/x_1)^-delta
    for (int i = j + 1; i < 10; ++i)
      EXPECT_NEAR(B(i, j), B_closed(phij, gamma, beta, std::sqrt(2.0), i + 1, j + 1), 1e-14);
  }
  // delta = 0 is the normalised form.
  const Eigen::MatrixXd b0 = AustinLuckieNonNormalised({phi, gamma, beta, 0.0}).matrix(g);
  EXPECT_LT((b0 - AustinLuckie({phi, gamma, beta}).matrix(g)).cwiseAbs().maxCoeff(), 1e-16);
  // phi_j > 1 on this grid: refused, naming the class.
  try {
    AustinLuckieNonNormalised({0.9, gamma, beta, 0.5}).matrix(g);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("class"), std::string::npos) << e.what();
  }
}

TEST(Breakage, ParametersValidated) {
  EXPECT_THROW(AustinLuckie({1.5, 1.0, 3.0}), Error);
  EXPECT_THROW(AustinLuckie({0.5, 0.0, 3.0}), Error);
  EXPECT_THROW(AustinLuckie({0.5, 1.0, -3.0}), Error);
}

TEST(Breakage, MassConservationRefusalNamesColumnAndSum) {
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(4, 4);
  b(1, 0) = 0.5; b(2, 0) = 0.3; b(3, 0) = 0.2;
  b(2, 1) = 0.6; b(3, 1) = 0.4;
  b(3, 2) = 0.9;  // column 3 sums to 0.9
  try {
    check_mass_conservation(b);
    FAIL() << "column summing to 0.9 accepted";
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("column 3"), std::string::npos) << w;
    EXPECT_NE(w.find("0.9"), std::string::npos) << w;
  }
  b(3, 2) = 1.0;
  EXPECT_NO_THROW(check_mass_conservation(b));
  b(0, 1) = 0.1;  // above the diagonal
  EXPECT_THROW(check_mass_conservation(b), Error);
  b(0, 1) = 0.0;
  b(3, 3) = 0.1;  // pan breaking into itself
  EXPECT_THROW(check_mass_conservation(b), Error);
  b(3, 3) = 0.0;
  b(2, 0) = -0.1; b(3, 0) = 0.6;  // sums to 1 but negative entry
  EXPECT_THROW(check_mass_conservation(b), Error);
}

TEST(Breakage, TableFromCsvRescalesWithinToleranceAndRefusesBeyond) {
  const std::string csv =
      "# b_ij, rows i (receiving), columns j (breaking)\n"
      "0, 0, 0\n"
      "0.6, 0, 0\n"
      "0.4000001, 1.0, 0\n";
  const Eigen::MatrixXd m = parse_csv_matrix(csv, "b.csv");
  const Eigen::MatrixXd b = TableBreakage(m).matrix(make_grid({3e-3, 2e-3, 1e-3}));
  EXPECT_NEAR(b.col(0).sum(), 1.0, 1e-15);
  EXPECT_NEAR(b(1, 0), 0.6 / 1.0000001, 1e-15);
  EXPECT_THROW(TableBreakage(m).matrix(make_grid({4e-3, 3e-3, 2e-3, 1e-3})), Error);  // size
  try {
    TableBreakage(parse_csv_matrix("0,0,0\n0.5,0,0\n0.4,1,0\n", "b.csv"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("column 1"), std::string::npos) << e.what();
  }
  try {
    parse_csv_matrix("0,0\n0.5,x\n", "b.csv");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("line 2, column 2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_csv_matrix("0,0,0\n1,0\n", "b.csv"), Error);  // ragged
  EXPECT_THROW(parse_csv_matrix("0,0\n1,0\n1,0\n", "b.csv"), Error);  // not square
}
