#include "pbm/grid.hpp"

#include <cmath>
#include <sstream>

#include "pbm/error.hpp"

namespace millsim::pbm {

void validate(const SizeGrid& grid) {
  const auto& x = grid.x;
  if (x.size() < 2) throw Error("size grid: need at least 2 classes, got " + std::to_string(x.size()));
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i]) || !(x[i] > 0.0)) {
      std::ostringstream os;
      os << "size grid: class " << i + 1 << " has size " << x[i] << " m; sizes must be finite and > 0";
      throw Error(os.str());
    }
    if (i > 0 && !(x[i] < x[i - 1])) {
      std::ostringstream os;
      os << "size grid: sizes must be strictly decreasing (coarse -> fine), but class " << i + 1
         << " has " << x[i] << " m, not smaller than class " << i << "'s " << x[i - 1] << " m";
      throw Error(os.str());
    }
  }
}

SizeGrid make_grid(std::vector<double> sizes) {
  SizeGrid g{std::move(sizes)};
  validate(g);
  return g;
}

SizeGrid make_geometric_grid(double top, double ratio, std::size_t count) {
  if (!std::isfinite(top) || !(top > 0.0))
    throw Error("size grid: top size must be finite and > 0, got " + std::to_string(top));
  if (!std::isfinite(ratio) || !(ratio > 1.0))
    throw Error("size grid: ratio must be > 1 (coarse -> fine), got " + std::to_string(ratio));
  if (count < 2) throw Error("size grid: need at least 2 classes, got " + std::to_string(count));
  SizeGrid g;
  g.x.resize(count);
  for (std::size_t i = 0; i < count; ++i) g.x[i] = top * std::pow(ratio, -static_cast<double>(i));
  validate(g);
  return g;
}

void validate_mass_fractions(const std::vector<double>& m0, std::size_t n, double tol) {
  if (m0.size() != n) {
    throw Error("initial mass fractions: need one per class (" + std::to_string(n) + "), got " +
                std::to_string(m0.size()));
  }
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(m0[i]) || m0[i] < 0.0) {
      std::ostringstream os;
      os << "initial mass fractions: class " << i + 1 << " has " << m0[i] << "; must be finite and >= 0";
      throw Error(os.str());
    }
    sum += m0[i];
  }
  if (!(std::abs(sum - 1.0) <= tol)) {
    std::ostringstream os;
    os.precision(12);
    os << "initial mass fractions sum to " << sum << ", not 1 (tolerance " << tol << ")";
    throw Error(os.str());
  }
}

}  // namespace millsim::pbm
