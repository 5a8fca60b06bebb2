// CVODE integration of Eq. 1 against exact answers: Eq. 4, the matrix exponential, Reid's
// closed form (issue 2, "Must show" items 1-3).
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "helpers.hpp"
#include "pbm/error.hpp"
#include "pbm/reference.hpp"
#include "pbm/solver.hpp"

using namespace millsim::pbm;
using namespace millsim::pbm::test;

namespace {

struct Check {
  double max_err = 0.0;   // max over times and classes of |m - m_expm|
  double max_mass = 0.0;  // max over times of |sum m - 1|
  double min_m = 0.0;     // smallest m_i seen
  SolverStats stats;
};

// Integrates and compares every output with the matrix exponential.
// Stiff cases (||A t|| up to 1e10) need the extended-precision exponential (reference.hpp).
Check run_vs_expm(const Model& model, const std::vector<double>& m0, const std::vector<double>& times,
                  const SolverOptions& opt, Precision prec = Precision::Extended) {
  const Trajectory tr = solve(model, m0, times, opt);
  const MatrixExponential ex(model, prec);
  const Eigen::MatrixXd ref = ex.at(vec(m0), times);
  Check c;
  c.max_err = (tr.mass - ref).cwiseAbs().maxCoeff();
  c.max_mass = (tr.mass.rowwise().sum().array() - 1.0).abs().maxCoeff();
  c.min_m = tr.mass.minCoeff();
  c.stats = tr.stats;
  // The reference itself must conserve mass (a check on the matrix exponential).
  EXPECT_LT((ref.rowwise().sum().array() - 1.0).abs().maxCoeff(), 1e-9) << "matrix exponential lost mass";
  return c;
}

void report(const char* name, const Check& c) {
  std::cout << "[pbm] " << name << ": max |m - expm| = " << c.max_err << ", max |sum m - 1| = " << c.max_mass
            << ", min m = " << c.min_m << ", CVODE steps = " << c.stats.steps
            << ", rhs = " << c.stats.rhs_evals << ", jac = " << c.stats.jac_evals
            << ", err-test fails = " << c.stats.error_test_fails << '\n';
}

// Issue 2 item 3: every hard case at rtol 1e-9 within 1e-7 of the matrix exponential, mass
// within 1e-9, no m_i < -1e-12, and at most a few thousand steps.
void expect_hard_case_ok(const char* name, const Check& c, long max_steps = 3000) {
  report(name, c);
  EXPECT_LT(c.max_err, 1e-7) << name;
  EXPECT_LT(c.max_mass, 1e-9) << name;
  EXPECT_GE(c.min_m, -1e-12) << name;
  EXPECT_GT(c.stats.steps, 0) << name;
  EXPECT_LE(c.stats.steps, max_steps) << name;
}

// rtol 1e-9 with the default atol (1e-13), no constraints.
SolverOptions tight(double rtol = 1e-9) {
  SolverOptions o;
  o.rtol = rtol;
  return o;
}

}  // namespace

// Item 1: mono-sized feed, m_1 follows Eq. 4 within 10 x rtol over [0, 20/k_1].
TEST(Solver, MonoSizedFeedFollowsEq4) {
  const auto g = sqrt2_grid(20);
  const Model model(g, austin_b(g), austin_k(g));
  const double k1 = model.k()[0];
  const auto times = lin_times(20.0 / k1, 200);
  for (double rtol : {1e-4, 1e-6, 1e-8, 1e-10}) {
    SolverOptions o;
    o.rtol = rtol;
    const Trajectory tr = solve(model, mono_feed(20), times, o);
    double worst = 0.0;
    for (std::size_t i = 0; i < times.size(); ++i)
      worst = std::max(worst, std::abs(tr.mass(Eigen::Index(i), 0) - eq4_top_class(1.0, k1, times[i])));
    std::cout << "[pbm] Eq. 4, rtol " << rtol << ": max |m_1 - exp(-k_1 t)| = " << worst
              << " (" << worst / rtol << " x rtol), steps " << tr.stats.steps << '\n';
    EXPECT_LT(worst, 10.0 * rtol) << "rtol " << rtol;
  }
}

