#pragma once
// Part of the step path's translation unit (dem/step/step_loop.cpp): velocity Verlet over a
// thread's particles, the portable kernels. Part A (first half kick, drift, force slots
// zeroed, the largest displacement since the list was built: kick_drift) and part D
// (gravity, rolling resistance, second half kick, and the next step's part A fused:
// part_d_impl) as branch-free loops the compiler vectorises, each compiled for AVX-512, AVX2
// and generic x86-64 (MILLSIM_CLONES); and the write-intent prefetch of the particles another
// thread read (prefetch_for_write). The step loop takes the intrinsics kernels
// (integrate_avx512.hpp, integrate_avx2.hpp) for the blocks of its fused part D + A where
// the CPU has them, and these loops for the tails and the other modes. Enters and leaves: the
// particle arrays of [p0, p1) (IntegArrays), the rolling dissipation into the caller's block
// sum, the largest squared displacement. Hot: every step, every particle (the phase time
// "integrate").
#ifndef MILLSIM_DEM_STEP_TU
#error "a part of the step path's translation unit: included by dem/step/step_loop.cpp only"
#endif
#include <algorithm>
#include <cmath>

#include "dem/internal.hpp"
#include "dem/step/shared.hpp"
#include "dem/vec3.hpp"

#if MILLSIM_HAVE_X86_KERNELS
#include <cpuid.h>
#endif

