#pragma once
// Coupling DEM -> PBM over milling time (science.md §6, non-first-order kinetics).
//
// - rates_for_grid: k_i for every PBM class from one DEM spectrum. A class that the DEM
//   simulated (a spectrum class of the same size with particles) gets its Eq. 7 rate and
//   interval. A class that was not simulated (finer than the refresh cut-off, or with too
//   little mass to place one particle) gets its rate by the Eq. 7 size scaling from the
//   nearest simulated class j in log size: the impact frequencies f_coll,l and the
//   mass-specific energies E_m,l of class j are assumed to hold for class i, and
//       k_i = f_Mat x_i sum_l f_coll,l^(j) (E_m,l^(j) - xE_m,min / x_i)+          (Eq. 7)
//   so both the x_i prefactor and the size-dependent threshold are applied. (Finer particles
//   see a higher threshold E_m,min = xE_m,min/x_i and a smaller prefactor, so k falls with x.)
//   The interval of an extrapolated rate is the batch-means interval of that formula; it
//   does not include the error of the assumption itself.
// - feed_from_psd: particle counts of the DEM feed from the current PSD: the classes at or
//   above the cut-off size share the whole feed mass in proportion to their mass fractions
//   (the same total feed mass as the original scene, so the mill filling is kept), rounded to
//   whole particles; a class that rounds to 0 particles is not simulated.
// - integrate_with_refresh: the refresh loop, written against three callables so that it
//   does not depend on how the PBM or the DEM are run (tests pass a constant "measure").
#include <cstdint>
#include <functional>
#include <vector>

#include "coupling/rates.hpp"

namespace millsim::coupling {

struct GridRates {
  std::vector<double> k;          // 1/s, per PBM class
  std::vector<double> k_ci;       // half-width, 1/s (NaN: not known)
  std::vector<int> source_class;  // spectrum class whose impacts were used
  std::vector<bool> extrapolated; // true: Eq. 7 size scaling from source_class
};

// sizes: the PBM class sizes x_i (m). A spectrum class matches a PBM class when their sizes
// agree within size_rtol. Throws if the spectrum has no class with particles.
GridRates rates_for_grid(const dem::Spectrum& s, const std::vector<double>& sizes,
                         const MaterialConstants& mc, const RateOptions& opt = {},
                         double size_rtol = 1e-6);

struct FeedRebuild {
  std::vector<std::int64_t> count;  // particles per class in the new DEM feed
  std::vector<bool> simulated;      // count > 0
  double simulated_mass = 0;        // kg, = total_mass up to rounding
};
FeedRebuild feed_from_psd(const std::vector<double>& mass_fraction, const std::vector<double>& size,
                          const std::vector<double>& particle_mass, double total_mass,
                          double cutoff_size);

struct RefreshEvent {
  double time = 0;          // s of milling time
  std::vector<double> mass; // PSD at that time (mass fractions)
  std::vector<double> k;    // rates measured for it, 1/s
  bool changed = false;     // false: same k as before, the solver was not re-initialised
};
struct RefreshHistory {
  std::vector<double> times;               // the requested output times, s
  std::vector<std::vector<double>> mass;   // PSD at each output time
  std::vector<RefreshEvent> refreshes;     // the first at t = 0 (the initial k)
};

using MeasureRates = std::function<std::vector<double>(double t, const std::vector<double>& mass)>;
using SetRates = std::function<void(double t, const std::vector<double>& k)>;
using AdvanceTo = std::function<std::vector<double>(double t)>;

// Integrate the PBM from m0 at t = 0 to the output times (ascending, >= 0, s), measuring k at
// t = 0 and again every `interval` s (interval <= 0: never, i.e. first-order kinetics with
// the initial k). At each refresh the PSD reached so far is handed to `measure`; when the
// new k differs from the current one, `set_rates(t, k)` is called (the PBM re-initialises).
// `advance_to(t)` continues the PBM to t and returns the PSD there.
RefreshHistory integrate_with_refresh(const std::vector<double>& m0,
                                      const std::vector<double>& output_times, double interval,
                                      const MeasureRates& measure, const SetRates& set_rates,
                                      const AdvanceTo& advance_to);

}  // namespace millsim::coupling
