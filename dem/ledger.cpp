// The energy ledger's view of the present state: the mechanical energy the particles hold
// now (kinetic, gravitational potential, elastic energy stored in the touching contacts) and
// the number of touching contacts (all of them, or one particle's). Enters: the particle
// arrays, the history pools and the wall records; leaves: values (const members). The totals
// since construction (energy_: wall work and dissipation) are summed by process_events
// (dem/events.cpp). Not hot: called between step chunks, O(particles + contacts).
#include <bit>
#include <cstddef>

#include "dem/simulation.hpp"

namespace millsim::dem {

std::size_t Simulation::touching_contacts() const {
  std::size_t n = 0;
  for (const auto q : hidx_) n += q >= 0 ? 1 : 0;
  for (const auto m : wmask_) n += static_cast<std::size_t>(std::popcount(m));
  return n;
}

std::size_t Simulation::touching_of(int id) const {
  std::size_t n = 0;
  for_each_touching([&](std::size_t i, int k, const ContactHist&, const LogHist*) {
    if (id_[i] == id || id_[nbr_[k]] == id) ++n;
  });
  for (std::size_t i = 0; i < pos_.size(); ++i)
    if (id_[i] == id)
      n += static_cast<std::size_t>(std::popcount(wmask_[i]));
  return n;
}

MechanicalEnergy Simulation::mechanical_energy() const {
  MechanicalEnergy e;
  const Vec3 g = scene_.effects.gravity ? scene_.gravity : Vec3{};
  for (std::size_t i = 0; i < pos_.size(); ++i) {
    e.kinetic += 0.5 * mass_[i] * dot(vel_[i], vel_[i]) + 0.5 * inertia_[i] * dot(omg_[i], omg_[i]);
    e.potential -= mass_[i] * dot(g, pos_[i]);
  }
  for_each_touching([&](std::size_t, int, const ContactHist& h, const LogHist*) {
    e.elastic += h.un + h.ut_prev;
  });
  for_each_wall_slot(wmask_.data(), wmask_.size(), static_cast<std::size_t>(nslots_),
                     [&](std::size_t k) { e.elastic += whist_[k].un + whist_[k].ut_prev; });
  return e;
}

}  // namespace millsim::dem
