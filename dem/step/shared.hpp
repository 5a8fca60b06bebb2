#pragma once
// Part of the step path's translation unit (dem/step/step_loop.cpp): what its other parts
// share. The event keys (the order in which process_events merges the threads' events), the
// attribute that compiles a function for AVX-512, AVX2 and generic x86-64 (MILLSIM_CLONES) and
// the barrier of a team (TeamBarrier: the step region's, and the rebuild's own team), inlined
// into every barrier of the step loop and of the rebuild.
#ifndef MILLSIM_DEM_STEP_TU
#error "a part of the step path's translation unit: included by dem/step/step_loop.cpp only"
#endif
#include <cstddef>
#include <cstdint>

#include "dem/barrier.hpp"

// Compiled for AVX-512, AVX2 and generic x86-64, chosen at run time (target_clones; with
// -ffp-contract=off every clone computes the generic code's bits): the contact step
// (dem/step/pair_batch.hpp), the wall candidates (walls.hpp), the portable integration
// kernels (integrate.hpp).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define MILLSIM_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define MILLSIM_CLONES
#endif

namespace millsim::dem {

namespace {
// Event keys (Simulation::tkey_): the phase of the step in the top two bits, then the place.
constexpr std::uint64_t kKeyRebuild = 0, kKeyPair = 1ull << 62, kKeyWall = 2ull << 62;
inline std::uint64_t wall_key(std::size_t i, int slot) {
  return kKeyWall | (static_cast<std::uint64_t>(i) << 8) | static_cast<std::uint64_t>(slot);
}
}  // namespace

namespace {
// One thread's barrier of a team (the step region's, or the rebuild's own): SpinBarrier, or
// OpenMP's with OMP_WAIT_POLICY=passive (the same choice for every thread); one thread: none.
// One object per thread (it holds the thread's sense).
struct TeamBarrier {
  SpinBarrier& bar;
  int team;
  bool passive;
  int sense;
  void operator()() {
    if (team < 2) return;
    if (passive) {
#pragma omp barrier
    } else {
      bar.wait(team, sense);
    }
  }
};
}  // namespace

}  // namespace millsim::dem
