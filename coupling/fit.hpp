#pragma once
// Fitting the Vogel-Peukert constants f_Mat and xE_m,min to measured rates of several mill
// runs at once (science.md §2: least squares of Eq. 7, bounded).
//
// Model: k_c(f, T) = f * g_c(T), g_c(T) = x_c sum_j max(0, a_cj - b_cj T / x_c)   (Eq. 7)
// (ClassContributions, one per measured case). f_Mat enters linearly, so for a fixed
// threshold T the best f_Mat has a closed form,
//     f*(T) = sum_c w_c g_c k_c / sum_c w_c g_c^2   (clamped to the bounds: SSR is a convex
//                                                     parabola in f),
// and the fit reduces to a 1-D search of the profile SSR(f*(T), T) over T: a dense grid over
// the whole bounded interval (global: the profile is only piecewise smooth, with a kink
// wherever a bin's mean energy crosses the threshold, and need not be unimodal), then a
// golden-section refinement in the bracket of the best grid point. Cross-checks, on both
// parameters with NLopt: a global DIRECT-L pass over (log10 f, log10 T) followed by a local
// BOBYQA polish, and BOBYQA alone from the literature start. The best of all is reported.
// (Log scales: the objective is flat -- every k = 0 -- wherever the threshold is above all
// impacts, so a threshold far below the start is only found on a log axis.)
//
// Residuals (a named choice):
//   relative (default): r_c = (k_pred - k_meas) / k_meas, dimensionless. The measured k of
//       the Kotake mills span 1.5 decades (0.028..0.838 1/min); absolute residuals would fit
//       the three fastest mills and ignore the slow ones. Relative residuals give each case
//       the same weight and stay finite when a prediction is 0 (unlike log residuals).
//   absolute: r_c = k_pred - k_meas in 1/min (the paper's plain least squares of Eq. 7).
#include <string>
#include <vector>

#include "coupling/rates.hpp"

namespace millsim::coupling {

enum class Residual { Relative, Absolute };

struct FitCase {
  std::string name;
  ClassContributions contributions;  // from the run's spectrum (the measured class)
  double k_measured = 0;             // 1/s
};

struct FitOptions {
  Residual residual = Residual::Relative;
  double f_lo = 1e-3, f_hi = 1e3;    // bounds on f_Mat, kg/(J m)
  double t_lo = 0.0, t_hi = 10.0;    // bounds on xE_m,min, J m/kg
  MaterialConstants start{};         // literature start (0.945, 0.1)
  int grid_points = 4001;            // profile grid over [t_lo, t_hi]
  int nlopt_maxeval = 4000;
  double shape_rel_step = 0.1;       // shape grid: +-1, +-2 steps of this relative size
};

struct FitPoint {
  std::string method;
  double f_mat = 0, xe_min = 0, ssr = 0;
  int evaluations = 0;
  std::string status;  // NLopt result code name, or "ok"
};

struct FitResult {
  Residual residual = Residual::Relative;
  FitPoint best;                   // the smallest SSR of the methods below
  std::vector<FitPoint> methods;   // profile+closed-form, DIRECT-L+BOBYQA, BOBYQA from start
  FitPoint start;                  // SSR at the literature start
  std::vector<double> k_predicted; // per case at best, 1/s
  std::vector<double> residuals;   // per case at best (in the chosen residual's units)
  // Objective near the optimum: ssr_grid[i * nt + j] at (shape_f[i], shape_t[j]).
  std::vector<double> shape_f, shape_t, ssr_grid;
  // Profile SSR(f*(T), T) on the search grid (for plots).
  std::vector<double> profile_t, profile_ssr;
};

// Residual of one case for a given predicted and measured k (1/s).
double fit_residual(Residual r, double k_pred, double k_meas);
// Sum of squared residuals over cases at (f, T).
double fit_ssr(const std::vector<FitCase>& cases, Residual r, double f_mat, double xe_min);
// Closed-form best f_Mat for threshold T (clamped to [f_lo, f_hi]).
double best_f_mat(const std::vector<FitCase>& cases, Residual r, double xe_min, double f_lo,
                  double f_hi, double f_if_degenerate);

// Throws std::invalid_argument on no cases, non-positive measured k, bad bounds.
FitResult fit_constants(const std::vector<FitCase>& cases, const FitOptions& opt = {});

const char* residual_name(Residual r);

}  // namespace millsim::coupling
