// Least-squares fit of f_Mat and xE_m,min (see fit.hpp for the method and its reasons).
#include "coupling/fit.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace millsim::coupling {

namespace {
constexpr double kPerMin = 60.0;  // absolute residuals are reported in 1/min

const char* nlopt_status(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS: return "success";
    case nlopt::STOPVAL_REACHED: return "stopval_reached";
    case nlopt::FTOL_REACHED: return "ftol_reached";
    case nlopt::XTOL_REACHED: return "xtol_reached";
    case nlopt::MAXEVAL_REACHED: return "maxeval_reached";
    case nlopt::MAXTIME_REACHED: return "maxtime_reached";
    default: return "failure";
  }
}

struct Objective {
  const std::vector<FitCase>* cases;
  Residual residual;
  int evals = 0;
};

// NLopt works on (log10 f, log10 T): both may sit anywhere in several decades (a DEM
// threshold can be orders of magnitude below the literature value, and on a linear T axis the
// objective is flat -- every k = 0 -- over almost all of [0, t_hi]). T = 0 is represented by
// the floor 1e-8 t_hi (or t_lo if larger).
double nlopt_objective(const std::vector<double>& x, std::vector<double>& grad, void* data) {
  auto* o = static_cast<Objective*>(data);
  if (!grad.empty()) throw std::logic_error("derivative-free objective");
  ++o->evals;
  return fit_ssr(*o->cases, o->residual, std::pow(10.0, x[0]), std::pow(10.0, x[1]));
}
}  // namespace

const char* residual_name(Residual r) { return r == Residual::Relative ? "relative" : "absolute"; }

double fit_residual(Residual r, double k_pred, double k_meas) {
  if (r == Residual::Relative) return (k_pred - k_meas) / k_meas;
  return (k_pred - k_meas) * kPerMin;
}

double fit_ssr(const std::vector<FitCase>& cases, Residual r, double f_mat, double xe_min) {
  double s = 0;
  for (const auto& c : cases) {
    const double res = fit_residual(r, f_mat * c.contributions.g(xe_min), c.k_measured);
    s += res * res;
  }
  return s;
}

double best_f_mat(const std::vector<FitCase>& cases, Residual r, double xe_min, double f_lo,
                  double f_hi, double f_if_degenerate) {
  // SSR(f) = sum_c w_c (f g_c - k_c)^2 with w_c = 1/k_c^2 (relative) or 60^2 (absolute, 1/min).
  double num = 0, den = 0;
  for (const auto& c : cases) {
    const double w = r == Residual::Relative ? 1.0 / (c.k_measured * c.k_measured) : kPerMin * kPerMin;
    const double g = c.contributions.g(xe_min);
    num += w * g * c.k_measured;
    den += w * g * g;
  }
  const double f = den > 0 ? num / den : f_if_degenerate;  // all g = 0: SSR independent of f
  return std::clamp(f, f_lo, f_hi);
}

