#pragma once
// The records of a contact (science.md §4): the constants of a pair (PairParams), the history
// a contact carries from step to step (ContactHist), its impact-log record (LogHist), the
// per-thread energy sums (EnergyAcc) and the compile-time effect set of a kernel (Flags).
// Plain structs; contact.hpp and the batched loops (dem/step/pair_batch.hpp) fill them.
#include <cmath>
#include <cstdint>

#include "dem/law_viscous.hpp"
#include "dem/vec3.hpp"

namespace millsim::dem {

// Compile-time effect set of a kernel instantiation. Channels (the effect friction_log): the
// log also books each contact's sliding and rolling-resistance work (LogHist::ed_s, ed_r);
// only with Log and Tangential.
template <bool Tangential, bool Rolling, bool Log, bool Clip, class Law = ViscousHertz, bool Channels = false>
struct Flags {
  using law = Law;  // the normal law (contact_laws.hpp)
  static constexpr bool tangential = Tangential;
  static constexpr bool rolling = Rolling;
  static constexpr bool log = Log;
  static constexpr bool clip = Clip;
  static constexpr bool channels = Channels && Log && Tangential;
};

// Log type codes of a pair (beyond ContactType 0..2 of spectrum.hpp).
inline constexpr int kLogNone = -1;
inline constexpr int kLogMediaMedia = 3;   // only with Scene::log_all_contacts
inline constexpr int kLogMediaVessel = 4;

// Precomputed per species pair (or species/wall material). Body b of a wall is infinite.
struct PairParams {
  // The normal law's two constants (their meaning is the law's: law_*.hpp). Viscous (Eq. 8):
  //   kn = 4/3 E* sqrt(R*), F_n^e = kn delta^(3/2); cn = -2 sqrt(5/6) beta sqrt(2 E* sqrt(R*) m*),
  //   F_n^d = -cn delta^(1/4) v_n.
  double kn = 0;
  double cn = 0;
  double c3 = 0, c4 = 0;  // more constants of the laws that need them (Law::extra)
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
  double fnd_prev = 0;  // the normal law's booked force of the previous step (viscous: damping)
  double ut_prev = 0;   // tangential spring energy of the previous step
  double un = 0;        // normal recoverable energy at the last step (viscous: 2/5 kn delta^(5/2))
  // Largest overlap of the contact so far (laws with memory: law_hysteretic.hpp), m. Single
  // precision keeps the record in two lines; the law reads the stored value, so its force and
  // energies stay consistent with it (relative rounding 6e-8).
  float dmax = 0;
  std::int16_t touching = 0;
  std::int16_t key = -1;  // walls: lifter index of a lifter slot
};
static_assert(sizeof(ContactHist) == 128, "ContactHist: two cache lines");

// Impact-log state of a contact (only touched by Log kernels): its energy channels, each the
// work of one part of the contact force over the contact (trapezoid, contact.hpp), J; ed_s
// and ed_r only with the effect friction_log (Flags::channels), else 0. 64 bytes, one line.
struct alignas(64) LogHist {
  double ed_n = 0, ed_t = 0;  // normal law's loss and tangential damping work (Eq. 18, §4b)
  double e_coll = 0;          // Eqs. 16-17, J
  double f_peak = 0;          // N
  double d_peak = 0;          // m
  double t_start = 0;         // s
  double ed_s = 0;            // Coulomb sliding work (the tangential spring's work less its energy)
  double ed_r = 0;            // rolling-resistance work (Eq. 15): mu_r |F_n| (R_a |w_a| + R_b |w_b|) dt
};
static_assert(sizeof(LogHist) == 64, "LogHist: one cache line");

// The rolling-resistance work of one step of a contact, booked into its log (Eq. 15, type A).
// Part D applies to each body the torque mu_r |F_n| R opposing its own spin, so a contact's
// share of the bodies' rolling loss is mu_r |F_n| (R_a |w_a| + R_b |w_b|) dt; here at the
// half-step spins the force loop sees (the ledger's sum, part D, takes the full-step ones:
// the two differ by O(dt) per step, a diagnostic's round-off, not the motion's).
[[gnu::always_inline]] inline void log_rolling(LogHist& l, double mu_r_fn, const Vec3& wa, double ra,
                                               const Vec3& wb, double rb, double dt) {
  l.ed_r += mu_r_fn * (ra * std::sqrt(dot(wa, wa)) + rb * std::sqrt(dot(wb, wb))) * dt;
}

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

}  // namespace millsim::dem
