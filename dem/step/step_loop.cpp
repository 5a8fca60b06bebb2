// The step path, one translation unit. step(n) cuts n into regions of at most 1000 steps;
// step_region picks the kernel of a region (the normal law and the effects: tangential,
// rolling, logging, clipped attraction: 48 instantiations) and runs run_steps<F>: one parallel
// region, two barriers a step — part A; the rebuild of the list when a particle has moved half
// the skin; the pair loop; part D (the other threads' force buffers, the walls, the
// integration kernels).
// Everything the step loop calls or inlines is compiled in this one translation unit, as when
// dem/ was one file, and so to the machine code of then (docs/ARCHITECTURE.md, "dem", gives
// the few differences): with the contact step, the wall candidates, the integration kernels
// or the rebuild in translation units of their own, the compiler allocated registers and
// inlined differently in the pair loop and the step loop (the arithmetic the same).
// Its parts in dem/step/ are included here and nowhere else. Enters: the state at the call;
// leaves: the state n steps on, each region's events and energy blocks (processed at its end:
// process_events, dem/events.cpp), the phase times. Hot: all of it.
#include "dem/simulation.hpp"

#include <omp.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

#include "dem/internal.hpp"

#define MILLSIM_DEM_STEP_TU 1  // (the parts below are this translation unit's)
#include "dem/step/shared.hpp"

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
    const NormalStep ns =
        Law::template step<Clip>(NormalIn{S.kn[u], S.cn[u], S.delta[u], S.r2[u], S.sr[u], vn, S.fnd[u], unp, dmx, dt});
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
    // Peaks without a branch (it was mispredicted); std::max(a, b) = a < b ? b : a keeps the
    // old value on a NaN, as the comparison did.
    lh->f_peak = std::max(lh->f_peak, S.fn[u]);
    lh->d_peak = std::max(lh->d_peak, S.delta[u]);
  }
  return Vec3{S.fx[u], S.fy[u], S.fz[u]};
}

// The mill's shell and end caps for a particle at x (radius r, touching wall slots mask):
// each wall it may touch, in slot order, as visit(slot, n, delta, rc, vw) — n the unit normal
// from the wall to the particle, delta the overlap (<= 0: apart), rc the contact point on the
// wall, vw the wall's velocity there (the drum turns at om about z). The shell is the inner
// cylinder treated locally as a plane (R* = R of the particle). Updates the largest
// excursion of a centre beyond the vessel (radially, axially).
template <class Visit>
[[gnu::always_inline]] inline void mill_shell_caps(const Vec3& x, double r, std::uint32_t mask, double R,
                                                   double hl, double om, double& excursion, Visit&& visit) {
  const double rxy2 = x.x * x.x + x.y * x.y;
  if (rxy2 > (R - r) * (R - r) || (mask & (1u << kSlotShell))) {
    const double rxy = std::sqrt(rxy2);
    const double inv = rxy > 0 ? 1.0 / rxy : 0.0;
    const Vec3 n{-x.x * inv, -x.y * inv, 0.0};
    const Vec3 rc{x.x * inv * R, x.y * inv * R, x.z};
    visit(kSlotShell, n, rxy + r - R, rc, Vec3{-om * rc.y, om * rc.x, 0.0});
    const double exc = rxy - R;
    if (exc > excursion) excursion = exc;
  }
  // End caps z = -L/2 and z = +L/2, rotating with the drum.
  const Vec3 vcap{-om * x.y, om * x.x, 0.0};
  if (x.z - r < -hl || (mask & (1u << kSlotCapLo)))
    visit(kSlotCapLo, Vec3{0, 0, 1}, -hl - (x.z - r), Vec3{x.x, x.y, -hl}, vcap);
  if (x.z + r > hl || (mask & (1u << kSlotCapHi)))
    visit(kSlotCapHi, Vec3{0, 0, -1}, x.z + r - hl, Vec3{x.x, x.y, hl}, vcap);
  const double ez = std::fabs(x.z) - hl;
  if (ez > excursion) excursion = ez;
}

// The particles of [p0, p1) that may touch a wall of the mill: near the shell (R), a lifter's
// tip circle (Rl) or an end cap (z = -hl, +hl), or touching a wall slot (wmask) — wall_forces'
// tests, same expressions — written to cand in index order; returns their number. The tests
// in a vectorised loop (flags), then a scalar pass compacts the flagged. Most of the bed is
// in none: visiting every particle was a branchy pass.
MILLSIM_CLONES int wall_candidates(int p0, int p1, const Vec3* __restrict pos,
                                   const double* __restrict rad, const std::uint32_t* __restrict wmask,
                                   double R, double Rl, double hl, int* __restrict cand) {
  constexpr int kChunk = 256;
  alignas(64) std::uint8_t flag[kChunk];
  int nc = 0;
  for (int ib = p0; ib < p1; ib += kChunk) {
    const int m = std::min(p1 - ib, kChunk);
    const double* __restrict px = &pos[ib].x;  // Vec3 = 3 doubles (vec3.hpp)
    const double* __restrict rr = rad + ib;
    const std::uint32_t* __restrict wm = wmask + ib;
#pragma omp simd
    for (int u = 0; u < m; ++u) {
      const double x = px[3 * u], y = px[3 * u + 1], z = px[3 * u + 2];
      const double r = rr[u];
      const double rxy2 = x * x + y * y;
      flag[u] = static_cast<std::uint8_t>((wm[u] != 0) | (rxy2 > (R - r) * (R - r)) |
                                          (rxy2 > (Rl - r) * (Rl - r)) | (z - r < -hl) | (z + r > hl));
    }
    for (int u = m; u < (m + 7) / 8 * 8; ++u) flag[u] = 0;
    // Compaction, 8 flags (bytes of 0 or 1) a word: most of the bed is near no wall, so most
    // words are 0 and cost one load and one branch. (One flag at a time, the pass was half of
    // the function: perf annotate on 30-3.) On a little-endian CPU flag u + b is bit 8 b of
    // the word, so the lowest set bit, cleared in turn, gives the flags in index order.
    for (int u = 0; u < m; u += 8) {
      std::uint64_t word;
      std::memcpy(&word, flag + u, 8);
      if constexpr (std::endian::native == std::endian::little) {
        while (word != 0) {
          cand[nc++] = ib + u + (std::countr_zero(word) >> 3);
          word &= word - 1;
        }
      } else if (word != 0) {
        for (int b = 0; b < 8; ++b) {
          cand[nc] = ib + u + b;
          nc += flag[u + b];
        }
      }
    }
  }
  return nc;
}

}  // namespace

}  // namespace millsim::dem

