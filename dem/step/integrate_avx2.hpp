#pragma once
// Part of the step path's translation unit (dem/step/step_loop.cpp): the step loop's fused
// part D + A in blocks of 4 particles with AVX2 intrinsics, avx2::part_d2 (below: why, and
// how it keeps the portable loops' bits). Enters and leaves: the particle arrays of a
// thread's blocks (IntegArrays, integrate.hpp), the rolling dissipation, the largest squared
// displacement. Hot: every step, every particle, on a CPU with AVX2 but not AVX-512.
// Compiled for any x86-64 CPU (its functions carry target("avx2")); run_steps calls it only
// where the CPU has AVX2 (Simulation::set_integration_kernel).
#ifndef MILLSIM_DEM_STEP_TU
#error "a part of the step path's translation unit: included by dem/step/step_loop.cpp only"
#endif
#include <algorithm>

#include "dem/internal.hpp"
#include "dem/step/integrate.hpp"

#if MILLSIM_HAVE_X86_KERNELS
#include <immintrin.h>

namespace millsim::dem {
namespace {

// (As for the AVX-512 kernel, integrate_avx512.hpp: GCC 12's intrinsics start some results
// from an undefined value, which -Wuninitialized reports at every inlined use: silenced here.)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

// Part D, mode 2, for 4 particles a block with AVX2 intrinsics: avx512::part_d2 for CPUs with
// AVX2 but not AVX-512 (AMD Zen 1-3, Intel Haswell to Alder Lake). The same operations on
// the same operands in the same order as part_d_impl (no fused multiply-add), so the same
// bits. The compiler's AVX2 clone of part_d_impl split every Vec3 load and store of 4
// particles with permutes, about 120 shuffles a block (perf annotate on a Zen 3 VM: part_d_r2
// 31 % of a 1-thread 30-3 step); here the component-wise operations stay on the interleaved
// registers, the per-particle factors are spread to the x y z lanes by one vpermpd a
// register, and only the spin and torque (rolling) and the displacement are split (6
// shuffles a Vec3, 6 to merge). Blocks start where the thread's part starts; the caller does
// the tail of fewer than 4 with part_d_impl.
namespace avx2 {
// A block of 4 Vec3, interleaved: a0 = x0 y0 z0 x1, a1 = y1 z1 x2 y2, a2 = z2 x3 y3 z3.
struct V3 { __m256d a0, a1, a2; };
struct S3 { __m256d x, y, z; };  // the same, split
__attribute__((target("avx2"))) inline V3 load3(const Vec3* p) {
  const double* d = &p->x;
  return {_mm256_loadu_pd(d), _mm256_loadu_pd(d + 4), _mm256_loadu_pd(d + 8)};
}
__attribute__((target("avx2"))) inline void store3(Vec3* p, const V3& v) {
  double* d = &p->x;
  _mm256_storeu_pd(d, v.a0);
  _mm256_storeu_pd(d + 4, v.a1);
  _mm256_storeu_pd(d + 8, v.a2);
}
// De-interleave: by 128-bit halves m0 = [x0 y0 | x2 y2], m1 = [z0 x1 | z2 x3],
// m2 = [y1 z1 | y3 z3], then one shufpd per component.
__attribute__((target("avx2"))) inline S3 split(const V3& v) {
  const __m256d m0 = _mm256_blend_pd(v.a0, v.a1, 0b1100);
  const __m256d m1 = _mm256_permute2f128_pd(v.a0, v.a2, 0x21);
  const __m256d m2 = _mm256_blend_pd(v.a1, v.a2, 0b1100);
  return {_mm256_shuffle_pd(m0, m1, 0b1010), _mm256_shuffle_pd(m0, m2, 0b0101),
          _mm256_shuffle_pd(m1, m2, 0b1010)};
}
// Its inverse.
__attribute__((target("avx2"))) inline V3 merge(const S3& v) {
  const __m256d m0 = _mm256_shuffle_pd(v.x, v.y, 0b0000);  // x0 y0 x2 y2
  const __m256d m1 = _mm256_shuffle_pd(v.z, v.x, 0b1010);  // z0 x1 z2 x3
  const __m256d m2 = _mm256_shuffle_pd(v.y, v.z, 0b1111);  // y1 z1 y3 z3
  return {_mm256_permute2f128_pd(m0, m1, 0x20), _mm256_blend_pd(m2, m0, 0b1100),
          _mm256_permute2f128_pd(m1, m2, 0x31)};
}
// A per-particle value v0..v3 at the x y z lanes of its particle.
__attribute__((target("avx2"))) inline V3 spread(__m256d v) {
  return {_mm256_permute4x64_pd(v, 0x40), _mm256_permute4x64_pd(v, 0xA5),
          _mm256_permute4x64_pd(v, 0xFE)};
}
// a + f * b, component-wise (f spread), as Vec3's a += f * b without a fused multiply-add.
__attribute__((target("avx2"))) inline V3 add_mul(const V3& a, const V3& f, const V3& b) {
  return {_mm256_add_pd(a.a0, _mm256_mul_pd(b.a0, f.a0)), _mm256_add_pd(a.a1, _mm256_mul_pd(b.a1, f.a1)),
          _mm256_add_pd(a.a2, _mm256_mul_pd(b.a2, f.a2))};
}

// Particles [b0, b1), b1 - b0 a multiple of 4.
template <bool Rolling>
__attribute__((target("avx2"))) double part_d2(int b0, int b1, Vec3 g, double hdt, double dt,
                                               IntegArrays A, double* droll_out) {
  const __m256d zero = _mm256_setzero_pd(), one = _mm256_set1_pd(1.0);
  const __m256d vh = _mm256_set1_pd(hdt), vdt = _mm256_set1_pd(dt);
  // g at the x y z lanes of the three registers
  const V3 G{_mm256_setr_pd(g.x, g.y, g.z, g.x), _mm256_setr_pd(g.y, g.z, g.x, g.y),
             _mm256_setr_pd(g.z, g.x, g.y, g.z)};
  const V3 dtv{vdt, vdt, vdt};
  __m256d maxd = zero, droll = zero;
  for (int b = b0; b < b1; b += 4) {
    // fr += ms g
    V3 F = load3(A.fr + b);
    const V3 M = spread(_mm256_loadu_pd(A.ms + b));
    F = add_mul(F, M, G);
    const __m256d him = _mm256_mul_pd(vh, _mm256_loadu_pd(A.im + b));  // hdt * im
    const __m256d hii = _mm256_mul_pd(vh, _mm256_loadu_pd(A.ii + b));  // hdt * ii
    const V3 HIM = spread(him);
    // A block without rolling torque (no particle with contacts: rl = 0 in every lane) takes
    // the path without rolling: there every lane is off, the torque is kept and the ledger
    // adds +0, so the same bits, without the square root and the division of |w| (their
    // latency was 0.15 s of a 0.25 s integration of 30-3, 10,000 steps, 1 thread; perf
    // annotate: the stall on the division's result). Where the bed is dilute (30-3 at its
    // steady state: 0.12 contacts a particle) most blocks are such; the particles are sorted
    // by cell, so the blocks with contacts come in runs and the branch is mostly predicted.
    bool torque_block = false;
    if constexpr (Rolling)
      torque_block = _mm256_movemask_pd(_mm256_cmp_pd(_mm256_loadu_pd(A.rl + b), zero, _CMP_GT_OQ)) != 0;
    if (torque_block) {
      S3 w = split(load3(A.om + b));
      S3 tq = split(load3(A.tr + b));
      const __m256d rl = _mm256_loadu_pd(A.rl + b);
      const __m256d wn = _mm256_sqrt_pd(_mm256_add_pd(
          _mm256_add_pd(_mm256_mul_pd(w.x, w.x), _mm256_mul_pd(w.y, w.y)), _mm256_mul_pd(w.z, w.z)));
      const __m256d rlpos = _mm256_cmp_pd(rl, zero, _CMP_GT_OQ);
      const __m256d on = _mm256_and_pd(rlpos, _mm256_cmp_pd(wn, zero, _CMP_GT_OQ));
      const __m256d iw = _mm256_div_pd(one, _mm256_blendv_pd(one, wn, on));
      // on ? w iw : +0 (the and keeps the product's bits or clears them to +0)
      const __m256d whx = _mm256_and_pd(on, _mm256_mul_pd(w.x, iw));
      const __m256d why = _mm256_and_pd(on, _mm256_mul_pd(w.y, iw));
      const __m256d whz = _mm256_and_pd(on, _mm256_mul_pd(w.z, iw));
      tq.x = _mm256_blendv_pd(tq.x, _mm256_sub_pd(tq.x, _mm256_mul_pd(rl, whx)), on);
      tq.y = _mm256_blendv_pd(tq.y, _mm256_sub_pd(tq.y, _mm256_mul_pd(rl, why)), on);
      tq.z = _mm256_blendv_pd(tq.z, _mm256_sub_pd(tq.z, _mm256_mul_pd(rl, whz)), on);
      // the second half kick of the spin, the rolling ledger at the full-step spin
      w.x = _mm256_add_pd(w.x, _mm256_mul_pd(hii, tq.x));
      w.y = _mm256_add_pd(w.y, _mm256_mul_pd(hii, tq.y));
      w.z = _mm256_add_pd(w.z, _mm256_mul_pd(hii, tq.z));
      const __m256d dotw = _mm256_add_pd(
          _mm256_add_pd(_mm256_mul_pd(whx, w.x), _mm256_mul_pd(why, w.y)), _mm256_mul_pd(whz, w.z));
      const __m256d e = _mm256_mul_pd(_mm256_mul_pd(rl, dotw), vdt);
      droll = _mm256_add_pd(droll, _mm256_and_pd(rlpos, e));
      // the next step's first half kick of the spin
      w.x = _mm256_add_pd(w.x, _mm256_mul_pd(hii, tq.x));
      w.y = _mm256_add_pd(w.y, _mm256_mul_pd(hii, tq.y));
      w.z = _mm256_add_pd(w.z, _mm256_mul_pd(hii, tq.z));
      store3(A.om + b, merge(w));
    } else {
      V3 w = load3(A.om + b);
      const V3 tq = load3(A.tr + b);
      const V3 HII = spread(hii);
      w = add_mul(w, HII, tq);
      w = add_mul(w, HII, tq);
      store3(A.om + b, w);
    }
    // the velocity's second and (next step) first half kicks, the drift
    V3 v = load3(A.ve + b);
    v = add_mul(v, HIM, F);
    v = add_mul(v, HIM, F);
    store3(A.ve + b, v);
    V3 x = load3(A.po + b);
    x = add_mul(x, dtv, v);
    store3(A.po + b, x);
    // the squared displacement since the list was built
    const V3 xr = load3(A.xr + b);
    const S3 d = split(V3{_mm256_sub_pd(x.a0, xr.a0), _mm256_sub_pd(x.a1, xr.a1), _mm256_sub_pd(x.a2, xr.a2)});
    const __m256d d2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(d.x, d.x), _mm256_mul_pd(d.y, d.y)),
                                     _mm256_mul_pd(d.z, d.z));
    maxd = _mm256_max_pd(d2, maxd);  // std::max(maxd, d2): a NaN d2 is dropped, as there
    // the force slots zeroed for the next step's sums
    store3(A.fr + b, V3{zero, zero, zero});
    store3(A.tr + b, V3{zero, zero, zero});
    _mm256_storeu_pd(A.rl + b, zero);
  }
  alignas(32) double r[4], m[4];
  _mm256_store_pd(r, droll);
  _mm256_store_pd(m, maxd);
  *droll_out += (r[0] + r[1]) + (r[2] + r[3]);
  return std::max(std::max(m[0], m[1]), std::max(m[2], m[3]));
}
}  // namespace avx2
#pragma GCC diagnostic pop

}  // namespace
}  // namespace millsim::dem
#endif
