#pragma once
// Small synthetic spectra for the coupling tests (filled through Spectrum::add_impact, so the
// binning is the DEM's own; the answers are computed by hand from the impacts put in).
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

}  // namespace millsim::test
