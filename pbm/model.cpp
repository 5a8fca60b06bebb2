#include "pbm/model.hpp"

#include "pbm/breakage.hpp"
#include "pbm/error.hpp"
#include "pbm/rates.hpp"

namespace millsim::pbm {

Model::Model(SizeGrid grid, Eigen::MatrixXd b, std::vector<double> k, Finest finest)
    : grid_(std::move(grid)), b_(std::move(b)), finest_(finest) {
  validate(grid_);
  if (static_cast<std::size_t>(b_.rows()) != grid_.size() || b_.cols() != b_.rows()) {
    throw Error("model: breakage matrix is " + std::to_string(b_.rows()) + " x " +
                std::to_string(b_.cols()) + " but the grid has " + std::to_string(grid_.size()) +
                " classes");
  }
  check_mass_conservation(b_);
  set_rates(k);
}

void Model::set_rates(const std::vector<double>& k) {
  validate_rates(k, grid_.size());
  k_ = Eigen::Map<const Eigen::VectorXd>(k.data(), static_cast<Eigen::Index>(k.size()));
  if (finest_ == Finest::Pan) k_[k_.size() - 1] = 0.0;
}

Eigen::MatrixXd Model::system_matrix() const {
  Eigen::MatrixXd A = b_ * k_.asDiagonal();  // A_ij = b_ij k_j (i > j): Eq. 1 birth term
  A.diagonal() -= k_;                        // A_ii = -k_i: Eq. 1 death term
  return A;
}

}  // namespace millsim::pbm
