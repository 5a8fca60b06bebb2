// PBM accuracy and cost study (issue 2 benchmark; reused by issue 6's accuracy study).
//
// Problem: the README's default PBM case (cases/pbm/austin.toml) scaled to N classes: sizes from 4 mm down to
// 4 mm * 2^-9.5 (N = 20 is the sqrt(2) series), Austin rates (a = 0.1 /min at 1 mm, alpha = 1,
// mu = 3 mm, Lambda = 3), Austin–Luckie b (phi 0.4, gamma 0.9, beta 3.5), mono-sized feed in
// class 1, output every minute for 60 min (61 times).
// For each N in {20, 60, 200} and rtol in {1e-3, ..., 1e-11} (atol = the library default,
// 1e-13) and both linear solvers: max |m - m_ref| over all times and classes, CVODE counters,
// and the wall time of the whole trajectory (median of --repeats runs, default 5).
// Reference m_ref: the matrix exponential (double; ||A t|| <= ~50 here, where it is accurate:
// its distance to the extended-precision exponential, computed once, and to Reid is printed
// too). The cost of the matrix exponential (61 evaluations) and of Reid (coefficients + 61
// evaluations) is timed the same way; Reid's guard verdict is printed beside it.
//
// Output: a human-readable table, then a CSV block (lines after "# CSV") with columns
//   kind,N,rtol,atol,linear_solver,max_abs_err,steps,rhs_evals,jac_evals,lin_setups,err_test_fails,wall_median_s,runs
// kind = cvode | expm | expm_extended | reid (for the references rtol/atol/solver/counters are empty and
// max_abs_err is the distance to the double matrix exponential).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "pbm/breakage.hpp"
#include "pbm/psd.hpp"
#include "pbm/rates.hpp"
#include "pbm/reference.hpp"
#include "pbm/solver.hpp"

using namespace millsim::pbm;

