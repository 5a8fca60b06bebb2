#pragma once
// Part of the step path's translation unit (dem/step/step_loop.cpp): the step loop's fused
// part D + A in blocks of 8 particles with AVX-512 intrinsics, avx512::part_d2 (below: why,
// and how it keeps the portable loops' bits). Enters and leaves: the particle arrays of a
// thread's blocks (IntegArrays, integrate.hpp), the rolling dissipation, the largest squared
// displacement. Hot: every step, every particle, on a CPU with AVX-512. Compiled for any
// x86-64 CPU (its functions carry target("avx512f")); run_steps calls it only where the CPU
// has AVX-512 (Simulation::set_integration_kernel).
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

// Part D, mode 2 (the step loop's common case), for 8 particles a block with AVX-512
// intrinsics: the same operations on the same operands in the same order as part_d_impl
// (no fused multiply-add), so the trajectory has the same bits. Why: the Vec3 arrays are
// interleaved (x y z x y z ...), and the compiler's vectorisation of part_d_impl splits every
// Vec3 load and store of a lane group into x, y and z vectors with two permutes per
// component: about 90 permutes per 8 particles, the loop's bottleneck (perf annotate). Here
// the component-wise operations (gravity, the kicks of the velocity, the drift, the
// displacement) run on the interleaved registers as they are, with the per-particle factors
// (mass, dt/2m) spread to the x y z lanes by one permute per register; only the spin and
// torque (the rolling resistance needs |w| per particle) and the squared displacement are
// split. Blocks start where the thread's part starts (a multiple of 8 particles: whole cache
// lines) and the caller does the tail of fewer than 8 with part_d_impl. The rolling ledger's sum is taken per lane over the blocks
// (round-off of a diagnostic, as part_d_impl's reduction).
// GCC 12's intrinsics start some results from _mm512_undefined_pd (a self-initialised
// variable), which -Wuninitialized reports at every inlined use: silenced for this block only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
namespace avx512 {
// Index vectors of the split (de-interleave) and merge of a block: a0 a1 a2 hold particles
// 0-7 as x0 y0 z0 x1 y1 z1 ...; x = [a0 a1 a2][0 3 6 9 12 15 18 21], etc.
struct Split {
  __m512i i0x, i1x, i0y, i1y, i0z, i1z;  // two-source permutes: (a0, a1), then (t, a2)
  __m512i m0a, m0b, m1a, m1b, m2a, m2b;  // merge: (x, y), then (t, z)
  __m512i e0, e1, e2;                    // spread of a per-particle value to x y z lanes
};
__attribute__((target("avx512f"))) inline Split make_split() {
  Split s;
  s.i0x = _mm512_setr_epi64(0, 3, 6, 9, 12, 15, 0, 0);
  s.i1x = _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 10, 13);
  s.i0y = _mm512_setr_epi64(1, 4, 7, 10, 13, 0, 0, 0);
  s.i1y = _mm512_setr_epi64(0, 1, 2, 3, 4, 8, 11, 14);
  s.i0z = _mm512_setr_epi64(2, 5, 8, 11, 14, 0, 0, 0);
  s.i1z = _mm512_setr_epi64(0, 1, 2, 3, 4, 9, 12, 15);
  // a0 = x0 y0 z0 x1 y1 z1 x2 y2; a1 = z2 x3 y3 z3 x4 y4 z4 x5; a2 = y5 z5 x6 y6 z6 x7 y7 z7
  s.m0a = _mm512_setr_epi64(0, 8, 0, 1, 9, 0, 2, 10);  // x (0-7), y (8-15); z later
  s.m0b = _mm512_setr_epi64(0, 1, 8, 3, 4, 9, 6, 7);   // t (0-7), z (8-15)
  s.m1a = _mm512_setr_epi64(0, 3, 11, 0, 4, 12, 0, 5); // x, y
  s.m1b = _mm512_setr_epi64(10, 1, 2, 11, 4, 5, 12, 7);
  s.m2a = _mm512_setr_epi64(13, 0, 6, 14, 0, 7, 15, 0);
  s.m2b = _mm512_setr_epi64(0, 13, 2, 3, 14, 5, 6, 15);
  s.e0 = _mm512_setr_epi64(0, 0, 0, 1, 1, 1, 2, 2);
  s.e1 = _mm512_setr_epi64(2, 3, 3, 3, 4, 4, 4, 5);
  s.e2 = _mm512_setr_epi64(5, 5, 6, 6, 6, 7, 7, 7);
  return s;
}
// A block of 8 Vec3 is read and written as 24 consecutive doubles.
static_assert(sizeof(Vec3) == 3 * sizeof(double) && alignof(Vec3) == alignof(double));
struct V3 { __m512d a0, a1, a2; };  // one block of a Vec3 array, interleaved
struct S3 { __m512d x, y, z; };     // the same, split
__attribute__((target("avx512f"))) inline V3 load3(const Vec3* p) {
  const double* d = &p->x;
  return {_mm512_loadu_pd(d), _mm512_loadu_pd(d + 8), _mm512_loadu_pd(d + 16)};
}
__attribute__((target("avx512f"))) inline void store3(Vec3* p, const V3& v) {
  double* d = &p->x;
  _mm512_storeu_pd(d, v.a0);
  _mm512_storeu_pd(d + 8, v.a1);
  _mm512_storeu_pd(d + 16, v.a2);
}
__attribute__((target("avx512f"))) inline S3 split(const Split& s, const V3& v) {
  return {_mm512_permutex2var_pd(_mm512_permutex2var_pd(v.a0, s.i0x, v.a1), s.i1x, v.a2),
          _mm512_permutex2var_pd(_mm512_permutex2var_pd(v.a0, s.i0y, v.a1), s.i1y, v.a2),
          _mm512_permutex2var_pd(_mm512_permutex2var_pd(v.a0, s.i0z, v.a1), s.i1z, v.a2)};
}
__attribute__((target("avx512f"))) inline V3 merge(const Split& s, const S3& v) {
  return {_mm512_permutex2var_pd(_mm512_permutex2var_pd(v.x, s.m0a, v.y), s.m0b, v.z),
          _mm512_permutex2var_pd(_mm512_permutex2var_pd(v.x, s.m1a, v.y), s.m1b, v.z),
          _mm512_permutex2var_pd(_mm512_permutex2var_pd(v.x, s.m2a, v.y), s.m2b, v.z)};
}
__attribute__((target("avx512f"))) inline V3 spread(const Split& s, __m512d v) {
  return {_mm512_permutexvar_pd(s.e0, v), _mm512_permutexvar_pd(s.e1, v),
          _mm512_permutexvar_pd(s.e2, v)};
}
// a + f * b, component-wise (f spread), as Vec3's a += f * b without a fused multiply-add.
__attribute__((target("avx512f"))) inline V3 add_mul(const V3& a, const V3& f, const V3& b) {
  return {_mm512_add_pd(a.a0, _mm512_mul_pd(b.a0, f.a0)), _mm512_add_pd(a.a1, _mm512_mul_pd(b.a1, f.a1)),
          _mm512_add_pd(a.a2, _mm512_mul_pd(b.a2, f.a2))};
}