#include "dem/step/integrate.hpp"
#include "dem/step/integrate_avx512.hpp"
#include "dem/step/integrate_avx2.hpp"

namespace millsim::dem {

double Simulation::drum_speed(double t) const {
  if (!scene_.mill.enabled || !rotating_ || t < t_rot0_) return 0.0;
  const double ramp = scene_.mill.ramp_time;
  if (ramp <= 0) return scene_.mill.speed;
  return scene_.mill.speed * std::min(1.0, (t - t_rot0_) / ramp);
}

void Simulation::start_rotation(double t0) {
  rotating_ = true;
  t_rot0_ = t0;
}

}  // namespace millsim::dem

#include "dem/step/neighbour_list.hpp"

namespace millsim::dem {

// ---------------------------------------------------------------------------------------
// Forces.

template <class F>
void Simulation::pair_forces(int tid, double t) {
  // Forces on the particles this thread owns (part_split_) go straight into the particle
  // arrays; those on another thread's particles into this thread's buffer (fbuf_), whose
  // entries (foreign_) the owner adds in part D. A particle's cache lines are then written by
  // one core only (thread 0 writing other threads' particles made their lines move between
  // the cores every step), and no whole buffer is swept (one thread: everything direct).
  // A particle that other threads' rows write to as well (shared_) gets each contribution
  // logged instead (log_to), for its owner to replay in thread order: every particle's force
  // is then its contributions summed in list order, as one thread sums them.
  //
  // Three stages per batch of up to kBatch candidate entries, taken across rows:
  //  (1) per chunk of a row's list entries, a branch-free pass computes every distance and
  //      keeps the entries that touch or have history (as a branch, the touching test was
  //      mispredicted on a large share of the entries);
  //  (2) the touching candidates' inputs are gathered into arrays (Soa) and the Hertz–Mindlin
  //      step (contact_step: eval_contact's Eqs. 8, 12, 18) is computed for all of them in
  //      branch-free loops the compiler vectorises: the contacts are independent, so the
  //      chained square roots and divisions of one contact overlap with those of the others;
  //  (3) the results are applied in list order: history, energies, forces, impact log,
  //      ends of contacts. Every quantity is computed with the same operations in the same
  //      order as eval_contact, and every sum is made in list order, so the results are
  //      bit-identical to one contact at a time (and agree with a brute-force loop over
  //      eval_contact to round-off: tests/dem/test_kernel.cpp).
  const bool direct = nthreads_ == 1;
  Vec3* const fo = frc_.data();  // own particles: straight into the arrays
  Vec3* const to = trq_.data();
  double* const ro = roll_.data();
  Vec3* const ff = direct ? fo : fbuf_[tid].data();  // another thread's: into the buffer
  Vec3* const tf = direct ? to : tbuf_[tid].data();
  double* const rf = direct ? ro : rbuf_[tid].data();
  const unsigned p0 = static_cast<unsigned>(part_split_[tid]);
  const unsigned pn = static_cast<unsigned>(part_split_[tid + 1]) - p0;
  auto own = [&](int j) { return static_cast<unsigned>(j) - p0 < pn; };
  // A particle that other threads' rows write to as well: its contributions are logged for
  // its owner (shared_, flog_; never with one thread).
  const std::uint8_t* const shared = direct ? nullptr : shared_.data();
  FLogBuf* const logs = direct ? nullptr : &flog_[static_cast<std::size_t>(tid) * nthreads_];
  auto log_to = [&](int j, const Vec3& f, const Vec3& tq, double r) __attribute__((noinline)) {
    int q = 0;
    while (j >= part_split_[q + 1]) ++q;
    logs[q].push_back(FLog{j, f, tq, r});
  };
  // The energies of the rows of block b (kBlock rows) go to pacc_[b]: the block's sum is made
  // in list order by one thread.
  BlockAcc ba{pacc_.data(), kBlockShift};
  EnergyAcc& acc = ba.acc;

  const Vec3* x = pos_.data();
  const Vec3* v = vel_.data();
  const Vec3* w = omg_.data();
  const double* rad = rad_.data();
  const std::int32_t* sp = spc_.data();
  const std::int32_t* nb = nbr_.data();
  std::int32_t* hx = hidx_.data();
  HistPool& P = pool_[tid];
  const double dt = dt_;
  const int r0 = row_split_[tid], r1 = row_split_[tid + 1];
  KeyBuf& keys = tkey_[tid];
  if (!direct) {
    for (int q = 0; q < nthreads_; ++q) logs[q].clear();
    // This thread's buffer slots (the other threads' particles its rows write to) are zeroed
    // here by their writer, not by their owner after it has read them in part D: the owner
    // then only reads the lines (one transfer between the cores), where reading and then
    // zeroing took them over and this thread's first write took them back (three). Part D of
    // the last step is done (the barrier before this phase).
    const std::int32_t* fl = foreign_[tid].data();
    for (int q = 0; q < nthreads_; ++q) {
      if (q == tid) continue;
      for (int e = fsplit_[tid][q]; e < fsplit_[tid][q + 1]; ++e) {
        const int j = fl[e];
        ff[j] = Vec3{};
        if constexpr (F::tangential) tf[j] = Vec3{};
        if constexpr (F::rolling) rf[j] = 0.0;
      }
    }
  }
  constexpr int kChunk = 64;
  // Candidates of the batch (list entry, row, squared distance), in list order.
  std::int32_t ck[kBatch], ci[kBatch];
  double cr2[kBatch];
  int nc = 0;
  Soa S;
  std::int32_t first[kBatch];
  const PairParams* pm[kBatch];  // the touching contacts' pair parameters (looked up once, in the gather)
  // The open row (its sums go to the buffers when the next row with candidates begins, or at
  // the end: rows without candidates add nothing).
  // process() works on a local copy (registers; a captured reference is memory, a
  // store-to-load chain per contact) and writes it back.
  struct RowAcc {
    int cur = -1;
    Vec3 fi{}, ti{};
    double rolli = 0;
  } row;
  auto flush_row = [&](RowAcc& r) {
    if (r.cur < 0) return;
    if (!direct && shared[r.cur]) [[unlikely]] {
      log_to(r.cur, r.fi, r.ti, r.rolli);
    } else {
      const bool o = own(r.cur);
      (o ? fo : ff)[r.cur] += r.fi;
      if constexpr (F::tangential) (o ? to : tf)[r.cur] += r.ti;
      if constexpr (F::rolling) (o ? ro : rf)[r.cur] += r.rolli;
    }
    r.fi = Vec3{};
    r.ti = Vec3{};
    r.rolli = 0;
  };
  auto process = [&]() {
    // The captures in locals (registers: through the closure they were reloaded after every
    // store that might alias them); the pools' data re-read after an acquire (it may grow).
    const Vec3* __restrict const lx = x;
    const Vec3* __restrict const lv = v;
    const Vec3* __restrict const lw = w;
    const double* __restrict const lrad = rad;
    const std::int32_t* __restrict const lnb = nb;
    const std::int32_t* __restrict const lsp = sp;
    std::int32_t* __restrict const lhx = hx;
    const PairParams* __restrict const lpp = pp_.data();
    const std::size_t lns = static_cast<std::size_t>(ns_);
    const int lnc = nc;
    ContactHist* lh = P.h.data();
    LogHist* ll = P.l.data();
    // (2a) Gather.
    int m = 0;
    for (int u = 0; u < lnc; ++u) {
      const int k = ck[u], i = ci[u], j = lnb[k];
      const double sr = lrad[i] + lrad[j];
      if (cr2[u] >= sr * sr) continue;  // an end (stage 3)
      const double ri = lrad[i], rj = lrad[j];
      const Vec3 d = lx[i] - lx[j];
      const Vec3 dv = lv[i] - lv[j];
      const Vec3 ws = ri * lw[i] + rj * lw[j];
      const PairParams& p = lpp[static_cast<std::size_t>(lsp[i]) * lns + lsp[j]];
      S.dx[m] = d.x; S.dy[m] = d.y; S.dz[m] = d.z;
      S.r2[m] = cr2[u];
      S.sr[m] = sr;
      S.dvx[m] = dv.x; S.dvy[m] = dv.y; S.dvz[m] = dv.z;
      S.wsx[m] = ws.x; S.wsy[m] = ws.y; S.wsz[m] = ws.z;
      pm[m] = &p;
      S.kn[m] = p.kn; S.cn[m] = p.cn;
      const std::int32_t q = lhx[k];
      const bool fresh = q < 0 || lh[q].touching == 0;
      first[m] = fresh;
      if (fresh) {  // eval_contact: h = ContactHist{}
        S.fnd[m] = 0;
        if constexpr (F::law::memory) { S.unp[m] = 0; S.dmx[m] = 0; }
        if constexpr (F::tangential) {
          S.sx[m] = S.sy[m] = S.sz[m] = 0;
          S.tdx[m] = S.tdy[m] = S.tdz[m] = 0;
          S.tsx[m] = S.tsy[m] = S.tsz[m] = 0;
          S.ut[m] = 0;
        }
      } else {
        const ContactHist& h = lh[q];
        S.fnd[m] = h.fnd_prev;
        if constexpr (F::law::memory) { S.unp[m] = h.un; S.dmx[m] = h.dmax; }
        if constexpr (F::tangential) {
          S.sx[m] = h.spring.x; S.sy[m] = h.spring.y; S.sz[m] = h.spring.z;
          S.tdx[m] = h.ftd_prev.x; S.tdy[m] = h.ftd_prev.y; S.tdz[m] = h.ftd_prev.z;
          S.tsx[m] = h.fts_prev.x; S.tsy[m] = h.fts_prev.y; S.tsz[m] = h.fts_prev.z;
          S.ut[m] = h.ut_prev;
        }
      }
      if constexpr (F::tangential) { S.kt[m] = p.kt; S.ct[m] = p.ct; S.mus[m] = p.mu_s; }
      ++m;
    }
    // (2b) The contact step (see contact_step).
    batch_step<F, true>(S, m, dt);
    // (3) Apply, in list order.
    m = 0;
    RowAcc ra = row;
    for (int u = 0; u < lnc; ++u) {
      const int k = ck[u], i = ci[u], j = lnb[k];
      if (i != ra.cur) {
        flush_row(ra);
        ra.cur = i;
        ba.at(i);
      }
      const double ri = lrad[i], rj = lrad[j];
      const double sr = ri + rj;
      if (cr2[u] >= sr * sr) {
        if (const std::int32_t q = lhx[k]; q >= 0) {
          ContactHist& h = lh[q];
          lhx[k] = -1;
          P.free.push_back(q);
          const Vec3 d = lx[i] - lx[j];
          const double dist = std::sqrt(cr2[u]);
          const Vec3 n = d * (1.0 / dist);
          const Vec3 vrel = (lv[i] - lv[j]) - cross(ri * lw[i] + rj * lw[j], n);
          end_contact<F>(n, vrel, dt, h, F::log ? &ll[q] : nullptr, acc);
          if constexpr (F::log) {
            const PairParams& p = lpp[static_cast<std::size_t>(lsp[i]) * lns + lsp[j]];
            if (p.log_type >= 0) {
              const LogHist& l = ll[q];
              tev_[tid].push_back({l.t_start, t, l.ed_n, l.ed_t, l.e_coll, l.f_peak, l.d_peak,
                                   id_[i], id_[j], static_cast<std::int16_t>(lsp[i]),
                                   static_cast<std::int16_t>(lsp[j]),
                                   static_cast<std::int16_t>(p.log_type)});
              keys.push_back(kKeyPair | static_cast<std::uint64_t>(k));
            }
          }
        }
        continue;
      }
      std::int32_t q = lhx[k];
      if (q < 0) {  // new contact: a slot of this thread's pool
        q = P.acquire(F::log);
        lh = P.h.data();
        ll = P.l.data();
        lhx[k] = q;
      }
      const Vec3 force =
          apply_step<F>(S, m, first[m], pm[m]->m_R, t, lh[q], F::log ? &ll[q] : nullptr, acc);
      ra.fi += force;
      Vec3 tj{};
      double rj_roll = 0;
      if constexpr (F::tangential) {
        const Vec3 c{S.cx[m], S.cy[m], S.cz[m]};
        ra.ti -= ri * c;
        tj = rj * c;
      }
      if constexpr (F::rolling) {
        const double mr = pm[m]->mu_r * std::fabs(S.fn[m]);
        ra.rolli += mr * ri;
        rj_roll = mr * rj;
      }
      if (!direct && shared[j]) [[unlikely]] {
        log_to(j, -force, -tj, rj_roll);  // (a - b is a + (-b): the same bits in the replay)
      } else {
        const bool oj = own(j);
        (oj ? fo : ff)[j] -= force;
        if constexpr (F::tangential) (oj ? to : tf)[j] -= tj;
        if constexpr (F::rolling) (oj ? ro : rf)[j] += rj_roll;
      }
      ++m;
    }
    row = ra;
    nc = 0;
  };
  // The j side's first reads and writes of a step. With the half list a particle j is first
  // reached from the rows of the cells behind it, up to a slab of the cell order (about 1150
  // particles on 3-1.5) ahead of row i; on a large bed its lines have left the caches since
  // the last step's part D, and the gather's and the apply's loads of v, w, F, T of j then
  // waited on memory (perf annotate on 3-1.5: the update of F[j] alone 12 % of the samples
  // of the pair loop, against 3 % on 3-1.5q). So the particle data up to the farthest j of
  // each row (its last entry: the runs are in cell order) are prefetched as one stream, 8
  // particles (3 lines of each Vec3 array) at a time. A large particle's row reaches farther
  // and is skipped; the stream runs kStreamAhead = 40 particles past that j (stage 1 reads x[j] at
  // once) and moves at most 64 particles a row. By default only on beds of
  // kPrefetchStreamMin particles or more (the data of a step, about 0.4 KB a particle, then
  // exceed what stays in the caches between steps: 3-1.5q's 11,001 particles gave 65 ns a
  // contact without it, 3-1.5's 44,004 116 ns); below, the stream only adds instructions.
  // No value changes (Pairs.PrefetchStreamChangesNoBit).
  const bool stream = prefetch_stream_on();
  constexpr int kStreamAhead = 40;  // particles past a row's farthest j (the blocks of 8 start at multiples of 8)
  int pf_next = r0 & ~7;
  const int pf_end = static_cast<int>(pos_.size());
  const double rsplit = grid_.rsplit;
  auto prefetch_to = [&](int front) {
    front = std::min({front, pf_end, pf_next + 64});
    for (; pf_next < front; pf_next += 8) {
      const bool o = own(pf_next);
      for (int l = 0; l < 192; l += 64) {
        __builtin_prefetch(reinterpret_cast<const char*>(x + pf_next) + l, 0, 3);
        __builtin_prefetch(reinterpret_cast<const char*>(v + pf_next) + l, 0, 3);
        __builtin_prefetch(reinterpret_cast<const char*>(w + pf_next) + l, 0, 3);
        if (o) {
          __builtin_prefetch(reinterpret_cast<const char*>(fo + pf_next) + l, 1, 3);
          if constexpr (F::tangential) __builtin_prefetch(reinterpret_cast<const char*>(to + pf_next) + l, 1, 3);
        }
      }
      __builtin_prefetch(rad + pf_next, 0, 3);
      if constexpr (F::rolling) {
        if (o) __builtin_prefetch(ro + pf_next, 1, 3);
      }
    }
  };
  for (int i = r0; i < r1; ++i) {
    const Vec3 xi = x[i];
    const double ri = rad[i];
    const int k1 = row_[i + 1];
    if (stream && k1 > row_[i] && !(ri > rsplit)) prefetch_to(nb[k1 - 1] + 1 + kStreamAhead);
    for (int kb = row_[i]; kb < k1; kb += kChunk) {
      const int ke = std::min(k1, kb + kChunk);
      // (1) Candidates, branch-free. The count in a local (a register): the lambdas capture
      // nc by reference, which kept it in memory, a store-to-load chain per entry. (A
      // vectorised pass, flags then compaction, was slower: its gathers are emulated.)
      int n = nc;
      for (int k = kb; k < ke; ++k) {
        const int j = nb[k];
        const Vec3 d = xi - x[j];
        const double r2 = dot(d, d);
        const double sr = ri + rad[j];
        ck[n] = k;
        ci[n] = i;
        cr2[n] = r2;
        n += static_cast<int>((r2 < sr * sr) | (hx[k] >= 0));
      }
      nc = n;
      if (nc > kBatch - kChunk) process();
    }
  }
  process();
  flush_row(row);
  ba.done();
}

template <class F>
void Simulation::wall_forces(std::size_t i, int tid, double t, double om, double phi, EnergyAcc& acc,
                             double& excursion) {
  const Vec3 x = pos_[i], v = vel_[i], w = omg_[i];
  const double r = rad_[i];
  const int s = spc_[i];
  ContactHist* wh = &whist_[i * nslots_];
  LogHist* wl = F::log ? &wlog_[i * nslots_] : nullptr;
  std::uint32_t mask = wmask_[i];  // bit q: wall slot q touching (avoids loading wh)
  Vec3 f{}, tq{};
  double roll = 0;
  // One wall contact (or its end); b is the wall, n from the wall to the particle.
  auto contact = [&](int slot, int wtype, const Vec3& n, double delta, const Vec3& rc,
                     const Vec3& vw, bool drum) __attribute__((always_inline)) {
    ContactHist& h = wh[slot];
    const Vec3 vrel = v - r * cross(w, n) - vw;
    const PairParams& p = wp_[s * n_wall_types_ + wtype];
    const bool touching = (mask >> slot) & 1u;  // the slot's records are valid only if set
    if (delta <= 0) {
      if (touching) {
        acc.w_wall += 0.5 * dot(h.f_prev, vw) * dt_;
        end_contact<F>(n, vrel, dt_, h, F::log ? &wl[slot] : nullptr, acc);
        mask &= ~(1u << slot);
        if constexpr (F::log) {
          if (p.log_type >= 0) {
            const LogHist& l = wl[slot];
            tev_[tid].push_back({l.t_start, t, l.ed_n, l.ed_t, l.e_coll, l.f_peak, l.d_peak,
                                 id_[i], -1 - slot, static_cast<std::int16_t>(s), -1,
                                 static_cast<std::int16_t>(p.log_type)});
            tkey_[tid].push_back(wall_key(i, slot));
          }
        }
      }
      return;
    }
    if (!touching) h.touching = 0;  // a contact begins: eval_contact starts from empty records
    const ContactOut o = eval_contact<F>(p, n, delta, vrel, dt_, t, h,
                                         F::log ? &wl[slot] : nullptr, acc);
    acc.w_wall += 0.5 * dot(h.f_prev + o.force, vw) * dt_;  // trapezoid, contact.hpp
    h.f_prev = o.force;
    mask |= 1u << slot;
    if (drum) acc.torque += cross(rc, o.force).z * dt_;  // ∫ torque dt
    f += o.force;
    if constexpr (F::tangential) tq -= r * cross(n, o.ft);
    if constexpr (F::rolling) roll += p.mu_r * std::fabs(o.fn) * r;
  };
  int base = 0;
  if (scene_.mill.enabled) {
    const auto& m = scene_.mill;
    const double R = m.radius, hl = 0.5 * m.length;
    mill_shell_caps(x, r, mask, R, hl, om, excursion,
                    [&](int slot, const Vec3& n, double delta, const Vec3& rc, const Vec3& vw) {
                      contact(slot, 0, n, delta, rc, vw, true);
                    });
    base = 3;
    if (scene_.effects.lifters) {
      const auto& L = m.lifters;
      bool used[2] = {false, false};
      auto geom = [&](int k, Vec3& n, double& delta, Vec3& rc) { lifter_geometry(m, phi, k, x, r, n, delta, rc); };
      const double rxy2 = x.x * x.x + x.y * x.y;
      if (rxy2 > (R - L.height - r) * (R - L.height - r) || (mask & (3u << kSlotLifter))) {
        for (int k = 0; k < L.count; ++k) {
          Vec3 n, rc;
          double delta;
          geom(k, n, delta, rc);
          int slot = -1;
          for (int q = 0; q < 2; ++q)
            if (((mask >> (kSlotLifter + q)) & 1u) && wh[kSlotLifter + q].key == k) slot = q;
          if (delta <= 0 && slot < 0) continue;
          if (slot < 0)
            for (int q = 0; q < 2; ++q)
              if (!((mask >> (kSlotLifter + q)) & 1u) && !used[q]) { slot = q; break; }
          if (slot < 0) continue;  // a third simultaneous lifter contact: not possible here
          used[slot] = true;
          contact(kSlotLifter + slot, 0, n, delta, rc, Vec3{-om * rc.y, om * rc.x, 0.0}, true);
          wh[kSlotLifter + slot].key = k;
        }
      }
      for (int q = 0; q < 2; ++q)
        if (!used[q] && (mask & (1u << (kSlotLifter + q)))) {
          Vec3 n, rc;
          double delta;
          geom(wh[kSlotLifter + q].key, n, delta, rc);
          contact(kSlotLifter + q, 0, n, std::min(delta, 0.0), rc, Vec3{-om * rc.y, om * rc.x, 0.0}, true);
        }
      base = 5;
    }
  }
  const int wt0 = scene_.mill.enabled ? 1 : 0;
  for (std::size_t p = 0; p < scene_.planes.size(); ++p) {
    const Plane& pl = scene_.planes[p];
    const double dist = dot(x - pl.point, pl.normal);
    const int slot = base + static_cast<int>(p);
    if (dist < r || (mask & (1u << slot)))
      contact(slot, wt0 + static_cast<int>(p), pl.normal, r - dist, x - dist * pl.normal, pl.velocity, false);
  }
  wmask_[i] = mask;
  frc_[i] += f;
  if constexpr (F::tangential) trq_[i] += tq;
  if constexpr (F::rolling) roll_[i] += roll;
}

template <class F>
void Simulation::wall_forces_mill(const int* cand, int nc, int tid, double t, double om,
                                  EnergyAcc* bacc, double& excursion) {
  // wall_forces for the shell and the two end caps, in three stages per batch of particles:
  // (1) per particle, in slot order, the geometry of each wall it may touch (wall_forces'
  // tests and expressions) and the gathered inputs of each touching contact; (2) the contact
  // step of the batch (contact_step, vectorised; eval_contact's operations); (3) the results
  // applied in the order wall_forces applies them (per particle, slot by slot: history,
  // energies, wall work, torque, end of contacts, its force sums), so every sum is made in
  // the same order: bit-identical to wall_forces. (A candidate with no wall contact at all
  // is not written back; wall_forces adds its zero sums, which can only turn a -0.0 force
  // component into +0.0.)
  const auto& mill = scene_.mill;
  const double R = mill.radius, hl = 0.5 * mill.length;
  const double dt = dt_;
  struct Item {
    int i, slot, m;  // particle, wall slot, index in the Soa (-1: the contact ends)
    bool first;
    Vec3 n, vrel, rc, vw;
    const PairParams* p;
  };
  constexpr int kItems = kBatch;  // at most 3 per particle: a batch holds >= 42 particles
  constexpr int kWallAhead = 6;   // candidates ahead (3 and 12 gave the same)
  Item it[kItems];
  Soa S;
  int ni = 0, m = 0;
  auto apply = [&]() {
    batch_step<F, false>(S, m, dt);
    int cur = -1;
    std::uint32_t mask = 0;
    Vec3 f{}, tq{};
    double roll = 0;
    // The energies of the particles of block b go to bacc[b] (Simulation::wacc_).
    BlockAcc ba{bacc, kBlockShift};
    EnergyAcc& acc = ba.acc;
    auto flush = [&]() {
      if (cur < 0) return;
      wmask_[cur] = mask;
      frc_[cur] += f;
      if constexpr (F::tangential) trq_[cur] += tq;
      if constexpr (F::rolling) roll_[cur] += roll;
      f = Vec3{};
      tq = Vec3{};
      roll = 0;
    };
    for (int e = 0; e < ni; ++e) {
      const Item& c = it[e];
      if (c.i != cur) {
        flush();
        cur = c.i;
        mask = wmask_[cur];
        ba.at(cur);
      }
      ContactHist& h = whist_[static_cast<std::size_t>(c.i) * nslots_ + c.slot];
      LogHist* lh = F::log ? &wlog_[static_cast<std::size_t>(c.i) * nslots_ + c.slot] : nullptr;
      if (c.m < 0) {  // wall_forces' contact(), delta <= 0 and touching
        acc.w_wall += 0.5 * dot(h.f_prev, c.vw) * dt;
        end_contact<F>(c.n, c.vrel, dt, h, lh, acc);
        mask &= ~(1u << c.slot);
        if constexpr (F::log) {
          if (c.p->log_type >= 0) {
            tev_[tid].push_back({lh->t_start, t, lh->ed_n, lh->ed_t, lh->e_coll, lh->f_peak,
                                 lh->d_peak, id_[c.i], -1 - c.slot,
                                 static_cast<std::int16_t>(spc_[c.i]), -1,
                                 static_cast<std::int16_t>(c.p->log_type)});
            tkey_[tid].push_back(wall_key(c.i, c.slot));
          }
        }
        continue;
      }
      // eval_contact's updates, from the batch's results.
      const int u = c.m;
      const Vec3 force = apply_step<F>(S, u, c.first, c.p->m_R, t, h, lh, acc);
      // wall_forces' contact() after eval_contact.
      acc.w_wall += 0.5 * dot(h.f_prev + force, c.vw) * dt;  // trapezoid, contact.hpp
      h.f_prev = force;
      mask |= 1u << c.slot;
      acc.torque += cross(c.rc, force).z * dt;  // ∫ torque dt (shell and caps turn with the drum)
      f += force;
      const double r = rad_[c.i];
      if constexpr (F::tangential) tq -= r * Vec3{S.cx[u], S.cy[u], S.cz[u]};  // r (n x ft)
      if constexpr (F::rolling) roll += c.p->mu_r * std::fabs(S.fn[u]) * r;
    }
    flush();
    ba.done();
    ni = 0;
    m = 0;
  };
  for (int e = 0; e < nc; ++e) {
    if (ni + 3 > kItems) apply();
    // The wall records of the candidate kWallAhead places on, requested now: on a large bed
    // the slots (3 x 128 bytes a particle, and the logs) are not in the caches, and the
    // gather's first load of a touching slot waited on memory (3-1.5, 1 thread: the walls
    // 10.3 -> 7.8 % of a step; 30-3 and 5-3 level). Only the slots the mask says touch.
    if (e + kWallAhead < nc) {
      const std::size_t i2 = static_cast<std::size_t>(cand[e + kWallAhead]), ns = static_cast<std::size_t>(nslots_);
      for_each_wall_slot(&wmask_[i2], 1, ns, [&](std::size_t q) {
        const std::size_t s2 = i2 * ns + q;
        const char* hp = reinterpret_cast<const char*>(&whist_[s2]);
        __builtin_prefetch(hp, 1, 3);
        __builtin_prefetch(hp + 64, 1, 3);  // ContactHist: two lines
        if constexpr (F::log) __builtin_prefetch(&wlog_[s2], 1, 3);
      });
    }
    const int i = cand[e];
    const Vec3 x = pos_[i], v = vel_[i], w = omg_[i];
    const double r = rad_[i];
    const std::uint32_t mask = wmask_[i];
    const PairParams* p = &wp_[static_cast<std::size_t>(spc_[i]) * n_wall_types_];  // wall type 0: the mill
    const ContactHist* wh = &whist_[static_cast<std::size_t>(i) * nslots_];
    // One wall contact (wall_forces' contact()): an item, gathered into the Soa if touching.
    auto contact = [&](int slot, const Vec3& n, double delta, const Vec3& rc,
                       const Vec3& vw) __attribute__((always_inline)) {
      const ContactHist& h = wh[slot];
      const Vec3 vrel = v - r * cross(w, n) - vw;
      if (delta <= 0) {
        if ((mask >> slot) & 1u) it[ni++] = Item{i, slot, -1, false, n, vrel, rc, vw, p};
        return;
      }
      const bool fresh = ((mask >> slot) & 1u) == 0;
      it[ni++] = Item{i, slot, m, fresh, n, vrel, rc, vw, p};
      S.dx[m] = n.x; S.dy[m] = n.y; S.dz[m] = n.z;
      S.dvx[m] = vrel.x; S.dvy[m] = vrel.y; S.dvz[m] = vrel.z;
      S.delta[m] = delta;
      S.kn[m] = p->kn; S.cn[m] = p->cn;
      S.fnd[m] = fresh ? 0.0 : h.fnd_prev;
      if constexpr (F::law::memory) { S.unp[m] = fresh ? 0.0 : h.un; S.dmx[m] = fresh ? 0.0 : h.dmax; }
      if constexpr (F::tangential) {
        S.kt[m] = p->kt; S.ct[m] = p->ct; S.mus[m] = p->mu_s;
        if (fresh) {  // eval_contact: h = ContactHist{}
          S.sx[m] = S.sy[m] = S.sz[m] = 0;
          S.tdx[m] = S.tdy[m] = S.tdz[m] = 0;
          S.tsx[m] = S.tsy[m] = S.tsz[m] = 0;
          S.ut[m] = 0;
        } else {
          S.sx[m] = h.spring.x; S.sy[m] = h.spring.y; S.sz[m] = h.spring.z;
          S.tdx[m] = h.ftd_prev.x; S.tdy[m] = h.ftd_prev.y; S.tdz[m] = h.ftd_prev.z;
          S.tsx[m] = h.fts_prev.x; S.tsy[m] = h.fts_prev.y; S.tsz[m] = h.fts_prev.z;
          S.ut[m] = h.ut_prev;
        }
      }
      ++m;
    };
    mill_shell_caps(x, r, mask, R, hl, om, excursion, contact);  // wall_forces' geometry
  }
  apply();
}

// One parallel region for n steps. Per step: (A) first half kick + drift of the thread's
// particles, zeroing their force slots; barrier; rebuild if any particle moved more than
// skin/2 (one thread); (C) pair forces of the thread's rows into its buffer; barrier;
// (D) the buffers and logs for the thread's particles (the logs in thread order), walls,
// gravity, rolling resistance, final half kick. D and the next A touch only the thread's own
// particles, so two barriers a step suffice (and one loop does both: part_d_impl). Events and energies are gathered per thread and
// processed after the region (energies by block, events merged: the order of one thread).
template <class F>
void Simulation::run_steps(std::int64_t n) {
  if (!list_valid_) {
    const double c0 = omp_get_wtime();
    rebuild();
    phase_[0].rebuild += omp_get_wtime() - c0;
  }
  const std::size_t N = pos_.size();
  for (int q = 0; q < nthreads_ && nthreads_ > 1; ++q) {
    if (fbuf_[q].size() != N) { fbuf_[q].assign(N, Vec3{}); tbuf_[q].assign(N, Vec3{}); rbuf_[q].assign(N, 0.0); }
  }
  if (wcand_.size() != static_cast<std::size_t>(nthreads_)) wcand_.resize(nthreads_);
  // The energy blocks (zero between regions: process_events).
  pacc_.resize((N >> kBlockShift) + 1);
  wacc_.resize((N >> kBlockShift) + 1);
  for (auto& c : wcand_)
    if (c.size() != N) c.resize(N);
  const Vec3 g = scene_.effects.gravity ? scene_.gravity : Vec3{};
  const double hdt = 0.5 * dt_, dt = dt_;
  const double lim = 0.25 * skin_ * skin_;  // (skin/2)^2
  const double t0 = t_, phi0 = phi_;
  const bool init = !forces_valid_;
  double t_end = t0, phi_end = phi0;
#pragma omp parallel num_threads(nthreads_)
  {
    const int tid = omp_get_thread_num();
    PhaseTimes& pt = phase_[tid];
    // The step's barriers (and the rebuild's): SpinBarrier, or OpenMP's with
    // OMP_WAIT_POLICY=passive.
    TeamBarrier barrier{bar_, nthreads_, passive_wait_, bar_.sense()};
    double clk = omp_get_wtime();
    // Adds the time since the last mark to a phase.
    auto mark = [&](double& phase) {
      const double now = omp_get_wtime();
      phase += now - clk;
      clk = now;
    };
    // This thread's particles; re-read after every rebuild (a new partition: pair_forces writes
    // the forces of the particles it owns by it straight into the arrays).
    int p0 = part_split_[tid], p1 = part_split_[tid + 1];
    double t = t0, phi = phi0;
    // Part D: the threads' force buffers, walls, gravity, rolling resistance, and
    // (kick) the second half kick of the thread's own particles, (next) with the next step's
    // part A fused (part_d_impl).
    auto arrays = [&] {
      return IntegArrays{frc_.data(), trq_.data(), vel_.data(), omg_.data(), pos_.data(),
                         xref_.data(), roll_.data(), mass_.data(), invm_.data(), invi_.data()};
    };
    auto part_d = [&](bool kick, bool next, double tt, double om, double ph) {
      if (nthreads_ > 1) {
        // The other threads' contributions to this thread's particles, in thread order.
        // First every line requested (the buffers: read; the particles the other threads
        // read: for write, see prefetch_for_write), so the transfers overlap.
        for (int q = 0; q < nthreads_; ++q) {
          if (q == tid) continue;
          const std::int32_t* fl = foreign_[q].data();
          for (int e = fsplit_[q][tid]; e < fsplit_[q][tid + 1]; ++e) {
            const int i = fl[e];
            __builtin_prefetch(&fbuf_[q][i]);
            if constexpr (F::tangential) __builtin_prefetch(&tbuf_[q][i]);
            if constexpr (F::rolling) __builtin_prefetch(&rbuf_[q][i]);
#if MILLSIM_HAVE_X86_KERNELS
            if (integ_kernel_ != IntegrationKernel::Portable && kHavePrefetchw)
              prefetch_for_write(&pos_[i], &vel_[i], &omg_[i]);
#endif
          }
        }
        for (int q = 0; q < nthreads_; ++q) {
          if (q == tid) continue;
          const std::int32_t* fl = foreign_[q].data();
          const Vec3* __restrict fq = fbuf_[q].data();
          const Vec3* __restrict tqb = tbuf_[q].data();
          const double* __restrict rq = rbuf_[q].data();
          for (int e = fsplit_[q][tid]; e < fsplit_[q][tid + 1]; ++e) {
            const int i = fl[e];
            frc_[i] += fq[i];  // (the writer zeroes its slots: pair_forces)
            if constexpr (F::tangential) trq_[i] += tqb[i];
            if constexpr (F::rolling) roll_[i] += rq[i];
          }
        }
        // The contributions to this thread's shared particles, in thread order (each log
        // in list order): the sums one thread makes (shared_).
        for (int q = 0; q < nthreads_; ++q) {
          for (const FLog& e : flog_[static_cast<std::size_t>(q) * nthreads_ + tid]) {
            frc_[e.j] += e.f;
            if constexpr (F::tangential) trq_[e.j] += e.t;
            if constexpr (F::rolling) roll_[e.j] += e.r;
          }
        }
        mark(pt.reduce);
      }
      if (nslots_ > 0) {
        EnergyAcc* const bacc = wacc_.data();  // per block of particles (wacc_)
        double exc = texc_[tid].v;  // local copy, written back (false sharing)
        if (scene_.mill.enabled && scene_.planes.empty()) {
          // Mill only: only the particles wall_candidates picks are visited.
          const auto& m = scene_.mill;
          const double R = m.radius, hl = 0.5 * m.length;
          const double Rl = scene_.effects.lifters ? R - m.lifters.height : R;
          const bool batched = !scene_.effects.lifters;  // shell and caps only: wall_forces_mill
          int* const cand = wcand_[tid].data();
          const int nc = wall_candidates(p0, p1, pos_.data(), rad_.data(), wmask_.data(), R, Rl, hl, cand);
          if (batched) wall_forces_mill<F>(cand, nc, tid, tt, om, bacc, exc);
          else
            for (int u = 0; u < nc; ++u) wall_forces<F>(cand[u], tid, tt, om, ph, bacc[cand[u] >> kBlockShift], exc);
        } else {
          for (int i = p0; i < p1; ++i) wall_forces<F>(i, tid, tt, om, ph, bacc[i >> kBlockShift], exc);
        }
        texc_[tid].v = exc;
        mark(pt.walls);
      }
      // Gravity, rolling resistance, (kick) the second half kick, (next) the next step's part A.
      // Per block of kBlock particles: its rolling dissipation (a vector reduction in the
      // kernels) into wacc_, the same sum whichever thread makes it.
      const int mode = kick ? (next ? 2 : 1) : 0;
      double (*const fn)(int, int, Vec3, double, double, IntegArrays, double*) =
          F::rolling ? (mode == 2 ? part_d_r2 : mode == 1 ? part_d_r1 : part_d_r0)
                     : (mode == 2 ? part_d_n2 : mode == 1 ? part_d_n1 : part_d_n0);
      double maxd = 0;
      // Mode 2 with a vector kernel (the same bits): blocks of its width, the tail with the loop.
      std::remove_const_t<decltype(fn)> blocks = nullptr;
      int width = 1;
#if MILLSIM_HAVE_X86_KERNELS
      if (mode == 2 && integ_kernel_ == IntegrationKernel::Avx512) {
        blocks = F::rolling ? avx512::part_d2<true> : avx512::part_d2<false>;
        width = 8;
      } else if (mode == 2 && integ_kernel_ == IntegrationKernel::Avx2) {
        blocks = F::rolling ? avx2::part_d2<true> : avx2::part_d2<false>;
        width = 4;
      }
#endif
      for (int b0 = p0; b0 < p1; b0 += kBlock) {
        const int e = std::min(b0 + kBlock, p1);
        double* const droll = &wacc_[b0 >> kBlockShift].d_rolling;
        if (blocks) {
          const int b1 = b0 + (e - b0) / width * width;
          maxd = std::max(maxd, blocks(b0, b1, g, hdt, dt, arrays(), droll));
          if (b1 < e) maxd = std::max(maxd, fn(b1, e, g, hdt, dt, arrays(), droll));  // (the part's tail)
        } else {
          maxd = std::max(maxd, fn(b0, e, g, hdt, dt, arrays(), droll));
        }
      }
      if (next) tdisp_[tid].v = maxd;
      mark(pt.integrate);
    };
    if (init) {
      for (int i = p0; i < p1; ++i) {
        frc_[i] = Vec3{};
        trq_[i] = Vec3{};
        roll_[i] = 0.0;
      }
    barrier();
      mark(pt.wait);
      pair_forces<F>(tid, t);
      mark(pt.pairs);
    barrier();
      mark(pt.wait);
      part_d(false, false, t, drum_speed(t), phi);
    barrier();
      mark(pt.wait);
    }
    // Part A of the first step; those of the later steps are fused into part D.
    if (n > 0) tdisp_[tid].v = kick_drift(p0, p1, hdt, dt, arrays());
    for (std::int64_t s = 0; s < n; ++s) {
      // Part A (first half kick, drift, force slots zeroed) is done: the clock.
      phi += drum_speed(t + hdt) * dt;
      t = t0 + static_cast<double>(s + 1) * dt;
      mark(pt.integrate);
    barrier();
      mark(pt.wait);
      double m = 0;
      for (int q = 0; q < nthreads_; ++q) m = std::max(m, tdisp_[q].v);
      if (m > lim) {
        if (tid == 0) t_rebuild_ = t;  // read by thread 0 only (rebuild_team, end_unmatched)
        rebuild_team(tid, barrier);
        p0 = part_split_[tid];
        p1 = part_split_[tid + 1];
        mark(pt.rebuild);
    barrier();
        mark(pt.wait);
      }
      pair_forces<F>(tid, t);
      mark(pt.pairs);
    barrier();
      mark(pt.wait);
      part_d(true, s + 1 < n, t, drum_speed(t), phi);
    }
#pragma omp single nowait
    {
      t_end = t;
      phi_end = phi;
    }
  }
  t_ = t_end;
  phi_ = phi_end;
  steps_ += n;
  forces_valid_ = true;
  const double c0 = omp_get_wtime();
  process_events();
  phase_[0].events += omp_get_wtime() - c0;
}

// Kernel table: one instantiation per normal law and effect combination, chosen once per
// step() call.
namespace {
template <std::size_t I, class Law>
using FlagsOf = Flags<(I & 1) != 0, (I & 2) != 0, (I & 4) != 0, (I & 8) != 0, Law>;
}

void Simulation::step(std::int64_t n) {
  // Events and energies are gathered per thread inside a parallel region and processed at
  // its end; cutting long calls into regions of at most kEventChunk steps, at absolute step
  // numbers (so that a resumed run cuts where the uninterrupted one did), bounds the event
  // buffers: memory does not grow with the number of steps.
  constexpr std::int64_t kEventChunk = 1000;
  while (n > 0) {
    const std::int64_t to_boundary = kEventChunk - steps_ % kEventChunk;
    const std::int64_t m = std::min(n, to_boundary);
    step_region(m);
    n -= m;
  }
}

void Simulation::step_region(std::int64_t n) {
  const auto& e = scene_.effects;
  const bool log = logs_contacts();
  const int idx = (e.tangential ? 1 : 0) | (e.rolling ? 2 : 0) | (log ? 4 : 0) |
                  (scene_.attraction == Attraction::Clip ? 8 : 0);
  with_law(scene_.normal_law, [&](auto law) {
    using L = decltype(law);
    switch (idx) {
#define MILLSIM_K(I) case I: run_steps<FlagsOf<I, L>>(n); break;
      MILLSIM_K(0) MILLSIM_K(1) MILLSIM_K(2) MILLSIM_K(3) MILLSIM_K(4) MILLSIM_K(5) MILLSIM_K(6)
      MILLSIM_K(7) MILLSIM_K(8) MILLSIM_K(9) MILLSIM_K(10) MILLSIM_K(11) MILLSIM_K(12)
      MILLSIM_K(13) MILLSIM_K(14) MILLSIM_K(15)
#undef MILLSIM_K
      default: break;
    }
  });
}

}  // namespace millsim::dem
