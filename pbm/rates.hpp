#pragma once
// Specific breakage rates k_i (1/s), science.md §1.
//
// The population balance takes a plain vector k (one entry per class, 1/s) and does not care
// where it comes from. A RateLaw is one way to make that vector from the size grid; add a new
// law by deriving from RateLaw (DEM-derived rates come from millsim_coupling instead and are
// handed over as a vector). validate_rates() is what every consumer calls.
#include <memory>
#include <string>
#include <vector>

#include "pbm/grid.hpp"

namespace millsim::pbm {

// k_i finite and >= 0 for every class; size equal to the grid. Throws pbm::Error naming the
// first bad class (1-based) and its value (negative, NaN, infinite).
void validate_rates(const std::vector<double>& k, std::size_t n);

class RateLaw {
 public:
  virtual ~RateLaw() = default;
  virtual std::string name() const = 0;
  // One rate per class of `grid`, 1/s, validated.
  virtual std::vector<double> rates(const SizeGrid& grid) const = 0;
};

// A table of rates, 1/s, one per class.
class TableRates final : public RateLaw {
 public:
  explicit TableRates(std::vector<double> k);
  std::string name() const override { return "table"; }
  std::vector<double> rates(const SizeGrid& grid) const override;

 private:
  std::vector<double> k_;
};

// Austin's empirical law (science.md §1), with an explicit reference size so that a has the
// unit of a rate:
//     k_i = a (x_i/x_ref)^alpha / (1 + (x_i/mu)^Lambda)
// a (1/s) > 0, alpha finite, x_ref (m) > 0; mu (m) > 0 and Lambda >= 0 give the maximum of k
// at coarse sizes (Austin's correction for particles too large to be nipped by the media).
// Without a maximum (mu = +infinity) the denominator is 1.
struct AustinParams {
  double a = 0.0;        // 1/s
  double alpha = 1.0;    // -
  double x_ref = 1e-3;   // m
  double mu = 0.0;       // m; std::numeric_limits<double>::infinity() for no maximum
  double Lambda = 0.0;   // -
};

class AustinRates final : public RateLaw {
 public:
  explicit AustinRates(const AustinParams& p);  // throws pbm::Error on out-of-range parameters
  std::string name() const override { return "austin"; }
  std::vector<double> rates(const SizeGrid& grid) const override;
  // k at one size x (m), 1/s.
  double rate(double x) const;

 private:
  AustinParams p_;
};

}  // namespace millsim::pbm
