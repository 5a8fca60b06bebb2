#pragma once
// One step of one contact, on the scalar path: the normal law of the kernel (F::law, one of
// contact_laws.hpp) and the Mindlin tangential law (contact_tangential.hpp) applied to a
// contact's history. Used by the analytic walls, the lifters, the end of unmatched contacts and
// the single-impact engine; the batched pair and wall loops (dem/step/pair_batch.hpp) call the same law
// functions on their lanes. Effect flags are template parameters, so a disabled effect
// (tangential friction, rolling resistance, impact logging) is compiled out of the loop.
//
// Energy bookkeeping (Eq. 18). With velocity Verlet the force F_n at step n and the
// half-step velocities v_{n-1/2}, v_{n+1/2} satisfy exactly
//     KE_{n+1/2} - KE_{n-1/2} = F_n . (v_{n-1/2} + v_{n+1/2})/2 dt .
// Summing by parts, the work of any force over a contact is the trapezoid
//     W = sum_n (F_{n-1} + F_n)/2 . v_{n-1/2} dt
// with v_{n-1/2} the velocity the force loop sees (the mid-step velocity of the interval
// [n-1, n]). Each contact keeps the previous step's damping forces, so the damping work
// (E_d) of a head-on impact equals ½ m* (v_in² − v_out²) up to the O(dt²) error of the
// elastic work, and the energy ledger closes to the same order.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "dem/contact_law.hpp"
#include "dem/contact_records.hpp"
#include "dem/contact_tangential.hpp"
#include "dem/vec3.hpp"

namespace millsim::dem {

// One step of a touching contact. n: unit normal from b to a; delta > 0 overlap; vrel:
// velocity of a's contact point minus b's (half-step velocities); dt step. Updates the
// history and returns forces. acc gets the damping/sliding work of this step, and the log lh
// (Log kernels) the contact's channels: normal, tangential damping and (Channels) sliding; the
// rolling resistance is booked by the caller, which has the spins (log_rolling,
// contact_records.hpp).
template <class F>
[[gnu::always_inline]] inline ContactOut eval_contact(const PairParams& p, const Vec3& n, double delta, const Vec3& vrel,
                               double dt, double t, ContactHist& h, LogHist* lh, EnergyAcc& acc) {
  using Law = typename F::law;
  const double sd = std::sqrt(delta);
  const double qd = std::sqrt(sd);
  const double vn = dot(vrel, n);  // < 0 approaching
  const bool first = h.touching == 0;
  if (first) {
    h = ContactHist{};
    h.touching = 1;
    if constexpr (F::log) {
      *lh = LogHist{};
      lh->e_coll = 0.5 * p.m_R * vn * vn;  // Eqs. 16-17
      lh->t_start = t;
    }
  }
  const NormalStep ns = Law::template step<F::clip>(
      NormalIn{p.kn, p.cn, p.c3, p.c4, delta, sd, qd, vn, h.fnd_prev, h.un, static_cast<double>(h.dmax), dt});
  h.un = ns.un;
  acc.d_normal += ns.wd;
  h.fnd_prev = ns.fw;
  if constexpr (Law::memory) h.dmax = static_cast<float>(ns.dmax);
  const double fn = ns.fn;
  ContactOut out;
  out.fn = fn;
  out.force = fn * n;
  double wdt = 0.0, wsl = 0.0;
  if constexpr (F::tangential) {
    const TangentialSpring ts =
        tangential_spring(n.x, n.y, n.z, vrel.x, vrel.y, vrel.z, vn, h.spring.x, h.spring.y, h.spring.z, dt);
    const TangentialForce tf =
        tangential_force(p.kt * sd, p.ct * qd, p.mu_s, fn, ts.vtx, ts.vty, ts.vtz, ts.sx, ts.sy, ts.sz,
                         h.ftd_prev.x, h.ftd_prev.y, h.ftd_prev.z, h.fts_prev.x, h.fts_prev.y, h.fts_prev.z,
                         h.ut_prev, dt);
    h.spring = Vec3{tf.sx, tf.sy, tf.sz};
    wdt = tf.wdt;
    wsl = tf.wsl;
    acc.d_tangential += wdt;
    acc.d_sliding += wsl;
    h.ftd_prev = Vec3{tf.tdx, tf.tdy, tf.tdz};
    h.fts_prev = Vec3{tf.tsx, tf.tsy, tf.tsz};
    h.ut_prev = tf.ut;
    out.ft = Vec3{tf.ftx, tf.fty, tf.ftz};
    out.force += out.ft;
  }
  if constexpr (F::log) {
    lh->ed_n += ns.wd;
    lh->ed_t += wdt;
    if constexpr (F::channels) lh->ed_s += wsl;
    lh->f_peak = std::max(lh->f_peak, fn);  // = (f_peak < fn ? fn : f_peak): no branch
    lh->d_peak = std::max(lh->d_peak, delta);
  }
  return out;
}

// Contact ended (overlap <= 0 after touching): the last half interval of the trapezoid
// (F_n -> 0; the law's end()), release the spring energy. vrel, n as in eval_contact.
template <class F>
[[gnu::always_inline]] inline void end_contact(const Vec3& n, const Vec3& vrel, double dt, ContactHist& h, LogHist* lh,
                        EnergyAcc& acc) {
  const double vn = dot(vrel, n);
  const double wdn = F::law::end(h.fnd_prev, h.un, vn, dt);
  acc.d_normal += wdn;
  double wdt = 0.0, wsl = 0.0;
  if constexpr (F::tangential) {
    const Vec3 vt = vrel - vn * n;
    wdt = -0.5 * dot(h.ftd_prev, vt) * dt;
    wsl = -0.5 * dot(h.fts_prev, vt) * dt + h.ut_prev;
    acc.d_tangential += wdt;
    acc.d_sliding += wsl;
  }
  if constexpr (F::log) {
    lh->ed_n += wdn;
    lh->ed_t += wdt;
    if constexpr (F::channels) lh->ed_s += wsl;
  }
  h.touching = 0;
}

}  // namespace millsim::dem
