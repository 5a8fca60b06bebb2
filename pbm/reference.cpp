#include "pbm/reference.hpp"

#include <cmath>
#include <limits>
#include <sstream>
#include <unsupported/Eigen/MatrixFunctions>

#include "pbm/error.hpp"

namespace millsim::pbm {

double eq4_top_class(double m1_0, double k1, double t) { return m1_0 * std::exp(-k1 * t); }  // Eq. 4

MatrixExponential::MatrixExponential(const Model& model, Precision precision)
    : A_(model.system_matrix()), precision_(precision) {}

Eigen::VectorXd MatrixExponential::at(const Eigen::VectorXd& m0, double t) const {
  if (!(t >= 0.0) || !std::isfinite(t)) throw Error("matrix exponential: t must be finite and >= 0");
  if (t == 0.0) return m0;
  if (precision_ == Precision::Extended) {
    using MatL = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
    const MatL At = A_.cast<long double>() * static_cast<long double>(t);
    const MatL E = At.exp();
    return (E * m0.cast<long double>()).cast<double>();
  }
  const Eigen::MatrixXd At = A_ * t;
  const Eigen::MatrixXd E = At.exp();
  return E * m0;
}

Eigen::MatrixXd MatrixExponential::at(const Eigen::VectorXd& m0, const std::vector<double>& times) const {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(times.size()), m0.size());
  for (std::size_t i = 0; i < times.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = at(m0, times[i]).transpose();
  return out;
}

Reid::Reid(const Model& model, const Eigen::VectorXd& m0, const ReidOptions& opt) : k_(model.k()) {
  const Eigen::Index n = k_.size();
  const Eigen::MatrixXd& b = model.b();
  if (m0.size() != n) throw Error("reid: initial state size does not match the model");
  // Guard (1): separation of the rates.
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < i; ++j) {
      const double scale = std::max(std::abs(k_[i]), std::abs(k_[j]));
      if (!(std::abs(k_[i] - k_[j]) > opt.sep_tol * scale) || scale == 0.0) {
        std::ostringstream os;
        os << "reid: classes " << j + 1 << " and " << i + 1 << " have rates " << k_[j] << " and " << k_[i]
           << " 1/s, closer than sep_tol = " << opt.sep_tol
           << " relative; Reid's closed form is undefined or ill-conditioned: use the matrix exponential";
        throw ReidError(os.str());
      }
    }
  }
  a_ = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    double off = 0.0;
    for (Eigen::Index j = 0; j < i; ++j) {
      double s = 0.0;
      for (Eigen::Index l = j; l < i; ++l) s += b(i, l) * k_[l] * a_(l, j);
      a_(i, j) = s / (k_[i] - k_[j]);
      off += a_(i, j);
    }
    a_(i, i) = m0[i] - off;
  }
  // Guard (2): round-off bound of the cancelling sum.
  double worst = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) worst = std::max(worst, a_.row(i).cwiseAbs().sum());
  roundoff_ = std::numeric_limits<double>::epsilon() * worst;
  if (!(roundoff_ <= opt.max_roundoff)) {
    std::ostringstream os;
    os << "reid: coefficients up to " << worst << " cancel; round-off bound " << roundoff_
       << " exceeds max_roundoff = " << opt.max_roundoff
       << " (rates too close for the closed form): use the matrix exponential";
    throw ReidError(os.str());
  }
}

Eigen::VectorXd Reid::at(double t) const {
  const Eigen::VectorXd e = (-k_.array() * t).exp().matrix();
  return a_.triangularView<Eigen::Lower>() * e;
}

Eigen::MatrixXd Reid::at(const std::vector<double>& times) const {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(times.size()), k_.size());
  for (std::size_t i = 0; i < times.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = at(times[i]).transpose();
  return out;
}

}  // namespace millsim::pbm
