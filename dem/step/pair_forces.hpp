#pragma once
// Part of the step path's translation unit (dem/step/step_loop.cpp): the pair loop,
// Simulation::pair_forces<F> — the particle-pair forces of a thread's rows of the list, in
// batches taken across rows (candidates, gather, the batched contact step of pair_batch.hpp,
// results applied in list order). Instantiated for every kernel by run_steps<F>. Enters: the
// thread's rows, positions, velocities, spins, radii, its history pool; leaves: forces,
// torques and rolling torques (on its own particles straight into the arrays, on other
// threads' into its buffers or, for shared particles, its logs), the history, the energy
// blocks (pacc_), the events of the contacts that end. Hot: the largest phase of a step (the
// phase time "pairs").
#ifndef MILLSIM_DEM_STEP_TU
#error "a part of the step path's translation unit: included by dem/step/step_loop.cpp only"
#endif
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "dem/simulation.hpp"
#include "dem/step/pair_batch.hpp"
#include "dem/step/shared.hpp"

namespace millsim::dem {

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
    double wri = 0;  // Log and rolling kernels: R_i |w_i| of the row's particle (log_rolling)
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
      if constexpr (F::law::extra) { S.c3[m] = p.c3; S.c4[m] = p.c4; }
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
        if constexpr (F::channels && F::rolling) ra.wri = lrad[i] * std::sqrt(dot(lw[i], lw[i]));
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
              tev_[tid].push_back(make_event(l, t, id_[i], id_[j], lsp[i], lsp[j], p.log_type));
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
        // log_rolling (contact_records.hpp), with the row's R_i |w_i| computed once a row
        if constexpr (F::channels) ll[q].ed_r += mr * (ra.wri + rj * std::sqrt(dot(lw[j], lw[j]))) * dt;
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

}  // namespace millsim::dem
