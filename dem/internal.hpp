#pragma once
// Internal to the DEM engine (its .cpp files; not for the apps): the little that its
// translation units share: π. Nothing here runs.
#include <numbers>

namespace millsim::dem::detail {

inline constexpr double kPi = std::numbers::pi;

}  // namespace millsim::dem::detail
