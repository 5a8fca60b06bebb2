#pragma once
// Internal to the DEM engine (its .cpp files; not for the apps): the little that its
// translation units share: π and the switch of the x86 kernels (the integration
// kernels and their choice: dem/step/, dem/simulation.cpp). Nothing here runs.
#include <numbers>

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define MILLSIM_HAVE_X86_KERNELS 1
#else
#define MILLSIM_HAVE_X86_KERNELS 0
#endif

namespace millsim::dem::detail {

inline constexpr double kPi = std::numbers::pi;

}  // namespace millsim::dem::detail
