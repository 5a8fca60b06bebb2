#pragma once
// Reference solutions of Eq. 1 (science.md §1), for the tests and the accuracy study.
//
//   eq4_top_class      m_1(t) = m_1(0) exp(-k_1 t)  (Eq. 4): exact for the coarsest class.
//   MatrixExponential  m(t) = exp(A t) m(0), A = (b - I) diag(k) (model.hpp), with Eigen's
//                      unsupported MatrixFunctions (scaling and squaring + Padé). Valid for any
//                      rates, equal or zero rates included.
//   Reid               Reid's (1965) closed form for distinct rates:
//                        m_i(t) = sum_{j<=i} a_ij exp(-k_j t),
//                        a_ij = (sum_{l=j}^{i-1} b_il k_l a_lj) / (k_i - k_j)   (j < i),
//                        a_ii = m_i(0) - sum_{j<i} a_ij.
//                      It breaks down when two rates are close: the a_ij grow like
//                      1/(k_i - k_j) and cancel in the sum. Guard (both checked at
//                      construction, ReidError thrown with the classes and rates):
//                        (1) separation: |k_i - k_j| > sep_tol * max(k_i, k_j) for all j < i
//                            (default sep_tol = 1e-6; equal rates, two zero rates included);
//                        (2) round-off: eps * max_i sum_j |a_ij| <= max_roundoff (default
//                            1e-10), eps = 2.2e-16: a bound on the absolute error that the
//                            cancellation in the sum can cause.
#include <Eigen/Dense>
#include <vector>

#include "pbm/error.hpp"
#include "pbm/model.hpp"

namespace millsim::pbm {

// Eq. 4.
double eq4_top_class(double m1_0, double k1, double t);

// Double-precision scaling and squaring computes a slow mode exp(-k t) as a 2^s-fold square
// of a number within ~k t 2^-s of 1, so its rounding error grows like 2^s eps with
// 2^s ~ ||A t||_1 / 5.4: measured 5e-7 at ||A t|| ~ 1e10 (rates over 9 decades). For stiff
// problems use Precision::Extended (x87 long double, eps 1.1e-19, error ~2^s * 1e-19;
// about 5-10x slower).
enum class Precision { Double, Extended };

class MatrixExponential {
 public:
  explicit MatrixExponential(const Model& model, Precision precision = Precision::Double);
  // m(t) for t >= 0 (s).
  Eigen::VectorXd at(const Eigen::VectorXd& m0, double t) const;
  // Rows: m at each time.
  Eigen::MatrixXd at(const Eigen::VectorXd& m0, const std::vector<double>& times) const;

 private:
  Eigen::MatrixXd A_;
  Precision precision_;
};

struct ReidOptions {
  double sep_tol = 1e-6;
  double max_roundoff = 1e-10;
};

class Reid {
 public:
  // Computes the coefficients a_ij for this initial state; throws ReidError (see above).
  Reid(const Model& model, const Eigen::VectorXd& m0, const ReidOptions& opt = {});
  Eigen::VectorXd at(double t) const;
  Eigen::MatrixXd at(const std::vector<double>& times) const;
  // eps * max_i sum_j |a_ij|: the round-off bound of guard (2).
  double roundoff_bound() const { return roundoff_; }
  const Eigen::MatrixXd& coefficients() const { return a_; }

 private:
  Eigen::VectorXd k_;
  Eigen::MatrixXd a_;  // lower triangular
  double roundoff_ = 0.0;
};

}  // namespace millsim::pbm