namespace {

double median_time(int runs, const std::function<void()>& f) {
  std::vector<double> t;
  for (int r = 0; r < runs; ++r) {
    const auto a = std::chrono::steady_clock::now();
    f();
    const auto b = std::chrono::steady_clock::now();
    t.push_back(std::chrono::duration<double>(b - a).count());
  }
  std::sort(t.begin(), t.end());
  return t.size() % 2 ? t[t.size() / 2] : 0.5 * (t[t.size() / 2 - 1] + t[t.size() / 2]);
}

Model make_model(std::size_t n) {
  const double top = 4e-3, bottom = 4e-3 * std::pow(2.0, -9.5);
  const SizeGrid g = make_geometric_grid(top, std::pow(top / bottom, 1.0 / double(n - 1)), n);
  AustinParams p;
  p.a = 0.1 / 60.0;
  p.alpha = 1.0;
  p.x_ref = 1e-3;
  p.mu = 3e-3;
  p.Lambda = 3.0;
  return Model(g, AustinLuckie({0.4, 0.9, 3.5}).matrix(g), AustinRates(p).rates(g));
}

// --atol-study: how atol and the non-negativity constraint trade steps against signs and mass,
// on the two hardest test cases (tests/pbm/test_solver.cpp): rates over 9 decades (N = 20,
// k = 1e3 .. 1e-6 1/s, mono feed, 60 log-spaced outputs 1e-5 .. 1e7 s) and integration of the
// default case to 1e6 slowest time constants. rtol = 1e-9; reference: extended-precision
// matrix exponential (double loses ~2^s eps there, reference.hpp).
int atol_study() {
  auto sqrt2 = [](std::size_t n) { return make_geometric_grid(4e-3, std::sqrt(2.0), n); };
  auto logt = [](double a, double b, int n) {
    std::vector<double> t{0.0};
    for (int i = 0; i < n; ++i) t.push_back(a * std::pow(b / a, double(i) / (n - 1)));
    return t;
  };
  const std::size_t n = 20;
  const SizeGrid g = sqrt2(n);
  const Eigen::MatrixXd b = AustinLuckie({0.4, 0.9, 3.5}).matrix(g);
  std::vector<double> kstiff(n, 0.0);
  for (std::size_t i = 0; i + 1 < n; ++i) kstiff[i] = std::pow(10.0, 3.0 - 9.0 * double(i) / double(n - 2));
  AustinParams p;
  p.a = 0.5 / 60.0;
  p.mu = 3e-3;
  p.Lambda = 3.0;
  const Model stiff(g, b, kstiff), deflt(g, b, AustinRates(p).rates(g));
  double kmin = 1e300;
  for (Eigen::Index i = 0; i + 1 < deflt.k().size(); ++i) kmin = std::min(kmin, deflt.k()[i]);
  struct Case {
    const char* name;
    const Model* model;
    std::vector<double> times;
  };
  const Case cases[] = {{"9 decades", &stiff, logt(1e-5, 1e7, 60)},
                        {"to 1e6 tau", &deflt, logt(1e-3 / kmin, 1e6 / kmin, 40)}};
  std::vector<double> m0(n, 0.0);
  m0[0] = 1.0;
  const Eigen::VectorXd m0v = Eigen::Map<const Eigen::VectorXd>(m0.data(), Eigen::Index(n));
  std::printf("case,atol,nonnegative,steps,max_abs_err,max_mass_err,min_m\n");
  for (const Case& c : cases) {
    const Eigen::MatrixXd ref = MatrixExponential(*c.model, Precision::Extended).at(m0v, c.times);
    for (double atol : {1e-10, 1e-11, 1e-12, 1e-13, 1e-14, 1e-16}) {
      for (bool nn : {false, true}) {
        SolverOptions o;
        o.rtol = 1e-9;
        o.atol = atol;
        o.nonnegative = nn;
        const Trajectory tr = solve(*c.model, m0, c.times, o);
        std::printf("%s,%.0e,%d,%ld,%.3e,%.3e,%.3e\n", c.name, atol, int(nn), tr.stats.steps,
                    (tr.mass - ref).cwiseAbs().maxCoeff(), (tr.mass.rowwise().sum().array() - 1.0).abs().maxCoeff(),
                    tr.mass.minCoeff());
      }
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 5;
  std::vector<std::size_t> sizes{20, 60, 200};
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) {
      runs = std::max(1, std::atoi(argv[++i]));
    } else if (!std::strcmp(argv[i], "--sizes") && i + 1 < argc) {
      sizes.clear();
      std::stringstream ss(argv[++i]);
      std::string item;
      while (std::getline(ss, item, ',')) sizes.push_back(std::stoul(item));
    } else if (!std::strcmp(argv[i], "--atol-study")) {
      return atol_study();
    } else {
      std::cerr << "usage: pbm_accuracy [--repeats R (default 5)] [--sizes 20,60,200] | --atol-study\n";
      return 2;
    }
  }
  std::vector<double> times;
  for (int i = 0; i <= 60; ++i) times.push_back(60.0 * i);
  const std::vector<double> rtols{1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11};
  std::ostringstream csv;
  csv << "kind,N,rtol,atol,linear_solver,max_abs_err,steps,rhs_evals,jac_evals,lin_setups,err_test_fails,wall_median_s,runs\n";

  for (std::size_t n : sizes) {
    const Model model = make_model(n);
    std::vector<double> m0(n, 0.0);
    m0[0] = 1.0;
    const Eigen::VectorXd m0v = Eigen::Map<const Eigen::VectorXd>(m0.data(), Eigen::Index(n));
    // References and their cost.
    const MatrixExponential ex(model), exl(model, Precision::Extended);
    Eigen::MatrixXd ref;
    const double t_expm = median_time(runs, [&] { ref = ex.at(m0v, times); });
    Eigen::MatrixXd refl;
    const double t_expml = median_time(1, [&] { refl = exl.at(m0v, times); });  // a sanity check, once
    // Reid: with its default guard; if the guard refuses, the cost and the actual error are
    // still measured with the guard relaxed (max_roundoff 1e-3), and the refusal is reported.
    Eigen::MatrixXd reid_m;
    std::string reid_note = "accepted by guard";
    try {
      Reid r(model, m0v);
    } catch (const ReidError& e) {
      reid_note = std::string("REFUSED by default guard: ") + e.what();
    }
    ReidOptions relaxed;
    relaxed.max_roundoff = 1e-3;
    const double t_reid = median_time(runs, [&] { reid_m = Reid(model, m0v, relaxed).at(times); });
    const double d_l = (refl - ref).cwiseAbs().maxCoeff();
    const double d_r = (reid_m - ref).cwiseAbs().maxCoeff();
    std::printf("\nN = %zu  (61 output times, 0..60 min)\n", n);
    std::printf("  matrix exponential (double)    %10.3e s   reference\n", t_expm);
    const Eigen::VectorXd last = ref.row(ref.rows() - 1).transpose();
    std::printf("  reference d50 at 60 min: %.4f mm, m_1 = %.4e (grid resolution, not solver error)\n",
                d50(model.grid(), cumulative_passing(last)) * 1e3, last[0]);
    std::printf("  matrix exponential (extended)  %10.3e s   |diff| %.2e\n", t_expml, d_l);
    std::printf("  Reid closed form               %10.3e s   |diff| %.2e   %s\n", t_reid, d_r, reid_note.c_str());
    char buf[512];
    std::snprintf(buf, sizeof buf, "expm,%zu,,,,0,,,,,,%.6e,%d\n", n, t_expm, runs);
    csv << buf;
    std::snprintf(buf, sizeof buf, "expm_extended,%zu,,,,%.6e,,,,,,%.6e,1\n", n, d_l, t_expml);
    csv << buf;
    std::snprintf(buf, sizeof buf, "reid,%zu,,,,%.6e,,,,,,%.6e,%d\n", n, d_r, t_reid, runs);
    csv << buf;
    std::printf("  %-8s %-10s %12s %7s %7s %5s %10s %10s\n", "rtol", "solver", "max|err|", "steps", "rhs", "jac",
                "wall [s]", "err/rtol");
    for (double rtol : rtols) {
      for (LinearSolver ls : {LinearSolver::Triangular, LinearSolver::Dense}) {
        SolverOptions o;
        o.rtol = rtol;
        o.linear_solver = ls;
        Trajectory tr;
        const double wall = median_time(runs, [&] { tr = solve(model, m0, times, o); });
        const double err = (tr.mass - ref).cwiseAbs().maxCoeff();
        const char* lsn = ls == LinearSolver::Dense ? "dense" : "triangular";
        std::printf("  %-8.0e %-10s %12.3e %7ld %7ld %5ld %10.3e %10.2f\n", rtol, lsn, err, tr.stats.steps,
                    tr.stats.rhs_evals, tr.stats.jac_evals, wall, err / rtol);
        std::snprintf(buf, sizeof buf, "cvode,%zu,%.0e,%.0e,%s,%.6e,%ld,%ld,%ld,%ld,%ld,%.6e,%d\n", n, rtol, o.atol,
                      lsn, err, tr.stats.steps, tr.stats.rhs_evals, tr.stats.jac_evals, tr.stats.lin_setups,
                      tr.stats.error_test_fails, wall, runs);
        csv << buf;
      }
    }
  }
  std::printf("\n# CSV\n%s", csv.str().c_str());
  return 0;
}
