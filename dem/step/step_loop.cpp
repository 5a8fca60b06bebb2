// The step path, one translation unit. step(n) cuts n into regions of at most 1000 steps;
// step_region picks the kernel of a region (the normal law and the effects: tangential,
// rolling, logging, clipped attraction, the friction log: 20 per law) and runs run_steps<F>: one parallel
// region, two barriers a step — part A; the rebuild of the list when a particle has moved half
// the skin; the pair loop; part D (the other threads' force buffers, the walls, the
// integration kernels).
// Everything the step loop calls or inlines is compiled in this one translation unit, as when
// dem/ was one file, and so to the machine code of then (docs/ARCHITECTURE.md, "dem", gives
// the few differences): with the contact step, the wall candidates, the integration kernels
// or the rebuild in translation units of their own, the compiler allocated registers and
// inlined differently in the pair loop and the step loop (the arithmetic the same).
// This file is the step loop itself (run_steps, the drum's clock, the kernel table); its
// parts, in dem/step/, are included here and nowhere else (each one says so and refuses to be
// included elsewhere): shared.hpp (event keys, clones, the team's barrier), pair_batch.hpp
// (the batched contact step), integrate.hpp, integrate_avx512.hpp, integrate_avx2.hpp
// (velocity Verlet), neighbour_list.hpp (the rebuild), pair_forces.hpp (the pair loop),
// walls.hpp (the walls). Enters: the state at the call; leaves: the state n steps on, each
// region's events and energy blocks (processed at its end: process_events, dem/events.cpp),
// the phase times. Hot: all of it.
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
#include "dem/step/pair_batch.hpp"
#include "dem/step/integrate.hpp"
#include "dem/step/integrate_avx512.hpp"
#include "dem/step/integrate_avx2.hpp"
#include "dem/step/neighbour_list.hpp"
#include "dem/step/pair_forces.hpp"
#include "dem/step/walls.hpp"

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
using FlagsOf = Flags<(I & 1) != 0, (I & 2) != 0, (I & 4) != 0, (I & 8) != 0, Law, (I & 16) != 0>;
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
                  (scene_.attraction == Attraction::Clip ? 8 : 0) |
                  (e.friction_log && e.tangential && log ? 16 : 0);
  with_law(scene_.normal_law, [&](auto law) {
    using L = decltype(law);
    switch (idx) {
#define MILLSIM_K(I) case I: run_steps<FlagsOf<I, L>>(n); break;
      MILLSIM_K(0) MILLSIM_K(1) MILLSIM_K(2) MILLSIM_K(3) MILLSIM_K(4) MILLSIM_K(5) MILLSIM_K(6)
      MILLSIM_K(7) MILLSIM_K(8) MILLSIM_K(9) MILLSIM_K(10) MILLSIM_K(11) MILLSIM_K(12)
      MILLSIM_K(13) MILLSIM_K(14) MILLSIM_K(15)
      MILLSIM_K(21) MILLSIM_K(23) MILLSIM_K(29) MILLSIM_K(31)  // friction_log: with log and tangential
#undef MILLSIM_K
      default: break;
    }
  });
}

}  // namespace millsim::dem
