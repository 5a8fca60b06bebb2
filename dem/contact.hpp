#pragma once
// Hertz–Mindlin no-slip contact (science.md §4), written once as inlineable policy code.
// The same eval_contact<> is used by particle pairs, analytic walls, the mill and the
// single-impact engine; effect flags are template parameters, so a disabled effect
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

#include "dem/vec3.hpp"

namespace millsim::dem {

// Compile-time effect set of a kernel instantiation.
template <bool Tangential, bool Rolling, bool Log, bool Clip>
struct Flags {
  static constexpr bool tangential = Tangential;
  static constexpr bool rolling = Rolling;
  static constexpr bool log = Log;
  static constexpr bool clip = Clip;
};

// Log type codes of a pair (beyond ContactType 0..2 of spectrum.hpp).
inline constexpr int kLogNone = -1;
inline constexpr int kLogMediaMedia = 3;   // only with Scene::log_all_contacts
inline constexpr int kLogMediaVessel = 4;

// Precomputed per species pair (or species/wall material). Body b of a wall is infinite.
struct PairParams {
  double kn = 0;    // 4/3 E* sqrt(R*)                      F_n^e = kn delta^(3/2)       (Eq. 8)
  double cn = 0;    // -2 sqrt(5/6) beta sqrt(2 E* sqrt(R*) m*), F_n^d = -cn delta^(1/4) v_n (Eq. 8)
  double kt = 0;    // 8 G* sqrt(R*)                        S_t = kt delta^(1/2)         (Eq. 12)
  double ct = 0;    // -2 sqrt(5/6) beta sqrt(8 G* sqrt(R*) m*)                          (Eq. 12)
  double mu_s = 0;  // sliding friction
  double mu_r = 0;  // rolling friction (Eq. 15)
  double m_R = 0;   // paper's reduced mass 2 m_a m_b / (m_a + m_b) (Eq. 17); 2 m_a for a wall
  double charge_a = 1;  // share of a feed–feed contact's energy charged to body a (compliance)
  int log_type = kLogNone;
};

// Per-contact state, stored in arrays aligned with the neighbour list (carried across
// rebuilds) or per particle and wall slot. 128 bytes on a cache-line boundary: each record is
// two whole lines (unaligned, a third of them spanned three; measured: 3-1.5 +6 %, 5-3 +2 %).
struct alignas(64) ContactHist {
  Vec3 spring;        // tangential displacement delta_t (Eq. 12)
  Vec3 ftd_prev;      // tangential damping force of the previous step
  Vec3 fts_prev;      // tangential spring (or Coulomb) force of the previous step
  Vec3 f_prev;        // total force on a of the previous step (walls: wall work)
  double fnd_prev = 0;  // normal damping force of the previous step
  double ut_prev = 0;   // tangential spring energy of the previous step
  double un = 0;        // normal elastic energy 2/5 kn delta^(5/2) at the last step
  std::int32_t touching = 0;
  std::int32_t key = -1;  // walls: lifter index of a lifter slot
};
static_assert(sizeof(ContactHist) == 128, "ContactHist: two cache lines");

// Impact-log state of a contact (only touched by Log kernels).
struct LogHist {
  double ed_n = 0, ed_t = 0;  // damping work, Eq. 18, J
  double e_coll = 0;          // Eqs. 16-17, J
  double f_peak = 0;          // N
  double d_peak = 0;          // m
  double t_start = 0;         // s
};

// Per-thread energy accumulators (J). Aligned to a cache line: the threads' accumulators sit
// side by side in a vector, and sharing a line would make every contact's update a cache miss
// on the other core (false sharing).
struct alignas(64) EnergyAcc {
  double d_normal = 0, d_tangential = 0, d_sliding = 0, w_wall = 0;
  double torque = 0;  // integral of the drum (motor) torque about z over time, N m s (walls only)
  double d_rolling = 0;  // rolling resistance (the step loop's part D)
  void add(const EnergyAcc& o) {
    d_normal += o.d_normal; d_tangential += o.d_tangential; d_sliding += o.d_sliding;
    w_wall += o.w_wall; torque += o.torque; d_rolling += o.d_rolling;
  }
};

struct ContactOut {
  Vec3 force;       // on body a (on b: -force)
  Vec3 ft;          // tangential part (torques: tau_a = -R_a n x ft, tau_b = -R_b n x ft)
  double fn = 0;    // total normal force (for rolling resistance |F_n|)
};

// One step of a touching contact. n: unit normal from b to a; delta > 0 overlap; vrel:
// velocity of a's contact point minus b's (half-step velocities); dt step. Updates the
// history and returns forces. acc gets the damping/sliding work of this step.
template <class F>
[[gnu::always_inline]] inline ContactOut eval_contact(const PairParams& p, const Vec3& n, double delta, const Vec3& vrel,
                               double dt, double t, ContactHist& h, LogHist* lh, EnergyAcc& acc) {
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
  // Eq. 8: Hertz spring + damping opposing the normal relative motion.
  const double fne = p.kn * delta * sd;
  h.un = 0.4 * fne * delta;
  double fnd = -p.cn * qd * vn;
  double fn = fne + fnd;
  if constexpr (F::clip) {
    if (fn < 0.0) { fn = 0.0; fnd = -fne; }
  }
  // Trapezoid work of the normal damping force over [n-1, n] (see top of file).
  const double wdn = -0.5 * (h.fnd_prev + fnd) * vn * dt;  // dissipated, >= 0 normally
  acc.d_normal += wdn;
  h.fnd_prev = fnd;
  ContactOut out;
  out.fn = fn;
  out.force = fn * n;
  double wdt = 0.0;
  if constexpr (F::tangential) {
    const Vec3 vt = vrel - vn * n;
    // Spring rotated into the current tangent plane, magnitude kept.
    Vec3 s = h.spring;
    const double s2 = dot(s, s);
    if (s2 > 0.0) {
      s -= dot(s, n) * n;
      const double s2n = dot(s, s);
      if (s2n > 0.0) s *= std::sqrt(s2 / s2n);
    }
    s += vt * dt;
    const double st = p.kt * sd;  // S_t
    const double gt = p.ct * qd;
    Vec3 fts = -st * s;           // Eq. 12 spring
    Vec3 ftd = -gt * vt;          // Eq. 12 damping
    Vec3 ft = fts + ftd;
    const double fmax = p.mu_s * std::fabs(fn);
    const double ft2 = dot(ft, ft);
    if (ft2 > fmax * fmax) {
      // Coulomb limit: force at mu_s |F_n|, spring truncated to the limit (sliding; the whole
      // tangential force is friction, no damping part).
      ft *= fmax / std::sqrt(ft2);
      s = ft * (-1.0 / st);
      fts = ft;
      ftd = Vec3{};
    }
    h.spring = s;
    const double ut = 0.5 * st * dot(s, s);
    wdt = -0.5 * dot(h.ftd_prev + ftd, vt) * dt;
    acc.d_tangential += wdt;
    // Coulomb sliding (and the Mindlin spring's stiffness change): the spring channel's work
    // minus the change of its stored energy.
    acc.d_sliding += -0.5 * dot(h.fts_prev + fts, vt) * dt - (ut - h.ut_prev);
    h.ftd_prev = ftd;
    h.fts_prev = fts;
    h.ut_prev = ut;
    out.ft = ft;
    out.force += ft;
  }
  if constexpr (F::log) {
    lh->ed_n += wdn;
    lh->ed_t += wdt;
    lh->f_peak = std::max(lh->f_peak, fn);  // = (f_peak < fn ? fn : f_peak): no branch
    lh->d_peak = std::max(lh->d_peak, delta);
  }
  return out;
}

// Contact ended (overlap <= 0 after touching): the last half interval of the trapezoid
// (F_n -> 0), release the spring energy. vrel, n as in eval_contact.
template <class F>
[[gnu::always_inline]] inline void end_contact(const Vec3& n, const Vec3& vrel, double dt, ContactHist& h, LogHist* lh,
                        EnergyAcc& acc) {
  const double vn = dot(vrel, n);
  const double wdn = -0.5 * h.fnd_prev * vn * dt;
  acc.d_normal += wdn;
  double wdt = 0.0;
  if constexpr (F::tangential) {
    const Vec3 vt = vrel - vn * n;
    wdt = -0.5 * dot(h.ftd_prev, vt) * dt;
    acc.d_tangential += wdt;
    acc.d_sliding += -0.5 * dot(h.fts_prev, vt) * dt + h.ut_prev;
  }
  if constexpr (F::log) {
    lh->ed_n += wdn;
    lh->ed_t += wdt;
  }
  h.touching = 0;
}

}  // namespace millsim::dem
