#include "pbm/psd.hpp"

#include <cmath>
#include <limits>

#include "pbm/error.hpp"

namespace millsim::pbm {

Eigen::VectorXd cumulative_passing(const Eigen::VectorXd& m) {
  Eigen::VectorXd P(m.size());
  double acc = 0.0;
  for (Eigen::Index i = m.size() - 1; i >= 0; --i) {
    acc += m[i];
    P[i] = acc;
  }
  return P;
}

Eigen::MatrixXd cumulative_passing(const Eigen::MatrixXd& mass) {
  Eigen::MatrixXd P(mass.rows(), mass.cols());
  for (Eigen::Index r = 0; r < mass.rows(); ++r) P.row(r) = cumulative_passing(Eigen::VectorXd(mass.row(r).transpose())).transpose();
  return P;
}

double quantile_size(const SizeGrid& grid, const Eigen::VectorXd& P, double q) {
  if (static_cast<std::size_t>(P.size()) != grid.size()) throw Error("quantile_size: passing and grid sizes differ");
  if (!(q > 0.0 && q < 1.0)) throw Error("quantile_size: q must be in (0, 1)");
  const double target = q * P[0];
  const Eigen::Index n = P.size();
  for (Eigen::Index i = 1; i < n; ++i) {
    if (P[i] <= target) {
      const double l0 = std::log(grid.x[i - 1]), l1 = std::log(grid.x[i]);
      const double dP = P[i] - P[i - 1];
      const double f = dP != 0.0 ? (target - P[i - 1]) / dP : 0.0;
      return std::exp(l0 + f * (l1 - l0));
    }
  }
  return std::numeric_limits<double>::quiet_NaN();
}

std::vector<double> d50(const SizeGrid& grid, const Eigen::MatrixXd& passing) {
  std::vector<double> out(static_cast<std::size_t>(passing.rows()));
  for (Eigen::Index r = 0; r < passing.rows(); ++r)
    out[static_cast<std::size_t>(r)] = quantile_size(grid, passing.row(r).transpose(), 0.5);
  return out;
}

}  // namespace millsim::pbm
