#pragma once
// Derived size-distribution outputs (what a user plots first).
//
// Cumulative passing: with the class sizes x_i as upper edges (grid.hpp),
//     P_i = sum_{l >= i} m_l   = mass fraction finer than x_i (the upper edge of class i),
// so P_1 is the total mass (1 when mass is conserved) and P_N = m_N (the pan). No
// renormalisation is applied.
// d50: the size where P = 0.5 * P_1 (half of the total), by log-linear interpolation between
// the two sieve points (x_{i-1}, P_{i-1}) > half >= (x_i, P_i) found from the coarse end:
//     ln d50 = ln x_{i-1} + (half - P_{i-1}) / (P_i - P_{i-1}) * (ln x_i - ln x_{i-1}).
// If the pan alone holds at least half (P_N >= half), d50 is below the finest size and cannot
// be resolved on the grid: NaN is returned.
#include <Eigen/Dense>
#include <vector>

#include "pbm/grid.hpp"

namespace millsim::pbm {

// P_i for one state m (size N).
Eigen::VectorXd cumulative_passing(const Eigen::VectorXd& m);
// Row-wise for a [times x classes] matrix.
Eigen::MatrixXd cumulative_passing(const Eigen::MatrixXd& mass);

// Quantile size x_q where P = q * P_1 (q in (0, 1)), log-linear; NaN below the finest size.
double quantile_size(const SizeGrid& grid, const Eigen::VectorXd& passing, double q);
inline double d50(const SizeGrid& grid, const Eigen::VectorXd& passing) {
  return quantile_size(grid, passing, 0.5);
}
// d50 per row of a [times x classes] passing matrix.
std::vector<double> d50(const SizeGrid& grid, const Eigen::MatrixXd& passing);

}  // namespace millsim::pbm
