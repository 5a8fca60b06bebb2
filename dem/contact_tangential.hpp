#pragma once
// The tangential law (science.md §4, Eq. 12): Mindlin no-slip spring and damping, limited by
// Coulomb, on plain doubles (one contact, one lane), written once for the scalar path
// (contact.hpp) and the batched loops (dem/step/pair_batch.hpp). Shared by every normal law: the
// stiffness S_t = kt delta^(1/2) follows the geometric overlap.
// Two parts, so that the batched loops can keep their two short loop bodies:
//   tangential_spring  the spring rotated into the current tangent plane (magnitude kept) and
//                      advanced by v_t dt; v_t from vrel
//   tangential_force   spring and damping forces, the Coulomb limit (spring truncated to it,
//                      no damping part while sliding), the stored energy and the work of the
//                      damping channel (wdt) and of the spring channel less its stored energy
//                      (Coulomb sliding and Mindlin's stiffness change: wsl), both trapezoids
//                      with the previous step's forces (contact.hpp, top).
// Branch-free: both sides of each choice are computed and one is selected.
#include <cmath>

namespace millsim::dem {

struct TangentialSpring {
  double vtx, vty, vtz;  // tangential relative velocity
  double sx, sy, sz;     // spring, rotated and advanced
};

[[gnu::always_inline]] inline TangentialSpring tangential_spring(double nx, double ny, double nz, double vx,
                                                                 double vy, double vz, double vn, double sx,
                                                                 double sy, double sz, double dt) {
  TangentialSpring o;
  o.vtx = vx - vn * nx;
  o.vty = vy - vn * ny;
  o.vtz = vz - vn * nz;
  // Spring rotated into the current tangent plane, magnitude kept (Eq. 12).
  const double s2 = sx * sx + sy * sy + sz * sz;
  const double sn = sx * nx + sy * ny + sz * nz;
  double rx = sx - sn * nx, ry = sy - sn * ny, rz = sz - sn * nz;
  const double s2n = rx * rx + ry * ry + rz * rz;
  const double facv = std::sqrt(s2 / s2n);  // every lane, then selected
  const double fac = s2n > 0.0 ? facv : 1.0;
  rx *= fac; ry *= fac; rz *= fac;
  const bool rot = s2 > 0.0;
  sx = rot ? rx : sx; sy = rot ? ry : sy; sz = rot ? rz : sz;
  o.sx = sx + o.vtx * dt;
  o.sy = sy + o.vty * dt;
  o.sz = sz + o.vtz * dt;
  return o;
}

struct TangentialForce {
  double sx, sy, sz;     // spring after the Coulomb truncation
  double tsx, tsy, tsz;  // spring (or Coulomb) force
  double tdx, tdy, tdz;  // damping force
  double ftx, fty, ftz;  // total tangential force on a
  double ut;             // stored spring energy, J
  double wdt, wsl;       // damping work, sliding work of this step, J
};

// st = S_t = kt delta^(1/2), gt = ct delta^(1/4), mus mu_s, fn the total normal force; the
// previous step's damping force, spring force and spring energy.
[[gnu::always_inline]] inline TangentialForce tangential_force(double st, double gt, double mus, double fn,
                                                               double vtx, double vty, double vtz, double sx,
                                                               double sy, double sz, double tdx_prev,
                                                               double tdy_prev, double tdz_prev, double tsx_prev,
                                                               double tsy_prev, double tsz_prev, double ut_prev,
                                                               double dt) {
  TangentialForce o;
  double tsx = -st * sx, tsy = -st * sy, tsz = -st * sz;      // Eq. 12 spring
  double tdx = -gt * vtx, tdy = -gt * vty, tdz = -gt * vtz;   // Eq. 12 damping
  double ftx = tsx + tdx, fty = tsy + tdy, ftz = tsz + tdz;
  const double fmax = mus * std::fabs(fn);
  const double ft2 = ftx * ftx + fty * fty + ftz * ftz;
  // Coulomb limit: force at mu_s |F_n|, spring truncated to it, no damping part.
  const bool slide = ft2 > fmax * fmax;
  const double scv = fmax / std::sqrt(ft2);
  const double sc = slide ? scv : 1.0;
  ftx *= sc; fty *= sc; ftz *= sc;
  const double ist = -1.0 / st;
  sx = slide ? ftx * ist : sx; sy = slide ? fty * ist : sy; sz = slide ? ftz * ist : sz;
  tsx = slide ? ftx : tsx; tsy = slide ? fty : tsy; tsz = slide ? ftz : tsz;
  tdx = slide ? 0.0 : tdx; tdy = slide ? 0.0 : tdy; tdz = slide ? 0.0 : tdz;
  o.ut = 0.5 * st * (sx * sx + sy * sy + sz * sz);
  o.wdt = -0.5 * ((tdx_prev + tdx) * vtx + (tdy_prev + tdy) * vty + (tdz_prev + tdz) * vtz) * dt;
  o.wsl = -0.5 * ((tsx_prev + tsx) * vtx + (tsy_prev + tsy) * vty + (tsz_prev + tsz) * vtz) * dt -
          (o.ut - ut_prev);
  o.sx = sx; o.sy = sy; o.sz = sz;
  o.tsx = tsx; o.tsy = tsy; o.tsz = tsz;
  o.tdx = tdx; o.tdy = tdy; o.tdz = tdz;
  o.ftx = ftx; o.fty = fty; o.ftz = ftz;
  return o;
}

}  // namespace millsim::dem
