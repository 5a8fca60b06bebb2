#pragma once
// Shared fixtures of the PBM tests: standard grids, rate vectors and models.
#include <cmath>
#include <vector>

#include "pbm/breakage.hpp"
#include "pbm/grid.hpp"
#include "pbm/model.hpp"
#include "pbm/rates.hpp"

namespace millsim::pbm::test {

// N sqrt(2) classes from a 4 mm top size.
inline SizeGrid sqrt2_grid(std::size_t n, double top = 4e-3) { return make_geometric_grid(top, std::sqrt(2.0), n); }

// Austin rates, a = 0.5 /min at 1 mm, alpha = 1, maximum near 3 mm (Lambda = 3).
inline std::vector<double> austin_k(const SizeGrid& g) {
  AustinParams p;
  p.a = 0.5 / 60.0;
  p.alpha = 1.0;
  p.x_ref = 1e-3;
  p.mu = 3e-3;
  p.Lambda = 3.0;
  return AustinRates(p).rates(g);
}

inline Eigen::MatrixXd austin_b(const SizeGrid& g) {
  return AustinLuckie({0.4, 0.9, 3.5}).matrix(g);
}

// Mono-sized feed: everything in class 1.
inline std::vector<double> mono_feed(std::size_t n) {
  std::vector<double> m(n, 0.0);
  m[0] = 1.0;
  return m;
}

inline Eigen::VectorXd vec(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

// n times geometrically spaced in [t0, t1], plus t = 0 first.
inline std::vector<double> log_times(double t0, double t1, int n) {
  std::vector<double> t{0.0};
  for (int i = 0; i < n; ++i) t.push_back(t0 * std::pow(t1 / t0, double(i) / (n - 1)));
  return t;
}
inline std::vector<double> lin_times(double t1, int n) {
  std::vector<double> t;
  for (int i = 0; i <= n; ++i) t.push_back(t1 * i / n);
  return t;
}

}  // namespace millsim::pbm::test
