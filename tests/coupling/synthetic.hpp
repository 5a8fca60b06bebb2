#pragma once
// Small synthetic spectra for the coupling tests (filled through Spectrum::add_impact, so the
// binning is the DEM's own; the answers are computed by hand from the impacts put in).
#include <cmath>
#include <vector>

#include "dem/spectrum.hpp"

namespace millsim::test {

inline dem::Spectrum make_spectrum(int windows, int classes, double window_time = 5.0) {
  dem::Spectrum s;
  s.resize(windows, classes);
  for (int w = 0; w < windows; ++w) s.window_time[w] = window_time;
  for (int c = 0; c < classes; ++c) {
    s.class_size[c] = 3e-3;
    s.class_mass[c] = 1e-5;
    s.class_count[c] = 100;
  }
  return s;
}

inline void add_n(dem::Spectrum& s, int w, int c, dem::ContactType t, double e, int n,
                  dem::EnergyMeasure m = dem::EnergyMeasure::Dissipated) {
  for (int i = 0; i < n; ++i) s.add_impact(w, m, c, t, e);
}

// Four synthetic "mills": different feed sizes and impact-energy distributions (a geometric
// ladder of energies with geometrically falling counts, spread over ~100 bins).
inline std::vector<dem::Spectrum> synthetic_mills() {
  std::vector<dem::Spectrum> out;
  const double sizes[] = {3e-3, 3e-3, 6e-3, 1.5e-3};
  const double e0[] = {1e-6, 3e-7, 2e-5, 1e-7};
  const double decay[] = {0.80, 0.85, 0.75, 0.9};
  for (int c = 0; c < 4; ++c) {
    auto s = test::make_spectrum(2, 1);
    const double x = sizes[c];
    s.class_size[0] = x;
    s.class_mass[0] = 2150.0 * M_PI / 6 * x * x * x;
    for (int j = 0; j < 40; ++j) {
      const double e = e0[c] * std::pow(1.35, j);
      const int n = static_cast<int>(std::lround(2000 * std::pow(decay[c], j)));
      test::add_n(s, j % 2, 0, j % 3 == 0 ? dem::ContactType::FeedFeed : dem::ContactType::FeedMedia, e, n);
    }
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace millsim::test