// Particles [b0, b1), b1 - b0 a multiple of 8, b0 a multiple of 8.
template <bool Rolling>
__attribute__((target("avx512f"))) double part_d2(int b0, int b1, Vec3 g, double hdt, double dt,
                                                  IntegArrays A, double* droll_out) {
  const Split s = make_split();
  const __m512d zero = _mm512_setzero_pd(), one = _mm512_set1_pd(1.0);
  const __m512d vh = _mm512_set1_pd(hdt), vdt = _mm512_set1_pd(dt);
  // g at the x y z lanes of the three registers
  const V3 G{_mm512_setr_pd(g.x, g.y, g.z, g.x, g.y, g.z, g.x, g.y),
             _mm512_setr_pd(g.z, g.x, g.y, g.z, g.x, g.y, g.z, g.x),
             _mm512_setr_pd(g.y, g.z, g.x, g.y, g.z, g.x, g.y, g.z)};
  const V3 dtv{vdt, vdt, vdt};
  __m512d maxd = zero, droll = zero;
  for (int b = b0; b < b1; b += 8) {
    // fr += ms g
    V3 F = load3(A.fr + b);
    const V3 M = spread(s, _mm512_loadu_pd(A.ms + b));
    F = {_mm512_add_pd(F.a0, _mm512_mul_pd(G.a0, M.a0)), _mm512_add_pd(F.a1, _mm512_mul_pd(G.a1, M.a1)),
         _mm512_add_pd(F.a2, _mm512_mul_pd(G.a2, M.a2))};
    const __m512d him = _mm512_mul_pd(vh, _mm512_loadu_pd(A.im + b));  // hdt * im
    const __m512d hii = _mm512_mul_pd(vh, _mm512_loadu_pd(A.ii + b));  // hdt * ii
    const V3 HIM = spread(s, him);
    // The spin and torque: split (rolling) or interleaved.
    if constexpr (Rolling) {
      S3 w = split(s, load3(A.om + b));
      S3 tq = split(s, load3(A.tr + b));
      const __m512d rl = _mm512_loadu_pd(A.rl + b);
      const __m512d wn = _mm512_sqrt_pd(_mm512_add_pd(
          _mm512_add_pd(_mm512_mul_pd(w.x, w.x), _mm512_mul_pd(w.y, w.y)), _mm512_mul_pd(w.z, w.z)));
      const __mmask8 on = _mm512_cmp_pd_mask(rl, zero, _CMP_GT_OQ) & _mm512_cmp_pd_mask(wn, zero, _CMP_GT_OQ);
      const __m512d iw = _mm512_div_pd(one, _mm512_mask_blend_pd(on, one, wn));
      const __m512d whx = _mm512_maskz_mul_pd(on, w.x, iw);
      const __m512d why = _mm512_maskz_mul_pd(on, w.y, iw);
      const __m512d whz = _mm512_maskz_mul_pd(on, w.z, iw);
      tq.x = _mm512_mask_sub_pd(tq.x, on, tq.x, _mm512_mul_pd(rl, whx));
      tq.y = _mm512_mask_sub_pd(tq.y, on, tq.y, _mm512_mul_pd(rl, why));
      tq.z = _mm512_mask_sub_pd(tq.z, on, tq.z, _mm512_mul_pd(rl, whz));
      // the second half kick of the spin, the rolling ledger at the full-step spin
      w.x = _mm512_add_pd(w.x, _mm512_mul_pd(hii, tq.x));
      w.y = _mm512_add_pd(w.y, _mm512_mul_pd(hii, tq.y));
      w.z = _mm512_add_pd(w.z, _mm512_mul_pd(hii, tq.z));
      const __m512d dotw = _mm512_add_pd(
          _mm512_add_pd(_mm512_mul_pd(whx, w.x), _mm512_mul_pd(why, w.y)), _mm512_mul_pd(whz, w.z));
      const __m512d e = _mm512_mul_pd(_mm512_mul_pd(rl, dotw), vdt);
      droll = _mm512_add_pd(droll, _mm512_maskz_mov_pd(_mm512_cmp_pd_mask(rl, zero, _CMP_GT_OQ), e));
      // the next step's first half kick of the spin
      w.x = _mm512_add_pd(w.x, _mm512_mul_pd(hii, tq.x));
      w.y = _mm512_add_pd(w.y, _mm512_mul_pd(hii, tq.y));
      w.z = _mm512_add_pd(w.z, _mm512_mul_pd(hii, tq.z));
      store3(A.om + b, merge(s, w));
    } else {
      V3 w = load3(A.om + b);
      const V3 tq = load3(A.tr + b);
      const V3 HII = spread(s, hii);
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
    const S3 d = split(s, V3{_mm512_sub_pd(x.a0, xr.a0), _mm512_sub_pd(x.a1, xr.a1),
                             _mm512_sub_pd(x.a2, xr.a2)});
    const __m512d d2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(d.x, d.x), _mm512_mul_pd(d.y, d.y)),
                                     _mm512_mul_pd(d.z, d.z));
    maxd = _mm512_max_pd(d2, maxd);  // std::max(maxd, d2): a NaN d2 is dropped, as there
    // the force slots zeroed for the next step's sums
    store3(A.fr + b, V3{zero, zero, zero});
    store3(A.tr + b, V3{zero, zero, zero});
    _mm512_storeu_pd(A.rl + b, zero);
  }
  *droll_out += _mm512_reduce_add_pd(droll);
  return _mm512_reduce_max_pd(maxd);
}
}  // namespace avx512
#pragma GCC diagnostic pop

}  // namespace
}  // namespace millsim::dem
#endif
