#pragma once
// CVODE (BDF) integration of Eq. 1, dm/dt = A m (model.hpp), with the exact Jacobian A.
//
// - One SUNContext, cvode memory, N_Vectors, SUNMatrix and SUNLinearSolver per Solver, each
//   owned by an RAII handle; every SUNDIALS return code is checked and a failure throws
//   pbm::SolverError "CVODE: <function> failed: <flag name> (<flag>) [<CVODE's message>]".
// - The Jacobian is the constant lower-triangular A, supplied exactly (SUNDenseMatrix).
//   CVODE solves with M = I - gamma A. Two linear solvers:
//     LinearSolver::Dense      SUNDIALS' dense LU (SUNLinSol_Dense): O(N^3) per setup;
//     LinearSolver::Triangular (default) forward substitution on the same dense M, which is
//                              lower triangular with diagonal 1 + gamma k_i >= 1: no pivoting,
//                              no factorisation, O(N^2). docs/accuracy.md compares the two.
// - Rates may change at any time (set_rates: the k refresh of the coupling): CVODE is
//   re-initialised (CVodeReInit) at the current time from the current state.
//
// Mass and sign (docs/accuracy.md): with Finest::Pan every column of A sums to 0, and so the
// columns of the Newton matrix M = I - gamma A sum to 1; every Newton correction then restores
// sum_i m_i to the value the BDF history predicts, so total mass is conserved to round-off
// whatever rtol and atol are (measured: |sum m - 1| < 3e-15 in all tests). Signs are not
// protected that way: a class that is (nearly) empty is resolved only to about atol, and the
// most negative m_i seen is about -0.7 atol (integration to 1e6 slowest time constants). So
// atol must sit below the sign tolerance one wants; the default atol = 1e-13 on mass
// fractions (<= 1) keeps "no m_i < -1e-12" with a factor ~10 margin, at a moderate cost in
// steps (9-decade stiff case, rtol 1e-9: 1600 steps at atol 1e-10, 3000 at 1e-12, 4500 at
// 1e-14).
// `nonnegative` (default off) asks CVODE to enforce m_i >= 0 (CVodeSetConstraints). CVODE
// then alters rejected corrections component-wise, which breaks the exact conservation of
// sum_i m_i (measured: mass error 2.7e-9 instead of 2e-15 on the long-integration case), so
// it is only for users who prefer signs over mass.
#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

#include "pbm/model.hpp"

namespace millsim::pbm {

enum class LinearSolver { Dense, Triangular };

struct SolverOptions {
  double rtol = 1e-8;        // relative tolerance (CVODE's reltol)
  double atol = 1e-13;       // absolute tolerance on mass fractions (CVODE's abstol)
  long max_steps = 100000;   // CVodeSetMaxNumSteps: steps allowed between two outputs
  int max_order = 5;         // BDF order limit, 1..5
  bool nonnegative = false;  // CVodeSetConstraints(m_i >= 0); breaks exact mass conservation
  LinearSolver linear_solver = LinearSolver::Triangular;
};
// Throws pbm::Error unless 0 < rtol < 1, atol >= 0 (finite), max_steps >= 1, 1 <= max_order <= 5.
void validate(const SolverOptions& opt);

// CVODE counters, summed over every re-initialisation.
struct SolverStats {
  long steps = 0;              // CVodeGetNumSteps
  long rhs_evals = 0;          // CVodeGetNumRhsEvals
  long jac_evals = 0;          // CVodeGetNumJacEvals
  long lin_setups = 0;         // CVodeGetNumLinSolvSetups
  long error_test_fails = 0;   // CVodeGetNumErrTestFails
  long nonlin_iters = 0;       // CVodeGetNumNonlinSolvIters
  long nonlin_conv_fails = 0;  // CVodeGetNumNonlinSolvConvFails
  long reinits = 0;            // set_rates calls
};

class Solver {
 public:
  // Starts at t0 (s) from m0 (size N, finite). Throws pbm::Error / pbm::SolverError.
  Solver(Model model, const std::vector<double>& m0, double t0, const SolverOptions& opt);
  ~Solver();
  Solver(const Solver&) = delete;
  Solver& operator=(const Solver&) = delete;
  Solver(Solver&&) noexcept;
  Solver& operator=(Solver&&) noexcept;

  // Integrates to t (s), t >= time(); state() is then m(t). t == time() is a no-op.
  void advance_to(double t);
  // New rates (1/s) from the current time on (validated, finest policy applied); re-initialises
  // CVODE at time() with state().
  void set_rates(const std::vector<double>& k);

  double time() const;
  const Eigen::VectorXd& state() const;
  const Model& model() const;
  SolverStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A change of rates at time t (s): the rates k (1/s) hold from t on.
struct RateChange {
  double t = 0.0;
  std::vector<double> k;
};

struct Trajectory {
  std::vector<double> times;  // s
  Eigen::MatrixXd mass;       // [times x classes], mass fractions
  SolverStats stats;
};

// Integrates from t = 0 and records m at `times` (s, finite, >= 0, strictly increasing; a 0
// gives m0). `changes` (strictly increasing times > 0) replace the rates on the way.
Trajectory solve(const Model& model, const std::vector<double>& m0, const std::vector<double>& times,
                 const SolverOptions& opt, const std::vector<RateChange>& changes = {});

}  // namespace millsim::pbm
