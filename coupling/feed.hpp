#pragma once
// The DEM scene of a k refresh (science.md §6): the base scene with its feed rebuilt from the
// current PSD (refresh.hpp: feed_from_psd, representative_sizes). Media, mill, materials,
// procedure and seed are kept; the feed species are replaced by one species per PBM class
// that gets particles, of diameter d_i (the class's representative size; a class that holds a
// feed species of the base scene keeps that species' diameter), of the material
// of the base scene's (first) feed species, coarse -> fine (so spectrum class order = PBM
// class order of the simulated classes); the total feed mass is the base scene's.
#include <vector>

#include "coupling/refresh.hpp"
#include "dem/scene.hpp"

namespace millsim::coupling {

// Total feed mass of a scene (kg): sum over feed species of count * rho * pi/6 d^3.
double feed_mass(const dem::Scene& s);

struct FeedScene {
  dem::Scene scene;
  FeedRebuild feed;                // counts per PBM class
  std::vector<double> diameter;    // diameter simulated for each PBM class, m
  std::vector<int> species_of;     // PBM class -> species index in scene (-1: not simulated)
};

// x: PBM sieve sizes (m, decreasing); m: current mass fractions; cutoff: classes whose
// representative size is below it are not simulated (m). Throws std::invalid_argument if the
// base scene has no feed species or nothing is left to simulate.
FeedScene scene_with_feed(const dem::Scene& base, const std::vector<double>& x,
                          const std::vector<double>& m, double cutoff);

}  // namespace millsim::coupling
