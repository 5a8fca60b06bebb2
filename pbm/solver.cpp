#include "pbm/solver.hpp"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include "pbm/error.hpp"

namespace millsim::pbm {

void validate(const SolverOptions& opt) {
  std::ostringstream os;
  if (!(opt.rtol > 0.0 && opt.rtol < 1.0)) os << "rtol = " << opt.rtol << " must be in (0, 1)";
  else if (!std::isfinite(opt.atol) || opt.atol < 0.0) os << "atol = " << opt.atol << " must be finite and >= 0";
  else if (opt.max_steps < 1) os << "max_steps = " << opt.max_steps << " must be >= 1";
  else if (opt.max_order < 1 || opt.max_order > 5) os << "max_order = " << opt.max_order << " must be in [1, 5]";
  else return;
  throw Error("solver options: " + os.str());
}

namespace {

// ---- RAII handles around the SUNDIALS C objects -------------------------------------------
struct ContextDel {
  void operator()(SUNContext c) const { SUNContext_Free(&c); }
};
struct VectorDel {
  void operator()(N_Vector v) const { N_VDestroy(v); }
};
struct MatrixDel {
  void operator()(SUNMatrix m) const { SUNMatDestroy(m); }
};
struct LinSolDel {
  void operator()(SUNLinearSolver s) const { SUNLinSolFree(s); }
};
struct CvodeDel {
  void operator()(void* mem) const { CVodeFree(&mem); }
};
using ContextPtr = std::unique_ptr<std::remove_pointer_t<SUNContext>, ContextDel>;
using VectorPtr = std::unique_ptr<std::remove_pointer_t<N_Vector>, VectorDel>;
using MatrixPtr = std::unique_ptr<std::remove_pointer_t<SUNMatrix>, MatrixDel>;
using LinSolPtr = std::unique_ptr<std::remove_pointer_t<SUNLinearSolver>, LinSolDel>;
using CvodePtr = std::unique_ptr<void, CvodeDel>;

std::string flag_name(int flag) {
  char* s = CVodeGetReturnFlagName(flag);  // malloc'ed by CVODE
  std::string r = s ? s : "?";
  std::free(s);
  return r;
}

// ---- Lower-triangular linear solver (LinearSolver::Triangular) ----------------------------
// CVODE hands us M = I - gamma A in the dense SUNMatrix (column-major). M is lower triangular
// because A is (Eq. 1: fragments only go to finer classes), with M_ii = 1 + gamma k_i >= 1.
// Solve M x = b by column-oriented forward substitution.
SUNLinearSolver_Type tri_gettype(SUNLinearSolver) { return SUNLINEARSOLVER_DIRECT; }
SUNLinearSolver_ID tri_getid(SUNLinearSolver) { return SUNLINEARSOLVER_CUSTOM; }
int tri_setup(SUNLinearSolver, SUNMatrix) { return 0; }
int tri_solve(SUNLinearSolver, SUNMatrix M, N_Vector x, N_Vector b, realtype) {
  const sunindextype n = SUNDenseMatrix_Columns(M);
  realtype* xd = N_VGetArrayPointer(x);
  const realtype* bd = N_VGetArrayPointer(b);
  if (xd != bd) std::memcpy(xd, bd, sizeof(realtype) * static_cast<std::size_t>(n));
  for (sunindextype j = 0; j < n; ++j) {
    const realtype* col = SUNDenseMatrix_Column(M, j);
    const realtype xj = xd[j] / col[j];
    xd[j] = xj;
    if (xj != 0.0)
      for (sunindextype i = j + 1; i < n; ++i) xd[i] -= col[i] * xj;
  }
  return 0;
}
int tri_free(SUNLinearSolver S) {
  SUNLinSolFreeEmpty(S);
  return 0;
}
SUNLinearSolver make_triangular_solver(SUNContext ctx) {
  SUNLinearSolver S = SUNLinSolNewEmpty(ctx);
  if (!S) return nullptr;
  S->ops->gettype = tri_gettype;
  S->ops->getid = tri_getid;
  S->ops->setup = tri_setup;
  S->ops->solve = tri_solve;
  S->ops->free = tri_free;
  return S;
}

}  // namespace

struct Solver::Impl {
  Model model;
  Eigen::MatrixXd A;  // system matrix, column-major (Eq. 1)
  SolverOptions opt;
  double t = 0.0;
  Eigen::VectorXd m;
  SolverStats done;  // counters of finished CVODE segments (before re-initialisations)
  std::string last_msg;
  ContextPtr ctx;
  VectorPtr y, constraints;
  MatrixPtr J;
  LinSolPtr LS;
  CvodePtr mem;

  Impl(Model md, const SolverOptions& o) : model(std::move(md)), A(model.system_matrix()), opt(o) {}

