#pragma once
// Size grid of the population balance (science.md §1).
//
// Classes i = 0..N-1 in code (1..N in science.md and in all messages), coarse -> fine.
// Convention used throughout millsim_pbm:
//   x_i  the class size = the UPPER edge (top size, the sieve the class passes) of class i.
//   class i (i < N-1) holds material finer than x_i and coarser than x_{i+1};
//   the finest class N-1 holds everything finer than x_{N-1} (the pan).
// Cumulative passing at x_i is therefore the mass of classes i..N-1 (see psd.hpp).
// Sizes are in metres. The grid is strictly decreasing, finite and positive; every
// constructor validates this and throws pbm::Error naming the first bad class.
#include <cstddef>
#include <vector>

namespace millsim::pbm {

struct SizeGrid {
  std::vector<double> x;  // class sizes (upper edges), m, strictly decreasing
  std::size_t size() const { return x.size(); }
};

// Explicit sizes (m), coarse -> fine. Throws pbm::Error if fewer than 2 classes, a size is not
// finite and > 0, or the sizes are not strictly decreasing ("class 5 (1-based): size 2e-3 m is
// not smaller than class 4's 2e-3 m").
SizeGrid make_grid(std::vector<double> sizes);

// Geometric grid x_i = top * ratio^-i, i = 0..count-1 (ratio > 1, e.g. sqrt(2): a sieve
// series). Throws pbm::Error on top <= 0, ratio <= 1, count < 2, or an underflowing size.
SizeGrid make_geometric_grid(double top, double ratio, std::size_t count);

// Checks the invariants above; throws pbm::Error. Used by the constructors and by Model.
void validate(const SizeGrid& grid);

// Mass fractions m_i(0): finite, >= 0, summing to 1 within `tol`. Throws pbm::Error naming
// the class or the sum. (The caller may normalise first; the library never does silently.)
void validate_mass_fractions(const std::vector<double>& m0, std::size_t n, double tol = 1e-9);

}  // namespace millsim::pbm
