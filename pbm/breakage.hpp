#pragma once
// Breakage distributions b_ij (science.md §1).
//
// b(i, j) (0-based i, j in code; 1-based in messages) is the mass fraction of what breaks out
// of class j that lands in class i. Only i > j is allowed: b is strictly lower triangular,
// fragments are finer than their parent. The cumulative form is
//     B_ij = sum_{l >= i} b_lj  = fraction of broken class-j mass finer than x_i,
// the upper edge of class i (grid.hpp), so B_{j+1,j} = 1 and b_ij = B_ij - B_{i+1,j}, with
// B_{N+1,j} = 0: the finest class (the pan) collects everything finer than x_N.
//
// Mass conservation: every column j < N sums to 1; the finest class N has no column (nothing
// breaks out of the pan; Model forces k_N = 0 unless the caller asks for a sink, model.hpp).
// check_mass_conservation() refuses a b that breaks it, naming the column and its sum.
//
// New distributions: derive from BreakageDistribution and return the N x N matrix for a grid.
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "pbm/grid.hpp"

namespace millsim::pbm {

// Default tolerance on |sum_i b_ij - 1| for columns j < N.
inline constexpr double kColumnSumTol = 1e-6;

class BreakageDistribution {
 public:
  virtual ~BreakageDistribution() = default;
  virtual std::string name() const = 0;
  // N x N matrix (N = grid.size()), zero on and above the diagonal; passes
  // check_mass_conservation(). Throws pbm::Error if the parameters do not fit the grid.
  virtual Eigen::MatrixXd matrix(const SizeGrid& grid) const = 0;
};

// Checks that b is N x N, finite, >= 0, zero on and above the diagonal, and that each column
// j < N sums to 1 within tol (column N, the pan, must be all zero). Throws pbm::Error, e.g.
// "breakage matrix: column 3 (class 3 breaking) sums to 0.9 (expected 1 within 1e-06)".
void check_mass_conservation(const Eigen::MatrixXd& b, double tol = kColumnSumTol);

// Cumulative form: B(i, j) = sum_{l >= i} b(l, j) for i > j, 0 elsewhere.
Eigen::MatrixXd cumulative(const Eigen::MatrixXd& b);

// Austin–Luckie, normalised (depends only on size ratios):
//     B_ij = phi (x_{i-1}/x_j)^gamma + (1 - phi) (x_{i-1}/x_j)^beta,   N >= i > j,
// (1-based, x the class sizes of grid.hpp), B_{N+1,j} = 0. The one-class offset x_{i-1} makes
// B_{j+1,j} = 1 (every broken fragment leaves its parent class); the pan gets B_Nj.
// 0 <= phi <= 1, gamma > 0, beta > 0 (usually beta > gamma: phi is the fines fraction).
struct AustinLuckieParams {
  double phi = 0.5, gamma = 1.0, beta = 4.0;
};
class AustinLuckie final : public BreakageDistribution {
 public:
  explicit AustinLuckie(const AustinLuckieParams& p);  // throws pbm::Error on bad parameters
  std::string name() const override { return "austin_luckie"; }
  Eigen::MatrixXd matrix(const SizeGrid& grid) const override;

 private:
  AustinLuckieParams p_;
};

// Austin–Luckie, non-normalised: phi depends on the parent class,
//     phi_j = phi (x_j/x_1)^-delta,
// and B_ij as above with phi_j in place of phi. delta = 0 is the normalised form. Throws
// pbm::Error naming the class if some phi_j leaves [0, 1] on the given grid.
struct AustinLuckieNonNormalisedParams {
  double phi = 0.5, gamma = 1.0, beta = 4.0, delta = 0.0;
};
class AustinLuckieNonNormalised final : public BreakageDistribution {
 public:
  explicit AustinLuckieNonNormalised(const AustinLuckieNonNormalisedParams& p);
  std::string name() const override { return "austin_luckie_nonnormalised"; }
  Eigen::MatrixXd matrix(const SizeGrid& grid) const override;

 private:
  AustinLuckieNonNormalisedParams p_;
};

// A given matrix (e.g. a CSV file read by the apps layer). It is validated with
// check_mass_conservation(b, tol) when matrix() is called for a grid (size must match); a column
// accepted within tol is then rescaled to sum to exactly 1, so that the model conserves mass to
// round-off (the rescaling is at most tol relative).
class TableBreakage final : public BreakageDistribution {
 public:
  explicit TableBreakage(Eigen::MatrixXd b, double tol = kColumnSumTol);
  std::string name() const override { return "table"; }
  Eigen::MatrixXd matrix(const SizeGrid& grid) const override;

 private:
  Eigen::MatrixXd b_;
  double tol_;
};

// Parses CSV text into a square matrix: rows separated by newlines, values by commas (blank
// lines and lines starting with '#' skipped; whitespace around values ignored). `what` names
// the source in messages ("b.csv: row 3, column 2: 'x' is not a number"). Throws pbm::Error.
Eigen::MatrixXd parse_csv_matrix(const std::string& text, const std::string& what);

}  // namespace millsim::pbm
