// Reference solutions against each other and against hand-computable cases.
#include <gtest/gtest.h>

#include <cmath>

#include "helpers.hpp"
#include "pbm/error.hpp"
#include "pbm/reference.hpp"

using namespace millsim::pbm;
using namespace millsim::pbm::test;

// Two classes: m_1 = e^{-k1 t}, m_2 = 1 - e^{-k1 t} (b_21 = 1, pan).
TEST(Reference, TwoClassesClosedForm) {
  const auto g = make_grid({2e-3, 1e-3});
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(2, 2);
  b(1, 0) = 1.0;
  const Model model(g, b, {0.3, 0.0});
  const Eigen::VectorXd m0 = vec({1.0, 0.0});
  for (double t : {0.0, 0.5, 3.0, 20.0}) {
    const Eigen::VectorXd e = MatrixExponential(model).at(m0, t);
    const Eigen::VectorXd r = Reid(model, m0).at(t);
    EXPECT_NEAR(e[0], std::exp(-0.3 * t), 1e-14);
    EXPECT_NEAR(e[1], 1.0 - std::exp(-0.3 * t), 1e-14);
    EXPECT_NEAR(r[0], std::exp(-0.3 * t), 1e-14);
    EXPECT_NEAR(r[1], 1.0 - std::exp(-0.3 * t), 1e-14);
  }
}

// Three classes, chain 1 -> 2 -> 3 (b_21 = 1, b_32 = 1): m_2 = k1/(k2-k1) (e^{-k1 t} - e^{-k2 t}).
TEST(Reference, ThreeClassChainClosedForm) {
  const auto g = make_grid({3e-3, 2e-3, 1e-3});
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(3, 3);
  b(1, 0) = 1.0;
  b(2, 1) = 1.0;
  const double k1 = 0.7, k2 = 0.2;
  const Model model(g, b, {k1, k2, 0.0});
  const Eigen::VectorXd m0 = vec({1.0, 0.0, 0.0});
  for (double t : {0.1, 1.0, 5.0}) {
    const double m2 = k1 / (k2 - k1) * (std::exp(-k1 * t) - std::exp(-k2 * t));
    EXPECT_NEAR(MatrixExponential(model).at(m0, t)[1], m2, 1e-14);
    EXPECT_NEAR(Reid(model, m0).at(t)[1], m2, 1e-14);
  }
}

TEST(Reference, ReidAgreesWithMatrixExponentialForSeparatedRates) {
  const auto g = sqrt2_grid(20);
  const Model model(g, austin_b(g), austin_k(g));
  const Reid reid(model, vec(mono_feed(20)));
  const MatrixExponential ex(model);
  for (double t : {60.0, 600.0, 3600.0}) {
    const double d = (reid.at(t) - ex.at(vec(mono_feed(20)), t)).cwiseAbs().maxCoeff();
    EXPECT_LT(d, 1e-11) << "t = " << t;
  }
}

TEST(Reference, ReidRefusesCloseRatesAndSaysWhy) {
  const auto g = sqrt2_grid(6);
  std::vector<double> k{0.5, 0.4, 0.4 * (1 + 1e-9), 0.2, 0.1, 0.0};
  try {
    Reid(Model(g, austin_b(g), k), vec(mono_feed(6)));
    FAIL();
  } catch (const ReidError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("classes 2 and 3"), std::string::npos) << w;
  }
  // Separated by 1e-4 relative: passes guard (1) but the cancellation guard (2) trips.
  std::vector<double> k2{0.5, 0.4, 0.4 * (1 + 1e-4), 0.4 * (1 - 1e-4), 0.1, 0.0};
  ReidOptions strict;
  strict.max_roundoff = 1e-14;
  EXPECT_THROW(Reid(Model(g, austin_b(g), k2), vec(mono_feed(6)), strict), ReidError);
}