  void check(int flag, const char* fn) const {
    if (flag >= 0) return;
    std::ostringstream os;
    os << "CVODE: " << fn << " failed: " << flag_name(flag) << " (" << flag << ")";
    if (!last_msg.empty()) os << " [" << last_msg << "]";
    throw SolverError(os.str());
  }
  template <class P>
  void check_ptr(const P& p, const char* fn) const {
    if (!p) throw SolverError(std::string("CVODE: ") + fn + " returned NULL (out of memory?)");
  }

  // Eq. 1: ydot = A y, A lower triangular.
  static int rhs(realtype, N_Vector y, N_Vector ydot, void* ud) {
    auto* self = static_cast<Impl*>(ud);
    const Eigen::Index n = self->A.rows();
    Eigen::Map<const Eigen::VectorXd> yv(N_VGetArrayPointer(y), n);
    Eigen::Map<Eigen::VectorXd> dv(N_VGetArrayPointer(ydot), n);
    dv.noalias() = self->A.triangularView<Eigen::Lower>() * yv;
    return 0;
  }
  // Exact Jacobian: J = A (constant).
  static int jac(realtype, N_Vector, N_Vector, SUNMatrix Jm, void* ud, N_Vector, N_Vector, N_Vector) {
    auto* self = static_cast<Impl*>(ud);
    const Eigen::Index n = self->A.rows();
    std::memcpy(SUNDenseMatrix_Data(Jm), self->A.data(), sizeof(realtype) * static_cast<std::size_t>(n * n));
    return 0;
  }
  static void err_handler(int, const char* module, const char* function, char* msg, void* ud) {
    auto* self = static_cast<Impl*>(ud);
    self->last_msg = std::string(module ? module : "") + "/" + (function ? function : "") + ": " +
                     (msg ? msg : "");
  }

  void create(double t0) {
    const sunindextype n = static_cast<sunindextype>(model.size());
    SUNContext c = nullptr;
    check(SUNContext_Create(nullptr, &c), "SUNContext_Create");
    ctx.reset(c);
    y.reset(N_VNew_Serial(n, ctx.get()));
    check_ptr(y, "N_VNew_Serial");
    std::memcpy(N_VGetArrayPointer(y.get()), m.data(), sizeof(realtype) * static_cast<std::size_t>(n));
    mem.reset(CVodeCreate(CV_BDF, ctx.get()));
    check_ptr(mem, "CVodeCreate");
    check(CVodeSetErrHandlerFn(mem.get(), err_handler, this), "CVodeSetErrHandlerFn");
    check(CVodeInit(mem.get(), rhs, t0, y.get()), "CVodeInit");
    check(CVodeSetUserData(mem.get(), this), "CVodeSetUserData");
    check(CVodeSStolerances(mem.get(), opt.rtol, opt.atol), "CVodeSStolerances");
    check(CVodeSetMaxNumSteps(mem.get(), opt.max_steps), "CVodeSetMaxNumSteps");
    check(CVodeSetMaxOrd(mem.get(), opt.max_order), "CVodeSetMaxOrd");
    if (opt.nonnegative) {
      constraints.reset(N_VNew_Serial(n, ctx.get()));
      check_ptr(constraints, "N_VNew_Serial");
      N_VConst(1.0, constraints.get());  // 1.0: m_i >= 0
      check(CVodeSetConstraints(mem.get(), constraints.get()), "CVodeSetConstraints");
    }
    J.reset(SUNDenseMatrix(n, n, ctx.get()));
    check_ptr(J, "SUNDenseMatrix");
    if (opt.linear_solver == LinearSolver::Dense) {
      LS.reset(SUNLinSol_Dense(y.get(), J.get(), ctx.get()));
      check_ptr(LS, "SUNLinSol_Dense");
    } else {
      LS.reset(make_triangular_solver(ctx.get()));
      check_ptr(LS, "SUNLinSolNewEmpty");
    }
    check(CVodeSetLinearSolver(mem.get(), LS.get(), J.get()), "CVodeSetLinearSolver");
    check(CVodeSetJacFn(mem.get(), jac), "CVodeSetJacFn");
  }

