// Rebuilding the DEM feed from a PSD (see feed.hpp).
#include "coupling/feed.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace millsim::coupling {

namespace {
double sphere_mass(double rho, double d) { return rho * std::numbers::pi / 6.0 * d * d * d; }
}  // namespace

double feed_mass(const dem::Scene& s) {
  double m = 0;
  for (const auto& sp : s.species)
    if (sp.role == dem::Role::Feed)
      m += static_cast<double>(sp.count) * sphere_mass(s.materials.at(sp.material).density, 2 * sp.radius);
  return m;
}

FeedScene scene_with_feed(const dem::Scene& base, const std::vector<double>& x,
                          const std::vector<double>& m, double cutoff) {
  int feed_material = -1;
  for (const auto& sp : base.species)
    if (sp.role == dem::Role::Feed) { feed_material = sp.material; break; }
  if (feed_material < 0) throw std::invalid_argument("scene_with_feed: the base scene has no feed species");
  const double rho = base.materials.at(feed_material).density;
  FeedScene fs;
  fs.diameter = representative_sizes(x);
  // A PBM class that holds a feed species of the base scene keeps that species' diameter, so
  // that a refresh changes the PSD and not the particle size the DEM simulates for it.
  std::vector<bool> kept(x.size(), false);
  for (const auto& sp : base.species) {
    if (sp.role != dem::Role::Feed) continue;
    const int i = pbm_class_of(x, 2 * sp.radius);
    if (i >= 0 && !kept[i]) { fs.diameter[i] = 2 * sp.radius; kept[i] = true; }
  }
  std::vector<double> pm;
  for (double d : fs.diameter) pm.push_back(sphere_mass(rho, d));
  fs.feed = feed_from_psd(m, fs.diameter, pm, feed_mass(base), cutoff);
  fs.scene = base;
  fs.scene.species.clear();
  for (const auto& sp : base.species)
    if (sp.role != dem::Role::Feed) fs.scene.species.push_back(sp);
  fs.species_of.assign(x.size(), -1);
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (fs.feed.count[i] <= 0) continue;
    dem::Species sp;
    sp.name = "feed_class_" + std::to_string(i + 1);
    sp.material = feed_material;
    sp.role = dem::Role::Feed;
    sp.radius = 0.5 * fs.diameter[i];
    sp.count = fs.feed.count[i];
    fs.species_of[i] = static_cast<int>(fs.scene.species.size());
    fs.scene.species.push_back(sp);
  }
  return fs;
}

}  // namespace millsim::coupling