namespace millsim::dem {
namespace {

// The particle arrays the integration loops touch (run_steps).
struct IntegArrays {
  Vec3 *fr, *tr, *ve, *om, *po;
  const Vec3* xr;
  double* rl;
  const double *ms, *im, *ii;
};

// Part A of a step for particle i (velocity Verlet: v += dt/2 F/m, w += dt/2 T/I, x += dt v),
// its force slots zeroed for the step's sums; returns its squared displacement since the list
// was built.
[[gnu::always_inline]] inline double part_a(int i, double hdt, double dt, Vec3* __restrict fr,
                                            Vec3* __restrict tr, Vec3* __restrict ve,
                                            Vec3* __restrict om, Vec3* __restrict po,
                                            const Vec3* __restrict xr, double* __restrict rl,
                                            const double* __restrict im, const double* __restrict ii) {
  ve[i] += (hdt * im[i]) * fr[i];
  om[i] += (hdt * ii[i]) * tr[i];
  po[i] += dt * ve[i];
  const Vec3 d = po[i] - xr[i];
  fr[i] = Vec3{};
  tr[i] = Vec3{};
  rl[i] = 0.0;
  return dot(d, d);
}

// Part A of a step (run_steps) for particles [p0, p1); returns the largest squared
// displacement since the list was built. A max is exact in any order, so for a finite state
// the vectorised reduction gives the scalar loop's value (a NaN may be dropped or kept
// depending on its lane; a non-finite state is stopped by the step chunk's guard,
// find_fault, either way).
MILLSIM_CLONES double kick_drift(int p0, int p1, double hdt, double dt, IntegArrays A) {
  double maxd = 0;
#pragma omp simd reduction(max : maxd)
  for (int i = p0; i < p1; ++i)
    maxd = std::max(maxd, part_a(i, hdt, dt, A.fr, A.tr, A.ve, A.om, A.po, A.xr, A.rl, A.im, A.ii));
  return maxd;
}

// Part D's integration (run_steps) of particles [p0, p1), after the forces are complete:
// gravity, the rolling resistance (Eq. 15, type A: a constant torque mu_r |F_n| R summed over
// the contacts, opposing the particle's own rotation; none without contacts or rotation) and,
// Mode >= 1, the second half kick, with the rolling dissipation at the full-step velocity
// (exact ledger, contact.hpp) summed into *droll; Mode 2 also does the next step's part A for
// the same particle (nothing lies between the two: one pass over the arrays instead of two)
// and returns the largest squared displacement. Branch-free (selects), vectorised; the
// trajectory has the bits of the scalar loops, the rolling ledger's sum is taken in the
// vector reduction's order (round-off of a diagnostic, not of the motion).
template <bool Rolling, int Mode>
[[gnu::always_inline]] inline double part_d_impl(int p0, int p1, Vec3 g, double hdt, double dt,
                                                 IntegArrays A, double* droll_out) {
  Vec3* __restrict fr = A.fr;
  Vec3* __restrict tr = A.tr;
  Vec3* __restrict ve = A.ve;
  Vec3* __restrict om = A.om;
  Vec3* __restrict po = A.po;
  const Vec3* __restrict xr = A.xr;
  double* __restrict rl_ = A.rl;
  const double* __restrict ms = A.ms;
  const double* __restrict im = A.im;
  const double* __restrict ii = A.ii;
  double maxd = 0, droll = 0;
#pragma omp simd reduction(max : maxd) reduction(+ : droll)
  for (int i = p0; i < p1; ++i) {
    fr[i] += ms[i] * g;
    // Components as scalars (a Vec3 local in a simd loop is not vectorised); the same
    // operations as Vec3's (vec3.hpp): wh = w (1/|w|), T -= rl wh.
    double whx = 0, why = 0, whz = 0, rl = 0;
    if constexpr (Rolling) {
      rl = rl_[i];
      const double wx = om[i].x, wy = om[i].y, wz = om[i].z;
      const double wn = std::sqrt(wx * wx + wy * wy + wz * wz);  // norm
      const bool on = (rl > 0) & (wn > 0);
      const double iw = 1.0 / (on ? wn : 1.0);
      whx = on ? wx * iw : 0.0;
      why = on ? wy * iw : 0.0;
      whz = on ? wz * iw : 0.0;
      const double tx = tr[i].x, ty = tr[i].y, tz = tr[i].z;
      tr[i].x = on ? tx - rl * whx : tx;
      tr[i].y = on ? ty - rl * why : ty;
      tr[i].z = on ? tz - rl * whz : tz;
    }
    if constexpr (Mode >= 1) {
      ve[i] += (hdt * im[i]) * fr[i];
      om[i] += (hdt * ii[i]) * tr[i];
      if constexpr (Rolling) {
        // rl dot(wh, w) dt
        const double e = rl * (whx * om[i].x + why * om[i].y + whz * om[i].z) * dt;
        droll += rl > 0 ? e : 0.0;
      }
    }
    if constexpr (Mode == 2)
      maxd = std::max(maxd, part_a(i, hdt, dt, fr, tr, ve, om, po, xr, rl_, im, ii));
  }
  *droll_out += droll;
  return maxd;
}
// One function per (rolling, mode), each cloned (run_steps picks one per call of part D).
#define MILLSIM_PART_D(name, rolling, mode)                                                     \
  MILLSIM_CLONES double name(int p0, int p1, Vec3 g, double hdt, double dt, IntegArrays A,     \
                             double* dr) {                                                     \
    return part_d_impl<rolling, mode>(p0, p1, g, hdt, dt, A, dr);                              \
  }
MILLSIM_PART_D(part_d_r0, true, 0)
MILLSIM_PART_D(part_d_r1, true, 1)
MILLSIM_PART_D(part_d_r2, true, 2)
MILLSIM_PART_D(part_d_n0, false, 0)
MILLSIM_PART_D(part_d_n1, false, 1)
MILLSIM_PART_D(part_d_n2, false, 2)
#undef MILLSIM_PART_D

#if MILLSIM_HAVE_X86_KERNELS
// Write-intent prefetch of the lines of a particle's position, velocity and angular velocity
// (PREFETCHW, where CPUID says the CPU has it: kHavePrefetchw). Used at the start of part D
// for the particles another thread's pair loop has just read: their lines are shared with
// that core, and the integration's stores to them wait for the other core's copy to be
// invalidated (on this project's VM a write after a remote read cost 2.9-12 ns a line against
// 0.7 ns, by the vCPUs' placement); requested here, the invalidations overlap with the walls
// and the reduction instead of stalling the stores.
// (An asm statement: the intrinsic, inlined into the generic caller, was dropped.)
bool have_prefetchw() {
  unsigned a = 0, b = 0, c = 0, d = 0;
  return __get_cpuid(0x80000001u, &a, &b, &c, &d) != 0 && (c & (1u << 8)) != 0;  // ECX bit 8: PRFCHW
}
const bool kHavePrefetchw = have_prefetchw();
inline void prefetch_for_write(const void* a, const void* b, const void* c) {
  asm volatile("prefetchw %0" ::"m"(*static_cast<const char*>(a)));
  asm volatile("prefetchw %0" ::"m"(*static_cast<const char*>(b)));
  asm volatile("prefetchw %0" ::"m"(*static_cast<const char*>(c)));
}
#endif

}  // namespace
}  // namespace millsim::dem
