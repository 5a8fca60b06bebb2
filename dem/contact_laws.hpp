#pragma once
// The list of normal contact laws (contact_law.hpp says what a law is). Adding a law: write
// its file (law_<name>.hpp) and add its type to Laws below; the case key dem.contact.normal,
// the kernel table (Simulation::step_region), the pair constants and the impact engine then
// know it. Its index in the list is what a Scene stores (Scene::normal_law).
#include <array>
#include <string>

#include "dem/law_hysteretic.hpp"
#include "dem/law_linear.hpp"
#include "dem/law_thornton_ning.hpp"
#include "dem/law_viscous.hpp"
#include "dem/law_walton_braun.hpp"

namespace millsim::dem {

template <class... L>
struct LawList {
  static constexpr int size = sizeof...(L);
  static constexpr std::array<const char*, sizeof...(L)> names{L::name...};
};

using Laws = LawList<ViscousHertz, HysteresisHertz, LinearDashpot, ThorntonNing, WaltonBraun>;

// Calls f(L{}) with the law at `index` of the list (one comparison per law: called once per
// step region or per pair type, never per contact). Returns false for an index out of range.
template <class... L, class Fn>
bool with_law(LawList<L...>, int index, Fn&& f) {
  int i = 0;
  return ((i++ == index ? (f(L{}), true) : false) || ...);
}
template <class Fn>
bool with_law(int index, Fn&& f) { return with_law(Laws{}, index, static_cast<Fn&&>(f)); }

// Index of the law named `name` in Laws, -1 if none.
inline int law_index(const std::string& name) {
  for (int i = 0; i < Laws::size; ++i)
    if (name == Laws::names[static_cast<std::size_t>(i)]) return i;
  return -1;
}

}  // namespace millsim::dem