// Item 2: Austin b, N = 20, rtol 1e-9: within 1e-7 of the matrix exponential and of Reid.
TEST(Solver, FullSystemMatchesMatrixExponentialAndReid) {
  const auto g = sqrt2_grid(20);
  const Model model(g, austin_b(g), austin_k(g));
  const auto m0 = mono_feed(20);
  const auto times = lin_times(3600.0, 60);  // 0..60 min
  const Check c = run_vs_expm(model, m0, times, tight());
  report("Austin N=20 vs expm", c);
  EXPECT_LT(c.max_err, 1e-7);
  EXPECT_LT(c.max_mass, 1e-9);
  // Reid (rates of this case are well separated: the guard accepts them).
  const Reid reid(model, vec(m0));
  const Trajectory tr = solve(model, m0, times, tight());
  const double err_reid = (tr.mass - reid.at(times)).cwiseAbs().maxCoeff();
  std::cout << "[pbm] Austin N=20 vs Reid: " << err_reid << " (Reid round-off bound " << reid.roundoff_bound() << ")\n";
  EXPECT_LT(err_reid, 1e-7);
}

// Item 3: rates spanning 9 decades (stiff).
TEST(Solver, HardCaseNineDecadesOfRates) {
  const std::size_t n = 20;
  const auto g = sqrt2_grid(n);
  std::vector<double> k(n, 0.0);
  for (std::size_t i = 0; i + 1 < n; ++i) k[i] = std::pow(10.0, 3.0 - 9.0 * double(i) / double(n - 2));  // 1e3 .. 1e-6 1/s
  const Model model(g, austin_b(g), k);
  const auto times = log_times(1e-5, 1e7, 60);  // 1e-2/k_max .. 10/k_min
  std::vector<double> m0(n, 1.0 / double(n));
  // 19 time scales over 12 decades of time: ~330 steps per decade at rtol 1e-9 (measured
  // 3700-4100). An explicit method would need ~k_max t_end = 1e10 steps.
  expect_hard_case_ok("9 decades of rates", run_vs_expm(model, m0, times, tight()), 5000);
  expect_hard_case_ok("9 decades of rates, mono feed", run_vs_expm(model, mono_feed(n), times, tight()), 5000);
}

// Item 3: several classes with exactly equal rates (Reid's formula is undefined here).
TEST(Solver, HardCaseEqualRates) {
  const std::size_t n = 20;
  const auto g = sqrt2_grid(n);
  auto k = austin_k(g);
  for (std::size_t i = 3; i < 9; ++i) k[i] = 2e-3;
  const Model model(g, austin_b(g), k);
  EXPECT_THROW(Reid(model, vec(mono_feed(n))), ReidError);
  expect_hard_case_ok("equal rates", run_vs_expm(model, mono_feed(n), lin_times(7200.0, 40), tight()));
}

// Item 3: k = 0 in the middle and at the end.
TEST(Solver, HardCaseZeroRatesInTheMiddleAndAtTheEnd) {
  const std::size_t n = 20;
  const auto g = sqrt2_grid(n);
  auto k = austin_k(g);
  k[9] = 0.0;       // class 10 never breaks: it only accumulates
  k[n - 2] = 0.0;   // the class above the pan
  k[n - 1] = 0.0;   // the pan
  for (Finest f : {Finest::Pan, Finest::Sink}) {
    const Model model(g, austin_b(g), k, f);
    const Check c = run_vs_expm(model, mono_feed(n), lin_times(36000.0, 40), tight());
    expect_hard_case_ok(f == Finest::Pan ? "k = 0 middle/end (pan)" : "k = 0 middle/end (sink, k_N = 0)", c);
  }
}

// Item 3: N = 200 classes.
TEST(Solver, HardCaseTwoHundredClasses) {
  const std::size_t n = 200;
  const auto g = make_geometric_grid(4e-3, std::pow(2.0, 1.0 / 20.0), n);  // 4 mm .. 4 um
  const Model model(g, austin_b(g), austin_k(g));
  // ||A t|| <= 40 here: the double-precision exponential is accurate (its mass is checked).
  expect_hard_case_ok("N = 200", run_vs_expm(model, mono_feed(n), lin_times(3600.0, 30), tight(), Precision::Double));
}

// Item 3: integration to 1e6 x the slowest time constant.
TEST(Solver, HardCaseVeryLongIntegration) {
  const std::size_t n = 20;
  const auto g = sqrt2_grid(n);
  const Model model(g, austin_b(g), austin_k(g));
  double kmin = 1e300;
  for (Eigen::Index i = 0; i + 1 < model.k().size(); ++i) kmin = std::min(kmin, model.k()[i]);
  const double tau = 1.0 / kmin;
  const auto times = log_times(1e-3 * tau, 1e6 * tau, 40);
  const Check c = run_vs_expm(model, mono_feed(n), times, tight());
  expect_hard_case_ok("t to 1e6 slowest time constants", c);
  // At the end everything is in the pan.
  const Trajectory tr = solve(model, mono_feed(n), {1e6 * tau}, tight());
  EXPECT_NEAR(tr.mass(0, Eigen::Index(n - 1)), 1.0, 1e-9);
}

