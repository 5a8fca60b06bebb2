#include "pbm/breakage.hpp"

#include <cmath>
#include <sstream>

#include "pbm/error.hpp"

namespace millsim::pbm {

void check_mass_conservation(const Eigen::MatrixXd& b, double tol) {
  const Eigen::Index n = b.rows();
  if (b.cols() != n || n < 2) {
    std::ostringstream os;
    os << "breakage matrix: must be square N x N with N >= 2, got " << b.rows() << " x " << b.cols();
    throw Error(os.str());
  }
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index i = 0; i < n; ++i) {
      const double v = b(i, j);
      if (!std::isfinite(v) || v < 0.0 || (i <= j && v != 0.0)) {
        std::ostringstream os;
        os << "breakage matrix: b(" << i + 1 << ", " << j + 1 << ") = " << v << "; ";
        if (i <= j)
          os << "entries on and above the diagonal must be 0 (fragments are finer than their parent)";
        else
          os << "entries must be finite and >= 0";
        throw Error(os.str());
      }
    }
  }
  for (Eigen::Index j = 0; j + 1 < n; ++j) {
    const double s = b.col(j).sum();
    if (!(std::abs(s - 1.0) <= tol)) {
      std::ostringstream os;
      os.precision(10);
      os << "breakage matrix: column " << j + 1 << " (class " << j + 1 << " breaking) sums to " << s
         << ", expected 1 within " << tol << " (mass conservation)";
      throw Error(os.str());
    }
  }
}

Eigen::MatrixXd cumulative(const Eigen::MatrixXd& b) {
  const Eigen::Index n = b.rows();
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index j = 0; j < n; ++j) {
    double acc = 0.0;
    for (Eigen::Index i = n - 1; i > j; --i) {
      acc += b(i, j);
      B(i, j) = acc;
    }
  }
  return B;
}

namespace {

void check_al(double phi, double gamma, double beta, const char* who) {
  auto bad = [who](const char* what, double v, const char* need) {
    std::ostringstream os;
    os << who << ": " << what << " = " << v << ", must be " << need;
    throw Error(os.str());
  };
  if (!(phi >= 0.0 && phi <= 1.0)) bad("phi", phi, "in [0, 1]");
  if (!std::isfinite(gamma) || !(gamma > 0.0)) bad("gamma", gamma, "finite and > 0");
  if (!std::isfinite(beta) || !(beta > 0.0)) bad("beta", beta, "finite and > 0");
}

// b from the Austin–Luckie cumulative form with a per-column phi_j (science.md §1):
// B_ij = phi_j r^gamma + (1 - phi_j) r^beta, r = x_{i-1}/x_j (1-based), b_ij = B_ij - B_{i+1,j}.
// 0-based: row i > j uses r = x[i-1]/x[j]; B for row N is 0.
Eigen::MatrixXd austin_luckie_matrix(const SizeGrid& g, const std::vector<double>& phi, double gamma,
                                     double beta) {
  const Eigen::Index n = static_cast<Eigen::Index>(g.size());
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index j = 0; j + 1 < n; ++j) {
    auto B = [&](Eigen::Index i) {  // i in (j, n]; i == n is the virtual class below the pan
      if (i >= n) return 0.0;
      const double r = g.x[i - 1] / g.x[j];
      return phi[j] * std::pow(r, gamma) + (1.0 - phi[j]) * std::pow(r, beta);
    };
    for (Eigen::Index i = j + 1; i < n; ++i) b(i, j) = B(i) - B(i + 1);
  }
  return b;
}

}  // namespace

AustinLuckie::AustinLuckie(const AustinLuckieParams& p) : p_(p) {
  check_al(p.phi, p.gamma, p.beta, "austin_luckie breakage");
}

Eigen::MatrixXd AustinLuckie::matrix(const SizeGrid& grid) const {
  validate(grid);
  const std::vector<double> phi(grid.size(), p_.phi);
  Eigen::MatrixXd b = austin_luckie_matrix(grid, phi, p_.gamma, p_.beta);
  check_mass_conservation(b);
  return b;
}

