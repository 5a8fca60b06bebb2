// DEM -> PBM coupling over milling time (see refresh.hpp).
#include "coupling/refresh.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace millsim::coupling {

GridRates rates_for_grid(const dem::Spectrum& s, const std::vector<double>& sizes,
                         const MaterialConstants& mc, const RateOptions& opt, double size_rtol) {
  check_spectrum(s);
  std::vector<int> sim;
  for (int c = 0; c < s.n_classes; ++c)
    if (s.class_count[c] > 0) sim.push_back(c);
  if (sim.empty()) throw std::invalid_argument("rates_for_grid: the spectrum has no class with particles");
  GridRates g;
  const std::size_t n = sizes.size();
  g.k.resize(n);
  g.k_ci.resize(n);
  g.source_class.resize(n);
  g.extrapolated.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double x = sizes[i];
    if (!(x > 0.0)) throw std::invalid_argument("rates_for_grid: size " + std::to_string(i) + " <= 0");
    int src = -1;
    for (int c : sim)
      if (std::abs(s.class_size[c] - x) <= size_rtol * x) src = c;
    const bool extra = src < 0;
    if (extra) {  // nearest simulated class in log size
      double best = std::numeric_limits<double>::infinity();
      for (int c : sim) {
        const double d = std::abs(std::log(s.class_size[c] / x));
        if (d < best) { best = d; src = c; }
      }
    }
    const ClassRate r = class_rate(s, src, x, mc, opt);  // Eq. 7 at size x with class src's impacts
    g.k[i] = r.k;
    g.k_ci[i] = r.k_ci;
    g.source_class[i] = src;
    g.extrapolated[i] = extra;
  }
  return g;
}

FeedRebuild feed_from_psd(const std::vector<double>& w, const std::vector<double>& size,
                          const std::vector<double>& pmass, double total_mass, double cutoff) {
  const std::size_t n = w.size();
  if (size.size() != n || pmass.size() != n)
    throw std::invalid_argument("feed_from_psd: mass fractions, sizes and particle masses differ in length");
  if (!(total_mass > 0.0)) throw std::invalid_argument("feed_from_psd: total feed mass <= 0");
  double wsim = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (size[i] >= cutoff && w[i] > 0) wsim += w[i];
  if (!(wsim > 0.0))
    throw std::invalid_argument("feed_from_psd: no mass left at or above the cut-off size");
  FeedRebuild f;
  f.count.assign(n, 0);
  f.simulated.assign(n, false);
  for (std::size_t i = 0; i < n; ++i) {
    if (size[i] < cutoff || !(w[i] > 0)) continue;
    if (!(pmass[i] > 0.0)) throw std::invalid_argument("feed_from_psd: particle mass <= 0");
    f.count[i] = std::llround(w[i] / wsim * total_mass / pmass[i]);
    f.simulated[i] = f.count[i] > 0;
    f.simulated_mass += static_cast<double>(f.count[i]) * pmass[i];
  }
  return f;
}

RefreshHistory integrate_with_refresh(const std::vector<double>& m0,
                                      const std::vector<double>& times, double interval,
                                      const MeasureRates& measure, const SetRates& set_rates,
                                      const AdvanceTo& advance_to) {
  for (std::size_t i = 0; i < times.size(); ++i)
    if (!(times[i] >= 0.0) || (i > 0 && times[i] < times[i - 1]))
      throw std::invalid_argument("integrate_with_refresh: output times must be >= 0 and ascending");
  RefreshHistory h;
  h.times = times;
  std::vector<double> m = m0, k = measure(0.0, m0);
  set_rates(0.0, k);
  h.refreshes.push_back({0.0, m0, k, true});
  double t_now = 0.0;
  const double t_end = times.empty() ? 0.0 : times.back();
  int next_refresh = 1;
  for (double tout : times) {
    // Refreshes strictly before this output time.
    while (interval > 0 && next_refresh * interval < tout) {
      const double tr = next_refresh * interval;
      ++next_refresh;
      if (tr >= t_end) break;
      if (tr > t_now) {
        m = advance_to(tr);
        t_now = tr;
      }
      std::vector<double> kn = measure(tr, m);
      const bool changed = kn != k;
      if (changed) {
        k = kn;
        set_rates(tr, k);
      }
      h.refreshes.push_back({tr, m, kn, changed});
    }
    if (tout > t_now) {
      m = advance_to(tout);
      t_now = tout;
    }
    h.mass.push_back(m);
  }
  return h;
}

}  // namespace millsim::coupling