  SolverStats current() const {
    SolverStats s;
    check(CVodeGetNumSteps(mem.get(), &s.steps), "CVodeGetNumSteps");
    check(CVodeGetNumRhsEvals(mem.get(), &s.rhs_evals), "CVodeGetNumRhsEvals");
    check(CVodeGetNumJacEvals(mem.get(), &s.jac_evals), "CVodeGetNumJacEvals");
    check(CVodeGetNumLinSolvSetups(mem.get(), &s.lin_setups), "CVodeGetNumLinSolvSetups");
    check(CVodeGetNumErrTestFails(mem.get(), &s.error_test_fails), "CVodeGetNumErrTestFails");
    check(CVodeGetNumNonlinSolvIters(mem.get(), &s.nonlin_iters), "CVodeGetNumNonlinSolvIters");
    check(CVodeGetNumNonlinSolvConvFails(mem.get(), &s.nonlin_conv_fails), "CVodeGetNumNonlinSolvConvFails");
    return s;
  }
};

Solver::Solver(Model model, const std::vector<double>& m0, double t0, const SolverOptions& opt)
    : impl_(std::make_unique<Impl>(std::move(model), opt)) {
  validate(opt);
  const std::size_t n = impl_->model.size();
  if (m0.size() != n)
    throw Error("solver: initial state has " + std::to_string(m0.size()) + " values, the model " +
                std::to_string(n) + " classes");
  if (!std::isfinite(t0)) throw Error("solver: t0 must be finite");
  impl_->m = Eigen::Map<const Eigen::VectorXd>(m0.data(), static_cast<Eigen::Index>(n));
  if (!impl_->m.allFinite()) throw Error("solver: initial state must be finite");
  impl_->t = t0;
  impl_->create(t0);
}

Solver::~Solver() = default;
Solver::Solver(Solver&&) noexcept = default;
Solver& Solver::operator=(Solver&&) noexcept = default;

void Solver::advance_to(double t) {
  Impl& s = *impl_;
  if (!std::isfinite(t) || t < s.t) {
    std::ostringstream os;
    os << "solver: cannot advance to t = " << t << " s from t = " << s.t << " s";
    throw Error(os.str());
  }
  if (t == s.t) return;
  realtype tret = s.t;
  s.last_msg.clear();
  s.check(CVode(s.mem.get(), t, s.y.get(), &tret, CV_NORMAL), "CVode");
  s.t = t;
  const Eigen::Index n = static_cast<Eigen::Index>(s.model.size());
  s.m = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(s.y.get()), n);
}

void Solver::set_rates(const std::vector<double>& k) {
  Impl& s = *impl_;
  s.model.set_rates(k);
  s.A = s.model.system_matrix();
  const SolverStats c = s.current();
  s.done.steps += c.steps;
  s.done.rhs_evals += c.rhs_evals;
  s.done.jac_evals += c.jac_evals;
  s.done.lin_setups += c.lin_setups;
  s.done.error_test_fails += c.error_test_fails;
  s.done.nonlin_iters += c.nonlin_iters;
  s.done.nonlin_conv_fails += c.nonlin_conv_fails;
  s.done.reinits += 1;
  std::memcpy(N_VGetArrayPointer(s.y.get()), s.m.data(), sizeof(realtype) * s.model.size());
  s.check(CVodeReInit(s.mem.get(), s.t, s.y.get()), "CVodeReInit");
}

double Solver::time() const { return impl_->t; }
const Eigen::VectorXd& Solver::state() const { return impl_->m; }
const Model& Solver::model() const { return impl_->model; }

SolverStats Solver::stats() const {
  SolverStats s = impl_->current();
  const SolverStats& d = impl_->done;
  s.steps += d.steps;
  s.rhs_evals += d.rhs_evals;
  s.jac_evals += d.jac_evals;
  s.lin_setups += d.lin_setups;
  s.error_test_fails += d.error_test_fails;
  s.nonlin_iters += d.nonlin_iters;
  s.nonlin_conv_fails += d.nonlin_conv_fails;
  s.reinits = d.reinits;
  return s;
}

Trajectory solve(const Model& model, const std::vector<double>& m0, const std::vector<double>& times,
                 const SolverOptions& opt, const std::vector<RateChange>& changes) {
  for (std::size_t i = 0; i < times.size(); ++i) {
    if (!std::isfinite(times[i]) || times[i] < 0.0 || (i > 0 && !(times[i] > times[i - 1]))) {
      std::ostringstream os;
      os << "output times: time " << i + 1 << " (" << times[i]
         << " s) must be finite, >= 0 and greater than the one before";
      throw Error(os.str());
    }
  }
  for (std::size_t i = 0; i < changes.size(); ++i) {
    if (!std::isfinite(changes[i].t) || !(changes[i].t > 0.0) ||
        (i > 0 && !(changes[i].t > changes[i - 1].t))) {
      std::ostringstream os;
      os << "rate changes: change " << i + 1 << " at t = " << changes[i].t
         << " s must be > 0 and later than the one before";
      throw Error(os.str());
    }
  }
  Solver solver(model, m0, 0.0, opt);
  Trajectory tr;
  tr.times = times;
  tr.mass.resize(static_cast<Eigen::Index>(times.size()), static_cast<Eigen::Index>(model.size()));
  std::size_t c = 0;
  for (std::size_t i = 0; i < times.size(); ++i) {
    while (c < changes.size() && changes[c].t <= times[i]) {
      solver.advance_to(changes[c].t);
      solver.set_rates(changes[c].k);
      ++c;
    }
    solver.advance_to(times[i]);
    tr.mass.row(static_cast<Eigen::Index>(i)) = solver.state().transpose();
  }
  tr.stats = solver.stats();
  return tr;
}

}  // namespace millsim::pbm
