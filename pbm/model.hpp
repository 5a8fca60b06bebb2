#pragma once
// The linear population balance of science.md §1, Eq. 1:
//     dm_i/dt = -k_i m_i + sum_{j<i} b_ij k_j m_j,   i.e.  dm/dt = A m,
//     A = (b - I) diag(k)   (lower triangular; constant between rate refreshes).
//
// The finest class (the pan, grid.hpp) has nowhere to break to. Two documented policies:
//   Finest::Pan  (default) k_N is set to 0 whatever the rate law gave: material in the pan
//                stays there. Every column of A sums to 0, so sum_i m_i is conserved exactly
//                (to round-off in CVODE too, see solver.hpp).
//   Finest::Sink k_N is kept: mass breaking out of the pan leaves the grid (ground below the
//                finest size); sum_i m_i decreases and 1 - sum_i m_i is the sink's mass.
#include <Eigen/Dense>
#include <vector>

#include "pbm/grid.hpp"

namespace millsim::pbm {

enum class Finest { Pan, Sink };

class Model {
 public:
  // Validates grid, b (check_mass_conservation with the default tolerance; b must be N x N)
  // and k (validate_rates), then applies the finest-class policy. Throws pbm::Error.
  Model(SizeGrid grid, Eigen::MatrixXd b, std::vector<double> k, Finest finest = Finest::Pan);

  std::size_t size() const { return grid_.size(); }
  const SizeGrid& grid() const { return grid_; }
  const Eigen::MatrixXd& b() const { return b_; }
  // Rates as used (k_N = 0 under Finest::Pan), 1/s.
  const Eigen::VectorXd& k() const { return k_; }
  Finest finest() const { return finest_; }

  // Replaces the rates (validated, finest policy applied): the k-refresh of the coupling.
  void set_rates(const std::vector<double>& k);

  // A = (b - I) diag(k), 1/s.
  Eigen::MatrixXd system_matrix() const;

 private:
  SizeGrid grid_;
  Eigen::MatrixXd b_;
  Eigen::VectorXd k_;
  Finest finest_;
};

}  // namespace millsim::pbm
