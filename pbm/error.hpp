#pragma once
// Errors thrown by the population-balance library.
//
// pbm::Error is the base of everything millsim_pbm throws for bad input (a grid that is not
// strictly decreasing, a negative rate, a b column that does not sum to 1, ...). The apps
// layer catches it and re-throws it as io::CaseError naming the case file and key.
// pbm::SolverError is a failed SUNDIALS call (the function name and its return flag are in
// the message); pbm::ReidError is Reid's closed form refusing an ill-conditioned problem.
#include <stdexcept>
#include <string>

namespace millsim::pbm {

struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct SolverError : Error {
  using Error::Error;
};

struct ReidError : Error {
  using Error::Error;
};

}  // namespace millsim::pbm
