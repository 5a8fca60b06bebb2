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

namespace millsim::dem::test {

// The half-length Kotake mill of science.md §5 (144 mm x 64.5 mm, 108 rpm, alumina vessel
// and media, glass feed, G = 1e7 Pa, nu 0.3, e 0.75, mu_s 0.75, mu_r 0.02, dt 7.5e-6 s).
inline Scene kotake_scene(double media_d, std::int64_t media_n, double feed_d, std::int64_t feed_n) {
  Scene s;
  s.materials.push_back({"alumina", 1e7, 0.3, 4000});
  s.materials.push_back({"glass", 1e7, 0.3, 2150});
  const Interaction in{0.75, 0.75, 0.02};
  s.set_interaction(0, 0, in);
  s.set_interaction(0, 1, in);
  s.set_interaction(1, 1, in);
  s.species.push_back({"media", 0, Role::Media, 0.5 * media_d, media_n});
  s.species.push_back({"feed", 1, Role::Feed, 0.5 * feed_d, feed_n});
  s.mill.enabled = true;
  s.mill.radius = 0.072;
  s.mill.length = 0.0645;
  s.mill.speed = 108.0 * 2 * std::numbers::pi / 60.0;
  s.mill.ramp_time = 0.2;
  s.mill.material = 0;
  s.gravity = {0, -9.81, 0};
  s.effects.gravity = s.effects.tangential = s.effects.rolling = s.effects.impact_log = true;
  s.dt = 7.5e-6;
  return s;
}

}  // namespace millsim::dem::test

namespace millsim::dem::test {

// A small quick drum (the case cases/quick/drum.toml is a larger relative of it).
inline Scene quick_drum_scene() {
  Scene s = kotake_scene(0.008, 4, 0.003, 150);
  s.mill.radius = 0.03;
  s.mill.length = 0.02;
  s.mill.speed = 100.0 * 2 * std::numbers::pi / 60.0;
  s.mill.ramp_time = 0.05;
  s.dt = 0;
  s.dt_rayleigh_fraction = 0.2;
  s.procedure.settle_max_time = 0.4;
  s.procedure.settle_speed = 0.01;
  s.procedure.spinup_max_time = 0.6;
  s.procedure.steady_window = 0.1;
  s.procedure.steady_tolerance = 0.1;
  s.procedure.sample_time = 0.3;
  s.procedure.windows = 3;
  return s;
}

}  // namespace millsim::dem::test