AustinLuckieNonNormalised::AustinLuckieNonNormalised(const AustinLuckieNonNormalisedParams& p) : p_(p) {
  check_al(p.phi, p.gamma, p.beta, "austin_luckie_nonnormalised breakage");
  if (!std::isfinite(p.delta)) throw Error("austin_luckie_nonnormalised breakage: delta must be finite");
}

Eigen::MatrixXd AustinLuckieNonNormalised::matrix(const SizeGrid& grid) const {
  validate(grid);
  std::vector<double> phi(grid.size());
  for (std::size_t j = 0; j < grid.size(); ++j) {
    phi[j] = p_.phi * std::pow(grid.x[j] / grid.x[0], -p_.delta);  // phi_j = phi (x_j/x_1)^-delta
    if (j + 1 < grid.size() && !(phi[j] >= 0.0 && phi[j] <= 1.0)) {
      std::ostringstream os;
      os << "austin_luckie_nonnormalised breakage: phi_j = phi (x_j/x_1)^-delta = " << phi[j]
         << " for class " << j + 1 << " (x = " << grid.x[j] << " m) is outside [0, 1]; reduce phi or delta";
      throw Error(os.str());
    }
  }
  Eigen::MatrixXd b = austin_luckie_matrix(grid, phi, p_.gamma, p_.beta);
  check_mass_conservation(b);
  return b;
}

TableBreakage::TableBreakage(Eigen::MatrixXd b, double tol) : b_(std::move(b)), tol_(tol) {
  check_mass_conservation(b_, tol_);
  for (Eigen::Index j = 0; j + 1 < b_.cols(); ++j) b_.col(j) /= b_.col(j).sum();
}

Eigen::MatrixXd TableBreakage::matrix(const SizeGrid& grid) const {
  if (static_cast<std::size_t>(b_.rows()) != grid.size()) {
    std::ostringstream os;
    os << "table breakage: matrix is " << b_.rows() << " x " << b_.cols() << " but the grid has "
       << grid.size() << " classes";
    throw Error(os.str());
  }
  return b_;
}

Eigen::MatrixXd parse_csv_matrix(const std::string& text, const std::string& what) {
  std::vector<std::vector<double>> rows;
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::vector<double> row;
    std::size_t pos = 0;
    int col = 0;
    while (true) {
      ++col;
      const std::size_t comma = line.find(',', pos);
      std::string cell = line.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
      const auto a = cell.find_first_not_of(" \t\r");
      const auto z = cell.find_last_not_of(" \t\r");
      cell = a == std::string::npos ? std::string() : cell.substr(a, z - a + 1);
      std::size_t used = 0;
      double v = 0.0;
      bool ok = !cell.empty();
      if (ok) {
        try {
          v = std::stod(cell, &used);
        } catch (const std::exception&) {
          ok = false;
        }
      }
      if (!ok || used != cell.size()) {
        std::ostringstream os;
        os << what << ": line " << lineno << ", column " << col << ": '" << cell << "' is not a number";
        throw Error(os.str());
      }
      row.push_back(v);
      if (comma == std::string::npos) break;
      pos = comma + 1;
    }
    if (!rows.empty() && row.size() != rows.front().size()) {
      std::ostringstream os;
      os << what << ": line " << lineno << " has " << row.size() << " values, the first row has "
         << rows.front().size();
      throw Error(os.str());
    }
    rows.push_back(std::move(row));
  }
  if (rows.empty()) throw Error(what + ": no data rows");
  if (rows.size() != rows.front().size()) {
    std::ostringstream os;
    os << what << ": matrix must be square (N x N), got " << rows.size() << " rows of "
       << rows.front().size() << " values";
    throw Error(os.str());
  }
  const Eigen::Index n = static_cast<Eigen::Index>(rows.size());
  Eigen::MatrixXd m(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j) m(i, j) = rows[i][j];
  return m;
}

}  // namespace millsim::pbm