FitResult fit_constants(const std::vector<FitCase>& cases, const FitOptions& opt) {
  if (cases.empty()) throw std::invalid_argument("fit: no cases");
  for (const auto& c : cases)
    if (!(c.k_measured > 0.0)) throw std::invalid_argument("fit: case '" + c.name + "' has measured k <= 0");
  if (!(opt.f_lo > 0.0 && opt.f_hi > opt.f_lo)) throw std::invalid_argument("fit: bad f_Mat bounds");
  if (!(opt.t_lo >= 0.0 && opt.t_hi > opt.t_lo)) throw std::invalid_argument("fit: bad xE_m,min bounds");
  if (opt.grid_points < 3) throw std::invalid_argument("fit: grid_points < 3");

  FitResult res;
  res.residual = opt.residual;
  const double f0 = std::clamp(opt.start.f_mat, opt.f_lo, opt.f_hi);
  const double t0 = std::clamp(opt.start.xe_min, opt.t_lo, opt.t_hi);
  res.start = {"literature start", f0, t0, fit_ssr(cases, opt.residual, f0, t0), 1, "ok"};

  // 1) Profile: closed-form f*(T) on a dense grid, then golden section around the best point.
  int evals = 0;
  auto profile = [&](double t) {
    ++evals;
    const double f = best_f_mat(cases, opt.residual, t, opt.f_lo, opt.f_hi, f0);
    return fit_ssr(cases, opt.residual, f, t);
  };
  // Grid: half uniform over [t_lo, t_hi], half log-spaced over [max(t_lo, 1e-6 t_hi), t_hi]
  // (thresholds of very different magnitudes are resolved alike).
  const int nu = opt.grid_points / 2 + 1, nl = opt.grid_points - nu;
  for (int i = 0; i < nu; ++i) res.profile_t.push_back(opt.t_lo + (opt.t_hi - opt.t_lo) * i / (nu - 1));
  const double l0 = std::log(std::max(opt.t_lo, 1e-6 * opt.t_hi)), l1 = std::log(opt.t_hi);
  for (int i = 0; i < nl; ++i) res.profile_t.push_back(std::exp(l0 + (l1 - l0) * i / std::max(nl - 1, 1)));
  std::sort(res.profile_t.begin(), res.profile_t.end());
  res.profile_t.erase(std::unique(res.profile_t.begin(), res.profile_t.end()), res.profile_t.end());
  const int n = static_cast<int>(res.profile_t.size());
  res.profile_ssr.resize(n);
  int ib = 0;
  for (int i = 0; i < n; ++i) {
    res.profile_ssr[i] = profile(res.profile_t[i]);
    if (res.profile_ssr[i] < res.profile_ssr[ib]) ib = i;
  }
  double a = res.profile_t[std::max(ib - 1, 0)], b = res.profile_t[std::min(ib + 1, n - 1)];
  const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
  double c1 = b - phi * (b - a), c2 = a + phi * (b - a);
  double p1 = profile(c1), p2 = profile(c2);
  for (int it = 0; it < 200 && (b - a) > 1e-14 * std::max(1.0, std::abs(b)); ++it) {
    if (p1 <= p2) { b = c2; c2 = c1; p2 = p1; c1 = b - phi * (b - a); p1 = profile(c1); }
    else          { a = c1; c1 = c2; p1 = p2; c2 = a + phi * (b - a); p2 = profile(c2); }
  }
  double tp = p1 <= p2 ? c1 : c2, sp = std::min(p1, p2);
  if (res.profile_ssr[ib] < sp) { tp = res.profile_t[ib]; sp = res.profile_ssr[ib]; }
  const double fp = best_f_mat(cases, opt.residual, tp, opt.f_lo, opt.f_hi, f0);
  res.methods.push_back({"profile (grid + golden section, closed-form f_Mat)", fp, tp,
                         fit_ssr(cases, opt.residual, fp, tp), evals, "ok"});

  // 2) NLopt on both parameters: DIRECT-L (global) then BOBYQA (local polish).
  const double t_floor = std::max(opt.t_lo, 1e-8 * opt.t_hi);
  const std::vector<double> lb = {std::log10(opt.f_lo), std::log10(t_floor)},
                            ub = {std::log10(opt.f_hi), std::log10(opt.t_hi)};
  const double lt0 = std::log10(std::max(t0, t_floor));
  auto run_local = [&](std::vector<double> x, Objective& o, nlopt::result& rc) {
    nlopt::opt loc(nlopt::LN_BOBYQA, 2);
    loc.set_lower_bounds(lb);
    loc.set_upper_bounds(ub);
    loc.set_min_objective(nlopt_objective, &o);
    loc.set_xtol_rel(1e-10);
    loc.set_ftol_abs(1e-16);
    loc.set_maxeval(opt.nlopt_maxeval);
    loc.set_initial_step(std::vector<double>{0.05 * (ub[0] - lb[0]), 0.05 * (ub[1] - lb[1])});
    double f = 0;
    try { rc = loc.optimize(x, f); } catch (const nlopt::roundoff_limited&) { rc = nlopt::SUCCESS; }
    return x;
  };
  {
    Objective o{&cases, opt.residual};
    nlopt::opt glob(nlopt::GN_DIRECT_L, 2);
    glob.set_lower_bounds(lb);
    glob.set_upper_bounds(ub);
    glob.set_min_objective(nlopt_objective, &o);
    glob.set_maxeval(opt.nlopt_maxeval);
    std::vector<double> x = {std::log10(f0), lt0};
    double f = 0;
    nlopt::result rc = nlopt::FAILURE;
    try { rc = glob.optimize(x, f); } catch (const nlopt::roundoff_limited&) { rc = nlopt::SUCCESS; }
    x = run_local(x, o, rc);
    const double fm = std::pow(10.0, x[0]), tm = std::pow(10.0, x[1]);
    res.methods.push_back({"NLopt GN_DIRECT_L + LN_BOBYQA (log10 f, log10 xE)", fm, tm,
                           fit_ssr(cases, opt.residual, fm, tm), o.evals, nlopt_status(rc)});
  }
  {
    Objective o{&cases, opt.residual};
    nlopt::result rc = nlopt::FAILURE;
    auto x = run_local({std::log10(f0), lt0}, o, rc);
    const double fm = std::pow(10.0, x[0]), tm = std::pow(10.0, x[1]);
    res.methods.push_back({"NLopt LN_BOBYQA from literature start", fm, tm,
                           fit_ssr(cases, opt.residual, fm, tm), o.evals, nlopt_status(rc)});
  }
  res.best = *std::min_element(res.methods.begin(), res.methods.end(),
                               [](const FitPoint& p, const FitPoint& q) { return p.ssr < q.ssr; });

  for (const auto& c : cases) {
    const double k = res.best.f_mat * c.contributions.g(res.best.xe_min);
    res.k_predicted.push_back(k);
    res.residuals.push_back(fit_residual(opt.residual, k, c.k_measured));
  }

  // Shape of the objective near the optimum: 5 x 5 grid, relative steps in f and T
  // (for T = 0 the step is relative to the bound interval).
  const double hs = opt.shape_rel_step;
  const double tstep = res.best.xe_min > 0 ? hs * res.best.xe_min : hs * 0.01 * (opt.t_hi - opt.t_lo);
  for (int i = -2; i <= 2; ++i) res.shape_f.push_back(res.best.f_mat * (1.0 + hs * i));
  for (int j = -2; j <= 2; ++j) res.shape_t.push_back(std::max(0.0, res.best.xe_min + tstep * j));
  for (double f : res.shape_f)
    for (double t : res.shape_t) res.ssr_grid.push_back(fit_ssr(cases, opt.residual, f, t));
  return res;
}

}  // namespace millsim::coupling
