#pragma once
// Shared helpers of the DEM tests: small scenes built directly (no case files).
#include <cmath>
#include <numbers>

#include "dem/run.hpp"
#include "dem/scene.hpp"

namespace millsim::dem::test {

inline Scene one_material_scene(double shear, double poisson, double density, double radius,
                                double e, double mu_s = 0.0, double mu_r = 0.0) {
  Scene s;
  s.materials.push_back({"m", shear, poisson, density});
  s.set_interaction(0, 0, {e, mu_s, mu_r});
  Species sp;
  sp.name = "ball";
  sp.material = 0;
  sp.role = Role::Feed;
  sp.radius = radius;
  s.species.push_back(sp);
  s.gravity = {0, 0, -9.81};
  return s;
}

// Hertz elastic impact closed forms (Johnson 1985): peak overlap, peak force, duration.
struct HertzClosed {
  double d_max, f_max, t_c;
};
inline HertzClosed hertz_closed(double estar, double rstar, double mstar, double v) {
  HertzClosed h;
  h.d_max = std::pow(15.0 * mstar * v * v / (16.0 * estar * std::sqrt(rstar)), 0.4);
  h.f_max = 4.0 / 3.0 * estar * std::sqrt(rstar) * std::pow(h.d_max, 1.5);
  // t_c = 2 (d_max / v) * int_0^1 (1 - x^(5/2))^(-1/2) dx,  the integral = G(7/5) G(1/2) / G(9/10)
  const double integral = std::tgamma(1.4) * std::sqrt(std::numbers::pi) / std::tgamma(0.9);
  h.t_c = 2.0 * h.d_max / v * integral;
  return h;
}

inline double estar_pair(const Material& a, const Material& b) {
  return 1.0 / ((1 - a.poisson * a.poisson) / a.youngs() + (1 - b.poisson * b.poisson) / b.youngs());
}

inline double sphere_mass(double r, double rho) { return 4.0 / 3.0 * std::numbers::pi * r * r * r * rho; }

}  // namespace millsim::dem::test
