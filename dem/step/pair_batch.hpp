#pragma once
// Part of the step path's translation unit (dem/step/step_loop.cpp): the batched contact step
// that the pair loop (pair_forces.hpp) and the mill's shell and end caps (wall_forces_mill,
// walls.hpp) share. The touching contacts' inputs are gathered into a Soa (kBatch at most:
// geometry, relative velocity, pair constants, previous history); batch_step runs the contact
// step on all of them (contact_step: eval_contact's operations in three short vectorised
// loops, compiled per law, geometry and effects for AVX-512, AVX2 and generic x86-64);
// apply_step writes one contact's results back into its history, its impact log and the
// energies (BlockAcc: one block's sum at a time), in the caller's order. Hot: all of it, the
// arithmetic of the pair loop and of the mill's walls.
#ifndef MILLSIM_DEM_STEP_TU
#error "a part of the step path's translation unit: included by dem/step/step_loop.cpp only"
#endif
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "dem/contact.hpp"
#include "dem/contact_laws.hpp"
#include "dem/contact_tangential.hpp"
#include "dem/step/shared.hpp"
#include "dem/vec3.hpp"

namespace millsim::dem {
namespace {

// The energy sums of one block of rows or particles at a time (Simulation::pacc_, wacc_; a
// block is i >> shift): a local copy of the current block's accumulator, stored back when
// the next block begins and at the end, so each block's sum is made in list (particle) order.
struct BlockAcc {
  BlockAcc(EnergyAcc* b, int s) : blocks(b), shift(s) {}
  EnergyAcc* blocks;
  int shift;
  int cur = -1;
  EnergyAcc acc;
  void at(int i) {
    const int b = i >> shift;
    if (b == cur) return;
    if (cur >= 0) blocks[cur] = acc;
    cur = b;
    acc = blocks[b];
  }
  void done() {
    if (cur >= 0) blocks[cur] = acc;
  }
};
constexpr int kBatch = 128;  // contacts per batch of the pair loop (its arrays stay in L1: 256 was 30 % slower)
// The touching contacts of a batch of the pair loop: inputs, then results in place.
struct alignas(64) Soa {
  double dx[kBatch], dy[kBatch], dz[kBatch], r2[kBatch], sr[kBatch];
  double dvx[kBatch], dvy[kBatch], dvz[kBatch], wsx[kBatch], wsy[kBatch], wsz[kBatch];
  double kn[kBatch], cn[kBatch], kt[kBatch], ct[kBatch], mus[kBatch];
  double sx[kBatch], sy[kBatch], sz[kBatch];        // spring (in: previous, out: new)
  double tdx[kBatch], tdy[kBatch], tdz[kBatch];     // tangential damping force (prev / new)
  double tsx[kBatch], tsy[kBatch], tsz[kBatch];     // tangential spring force (prev / new)
  double fnd[kBatch], ut[kBatch];                   // normal damping force, spring energy (prev / new)
  double fx[kBatch], fy[kBatch], fz[kBatch];        // force on a
  double cx[kBatch], cy[kBatch], cz[kBatch];        // n x ft
  double fn[kBatch], un[kBatch], wdn[kBatch], wdt[kBatch], wsl[kBatch], delta[kBatch], vn[kBatch];
  double unp[kBatch], dmx[kBatch];                  // laws with memory: un of the previous step, delta_max
  double c3[kBatch], c4[kBatch];                    // laws with extra constants
};

// The contact step of eval_contact (contact.hpp) for the m contacts of a batch: the same law
// functions (the normal law Law, contact_laws.hpp; the tangential law, contact_tangential.hpp)
// on the lanes of the batch, branch-free, in three short loops: each chains square roots and
// divisions, and a short loop body lets the core keep many contacts in flight (one long body
// was bound by that chain's latency).
// Pair (Geometry): the normal and overlap from the centre distance, vrel from the velocities.
// Wall (!Geometry): the gather put the unit normal in dx, dy, dz, vrel in dvx, dvy, dvz and the
// overlap in delta (wall_forces' geometry, its expressions), so only delta^(1/2), delta^(1/4).
template <class Law, bool Tangential, bool Clip, bool Geometry = true>
[[gnu::always_inline]] inline void contact_step(Soa& S, int m, double dt) {
  if constexpr (!Geometry) {
#pragma omp simd
    for (int u = 0; u < m; ++u) {
      const double sd = std::sqrt(S.delta[u]);
      S.r2[u] = sd;            // delta^(1/2)
      S.sr[u] = std::sqrt(sd);  // delta^(1/4)
    }
  } else {
#pragma omp simd
    for (int u = 0; u < m; ++u) {
      const double dist = std::sqrt(S.r2[u]);
      const double inv = 1.0 / dist;
      const double nx = S.dx[u] * inv, ny = S.dy[u] * inv, nz = S.dz[u] * inv;
      const double delta = S.sr[u] - dist;
      // vrel = (v_i - v_j) - (r_i w_i + r_j w_j) x n
      const double vx = S.dvx[u] - (S.wsy[u] * nz - S.wsz[u] * ny);
      const double vy = S.dvy[u] - (S.wsz[u] * nx - S.wsx[u] * nz);
      const double vz = S.dvz[u] - (S.wsx[u] * ny - S.wsy[u] * nx);
      const double sd = std::sqrt(delta);
      S.dx[u] = nx; S.dy[u] = ny; S.dz[u] = nz;     // now: the unit normal
      S.dvx[u] = vx; S.dvy[u] = vy; S.dvz[u] = vz;  // now: vrel
      S.delta[u] = delta;
      S.r2[u] = sd;                                 // now: delta^(1/2)
      S.sr[u] = std::sqrt(sd);                      // now: delta^(1/4)
    }
  }
#pragma omp simd
  for (int u = 0; u < m; ++u) {
    const double nx = S.dx[u], ny = S.dy[u], nz = S.dz[u];
    const double vx = S.dvx[u], vy = S.dvy[u], vz = S.dvz[u];
    const double vn = vx * nx + vy * ny + vz * nz;
    const double unp = Law::memory ? S.unp[u] : 0.0;
    const double dmx = Law::memory ? S.dmx[u] : 0.0;
    const double c3 = Law::extra ? S.c3[u] : 0.0;
    const double c4 = Law::extra ? S.c4[u] : 0.0;
    const NormalStep ns = Law::template step<Clip>(
        NormalIn{S.kn[u], S.cn[u], c3, c4, S.delta[u], S.r2[u], S.sr[u], vn, S.fnd[u], unp, dmx, dt});
    S.un[u] = ns.un;
    S.wdn[u] = ns.wd;
    S.fnd[u] = ns.fw;
    if constexpr (Law::memory) S.dmx[u] = ns.dmax;
    const double fn = ns.fn;
    S.fn[u] = fn;
    S.vn[u] = vn;
    S.fx[u] = fn * nx; S.fy[u] = fn * ny; S.fz[u] = fn * nz;
    if constexpr (Tangential) {
      const TangentialSpring ts = tangential_spring(nx, ny, nz, vx, vy, vz, vn, S.sx[u], S.sy[u], S.sz[u], dt);
      S.sx[u] = ts.sx; S.sy[u] = ts.sy; S.sz[u] = ts.sz;
      S.dvx[u] = ts.vtx; S.dvy[u] = ts.vty; S.dvz[u] = ts.vtz;  // now: vt
    }
  }
  if constexpr (Tangential) {
#pragma omp simd
    for (int u = 0; u < m; ++u) {
      const double nx = S.dx[u], ny = S.dy[u], nz = S.dz[u];
      const TangentialForce tf =
          tangential_force(S.kt[u] * S.r2[u], S.ct[u] * S.sr[u], S.mus[u], S.fn[u], S.dvx[u], S.dvy[u], S.dvz[u],
                           S.sx[u], S.sy[u], S.sz[u], S.tdx[u], S.tdy[u], S.tdz[u], S.tsx[u], S.tsy[u], S.tsz[u],
                           S.ut[u], dt);
      S.wdt[u] = tf.wdt;
      S.wsl[u] = tf.wsl;
      S.sx[u] = tf.sx; S.sy[u] = tf.sy; S.sz[u] = tf.sz;
      S.tdx[u] = tf.tdx; S.tdy[u] = tf.tdy; S.tdz[u] = tf.tdz;
      S.tsx[u] = tf.tsx; S.tsy[u] = tf.tsy; S.tsz[u] = tf.tsz;
      S.ut[u] = tf.ut;
      S.fx[u] += tf.ftx; S.fy[u] += tf.fty; S.fz[u] += tf.ftz;
      // n x ft (torques: tau_a = -R_a n x ft, tau_b = -R_b n x ft)
      S.cx[u] = ny * tf.ftz - nz * tf.fty;
      S.cy[u] = nz * tf.ftx - nx * tf.ftz;
      S.cz[u] = nx * tf.fty - ny * tf.ftx;
    }
  }
}

// Compiled for AVX-512, AVX2 and generic x86-64, chosen at run time (the lanes are
// independent and -ffp-contract=off forbids fused multiply-adds: every clone computes the
// same bits as the generic code, only more contacts at once). One set per law of the list
// (the law's tag selects the overload).
template <class Law> struct LawTag {};
#define MILLSIM_LAW_STEPS(L)                                                                                       \
  MILLSIM_CLONES void contact_step_tc(LawTag<L>, Soa& S, int m, double dt) { contact_step<L, true, true>(S, m, dt); }   \
  MILLSIM_CLONES void contact_step_t(LawTag<L>, Soa& S, int m, double dt) { contact_step<L, true, false>(S, m, dt); }   \
  MILLSIM_CLONES void contact_step_c(LawTag<L>, Soa& S, int m, double dt) { contact_step<L, false, true>(S, m, dt); }   \
  MILLSIM_CLONES void contact_step_n(LawTag<L>, Soa& S, int m, double dt) { contact_step<L, false, false>(S, m, dt); }  \
  MILLSIM_CLONES void wall_step_tc(LawTag<L>, Soa& S, int m, double dt) { contact_step<L, true, true, false>(S, m, dt); } \
  MILLSIM_CLONES void wall_step_t(LawTag<L>, Soa& S, int m, double dt) { contact_step<L, true, false, false>(S, m, dt); } \
  MILLSIM_CLONES void wall_step_c(LawTag<L>, Soa& S, int m, double dt) { contact_step<L, false, true, false>(S, m, dt); } \
  MILLSIM_CLONES void wall_step_n(LawTag<L>, Soa& S, int m, double dt) { contact_step<L, false, false, false>(S, m, dt); }
MILLSIM_LAW_STEPS(ViscousHertz)
MILLSIM_LAW_STEPS(HysteresisHertz)
MILLSIM_LAW_STEPS(LinearDashpot)
MILLSIM_LAW_STEPS(ThorntonNing)
MILLSIM_LAW_STEPS(WaltonBraun)
#undef MILLSIM_LAW_STEPS
// The batch's step for kernel F (pair or wall).
template <class F, bool Geometry>
[[gnu::always_inline]] inline void batch_step(Soa& S, int m, double dt) {
  constexpr LawTag<typename F::law> tag{};
  if constexpr (Geometry) {
    if constexpr (F::tangential && F::clip) contact_step_tc(tag, S, m, dt);
    else if constexpr (F::tangential) contact_step_t(tag, S, m, dt);
    else if constexpr (F::clip) contact_step_c(tag, S, m, dt);
    else contact_step_n(tag, S, m, dt);
  } else {
    if constexpr (F::tangential && F::clip) wall_step_tc(tag, S, m, dt);
    else if constexpr (F::tangential) wall_step_t(tag, S, m, dt);
    else if constexpr (F::clip) wall_step_c(tag, S, m, dt);
    else wall_step_n(tag, S, m, dt);
  }
}
// eval_contact's updates of the history h, the energy accumulators and the impact log lh
// (Log kernels) from contact u of a batch computed by contact_step: the same operations in
// the same order (a fresh contact starts from empty records). Returns the force on a.
template <class F>
[[gnu::always_inline]] inline Vec3 apply_step(const Soa& S, int u, bool first, double m_R, double t,
                                              ContactHist& h, LogHist* lh, EnergyAcc& acc) {
  if (first) {
    h = ContactHist{};
    h.touching = 1;
  }
  h.un = S.un[u];
  acc.d_normal += S.wdn[u];
  h.fnd_prev = S.fnd[u];
  if constexpr (F::law::memory) h.dmax = static_cast<float>(S.dmx[u]);
  if constexpr (F::tangential) {
    h.spring = Vec3{S.sx[u], S.sy[u], S.sz[u]};
    acc.d_tangential += S.wdt[u];
    acc.d_sliding += S.wsl[u];
    h.ftd_prev = Vec3{S.tdx[u], S.tdy[u], S.tdz[u]};
    h.fts_prev = Vec3{S.tsx[u], S.tsy[u], S.tsz[u]};
    h.ut_prev = S.ut[u];
  }
  if constexpr (F::log) {
    if (first) {
      *lh = LogHist{};
      lh->e_coll = 0.5 * m_R * S.vn[u] * S.vn[u];  // Eqs. 16-17
      lh->t_start = t;
    }
    lh->ed_n += S.wdn[u];
    lh->ed_t += F::tangential ? S.wdt[u] : 0.0;
    if constexpr (F::channels) lh->ed_s += S.wsl[u];
    // Peaks without a branch (it was mispredicted); std::max(a, b) = a < b ? b : a keeps the
    // old value on a NaN, as the comparison did.
    lh->f_peak = std::max(lh->f_peak, S.fn[u]);
    lh->d_peak = std::max(lh->d_peak, S.delta[u]);
  }
  return Vec3{S.fx[u], S.fy[u], S.fz[u]};
}

}  // namespace
}  // namespace millsim::dem