// Both linear solvers give the same answer (the triangular one is exact forward substitution).
TEST(Solver, DenseAndTriangularLinearSolversAgree) {
  const auto g = sqrt2_grid(20);
  const Model model(g, austin_b(g), austin_k(g));
  SolverOptions a = tight(), b = tight();
  a.linear_solver = LinearSolver::Dense;
  b.linear_solver = LinearSolver::Triangular;
  const Check ca = run_vs_expm(model, mono_feed(20), lin_times(3600.0, 20), a);
  const Check cb = run_vs_expm(model, mono_feed(20), lin_times(3600.0, 20), b);
  EXPECT_LT(ca.max_err, 1e-7);
  EXPECT_LT(cb.max_err, 1e-7);
}

// set_rates (k refresh): equals exp(A2 (t - t1)) exp(A1 t1) m0.
TEST(Solver, RateChangeMatchesPiecewiseMatrixExponential) {
  const auto g = sqrt2_grid(15);
  const auto k1 = austin_k(g);
  std::vector<double> k2 = k1;
  for (double& v : k2) v *= 2.5;
  const Model m1(g, austin_b(g), k1), m2(g, austin_b(g), k2);
  const double t1 = 900.0, t2 = 3600.0;
  const Trajectory tr = solve(m1, mono_feed(15), {0.0, t1, t2}, tight(), {{t1, k2}});
  const Eigen::VectorXd at1 = MatrixExponential(m1).at(vec(mono_feed(15)), t1);
  const Eigen::VectorXd at2 = MatrixExponential(m2).at(at1, t2 - t1);
  EXPECT_LT((tr.mass.row(1).transpose() - at1).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_LT((tr.mass.row(2).transpose() - at2).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_EQ(tr.stats.reinits, 1);
  // The same through the Solver interface directly.
  Solver s(m1, mono_feed(15), 0.0, tight());
  s.advance_to(t1);
  s.set_rates(k2);
  s.advance_to(t2);
  EXPECT_LT((s.state() - at2).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_THROW(s.advance_to(t1), Error);  // backwards
}

// Finest::Sink keeps k_N: the lost mass equals the matrix exponential's.
TEST(Solver, SinkLosesMassExactlyAsTheMatrixExponential) {
  const auto g = sqrt2_grid(10);
  auto k = austin_k(g);
  const Model model(g, austin_b(g), k, Finest::Sink);
  ASSERT_GT(model.k()[9], 0.0);
  const auto times = lin_times(36000.0, 10);
  const Trajectory tr = solve(model, mono_feed(10), times, tight());
  const Eigen::MatrixXd ref = MatrixExponential(model).at(vec(mono_feed(10)), times);
  EXPECT_LT((tr.mass - ref).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_LT(tr.mass.row(10).sum(), 1.0 - 1e-3);  // really lost some
  // Pan policy zeroes k_N.
  EXPECT_EQ(Model(g, austin_b(g), k).k()[9], 0.0);
}

TEST(Solver, BadInputsRefused) {
  const auto g = sqrt2_grid(5);
  const Model model(g, austin_b(g), austin_k(g));
  SolverOptions o;
  o.rtol = 0.0;
  EXPECT_THROW(solve(model, mono_feed(5), {0.0, 1.0}, o), Error);
  EXPECT_THROW(solve(model, mono_feed(5), {0.0, 2.0, 1.0}, SolverOptions{}), Error);  // times not increasing
  EXPECT_THROW(solve(model, mono_feed(4), {1.0}, SolverOptions{}), Error);            // wrong size
  EXPECT_THROW(Model(g, austin_b(sqrt2_grid(6)), austin_k(g)), Error);                // b size
  // CVODE failure is reported with the function name: too few steps allowed.
  o = SolverOptions{};
  o.max_steps = 2;
  try {
    solve(model, mono_feed(5), {0.0, 1e5}, o);
    FAIL();
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("CVode"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("CV_TOO_MUCH_WORK"), std::string::npos) << e.what();
  }
}
