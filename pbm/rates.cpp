#include "pbm/rates.hpp"

#include <cmath>
#include <sstream>

#include "pbm/error.hpp"

namespace millsim::pbm {

void validate_rates(const std::vector<double>& k, std::size_t n) {
  if (k.size() != n) {
    throw Error("rates: need one rate per class (" + std::to_string(n) + "), got " +
                std::to_string(k.size()));
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(k[i]) || k[i] < 0.0) {
      std::ostringstream os;
      os << "rates: class " << i + 1 << " has k = " << k[i] << " 1/s; rates must be finite and >= 0";
      throw Error(os.str());
    }
  }
}

TableRates::TableRates(std::vector<double> k) : k_(std::move(k)) { validate_rates(k_, k_.size()); }

std::vector<double> TableRates::rates(const SizeGrid& grid) const {
  validate_rates(k_, grid.size());
  return k_;
}

AustinRates::AustinRates(const AustinParams& p) : p_(p) {
  auto bad = [](const char* what, double v, const char* need) {
    std::ostringstream os;
    os << "austin rates: " << what << " = " << v << ", must be " << need;
    throw Error(os.str());
  };
  if (!std::isfinite(p.a) || !(p.a >= 0.0)) bad("a", p.a, "finite and >= 0");
  if (!std::isfinite(p.alpha)) bad("alpha", p.alpha, "finite");
  if (!std::isfinite(p.x_ref) || !(p.x_ref > 0.0)) bad("x_ref", p.x_ref, "finite and > 0");
  if (std::isnan(p.mu) || !(p.mu > 0.0)) bad("mu", p.mu, "> 0 (infinity: no maximum)");
  if (!std::isfinite(p.Lambda) || !(p.Lambda >= 0.0)) bad("Lambda", p.Lambda, "finite and >= 0");
}

double AustinRates::rate(double x) const {
  const double num = p_.a * std::pow(x / p_.x_ref, p_.alpha);
  const double den = std::isinf(p_.mu) ? 1.0 : 1.0 + std::pow(x / p_.mu, p_.Lambda);
  return num / den;
}

std::vector<double> AustinRates::rates(const SizeGrid& grid) const {
  std::vector<double> k(grid.size());
  for (std::size_t i = 0; i < grid.size(); ++i) k[i] = rate(grid.x[i]);
  validate_rates(k, grid.size());
  return k;
}

}  // namespace millsim::pbm
