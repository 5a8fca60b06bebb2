// Particle insertion: seeded random sequential addition (RSA) of every species' count in the
// mill (insert_in_mill: largest first, clear of the lifters: fits) or of one species' count
// in a box (insert_in_box); each try is tested for overlap against a cell grid of the small
// particles and a list of the large ones, and a SceneError names the species' count key when
// they cannot be placed. Enters: the scene, a seed, the particles already there; leaves:
// particles added (add_particle, dem/simulation.cpp). Not hot: once before a run.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <sstream>
#include <utility>
#include <vector>

#include "dem/internal.hpp"
#include "dem/simulation.hpp"

namespace millsim::dem {

using detail::kPi;

namespace {

// Uniform double in [0, 1) from a 64-bit engine (same on every platform).
inline double uniform01(std::mt19937_64& g) { return static_cast<double>(g() >> 11) * 0x1.0p-53; }

}  // namespace

namespace {
struct InsertGrid {
  Vec3 lo;
  double h = 1;
  int nx = 1, ny = 1, nz = 1;
  std::vector<std::vector<int>> cells;
  void init(const Vec3& l, const Vec3& hi, double cell) {
    lo = l;
    h = cell;
    nx = std::max(1, static_cast<int>((hi.x - l.x) / h) + 1);
    ny = std::max(1, static_cast<int>((hi.y - l.y) / h) + 1);
    nz = std::max(1, static_cast<int>((hi.z - l.z) / h) + 1);
    cells.assign(static_cast<std::size_t>(nx) * ny * nz, {});
  }
  int cx(double v, double o, int n) const { return std::clamp(static_cast<int>((v - o) / h), 0, n - 1); }
};
}  // namespace

bool Simulation::fits(const Vec3& x, double r) const {
  if (!scene_.mill.enabled || !scene_.effects.lifters) return true;
  const auto& m = scene_.mill;
  const auto& L = m.lifters;
  for (int k = 0; k < L.count; ++k) {
    const double a = phi_ + 2.0 * kPi * k / L.count;
    const Vec3 er{std::cos(a), std::sin(a), 0}, et{-std::sin(a), std::cos(a), 0};
    const double u = dot(x, er), v = dot(x, et);
    const double cu = std::clamp(u, m.radius - L.height, m.radius);
    const double cv = std::clamp(v, -0.5 * L.width, 0.5 * L.width);
    if ((u - cu) * (u - cu) + (v - cv) * (v - cv) < r * r) return false;
  }
  return true;
}

namespace {
// Random sequential insertion of `todo` (species, count) into a region, checking overlaps
// with a cell grid (small particles) and a brute-force list (large ones).
template <class Sample, class Fits>
void rsa_insert(Simulation& sim, const Scene& sc, std::vector<std::pair<int, std::int64_t>> todo,
                const Vec3& lo, const Vec3& hi, std::uint64_t seed, Sample sample, Fits fits,
                double region_volume) {
  std::mt19937_64 g(seed);
  double rmin = std::numeric_limits<double>::infinity(), solid = 0;
  for (const auto& sp : sc.species) rmin = std::min(rmin, sp.radius);
  for (const auto& [s, c] : todo) {
    const double r = sc.species[s].radius;
    solid += static_cast<double>(c) * 4.0 / 3.0 * kPi * r * r * r;
  }
  for (std::size_t i = 0; i < sim.size(); ++i) {
    const double r = sim.radii()[i];
    solid += 4.0 / 3.0 * kPi * r * r * r;
  }
  std::stable_sort(todo.begin(), todo.end(), [&](const auto& a, const auto& b) {
    return sc.species[a.first].radius > sc.species[b.first].radius;
  });
  const double rsplit = 2.0 * rmin * (1 + 1e-9);
  double rsmall = 0;
  for (const auto& sp : sc.species)
    if (sp.radius <= rsplit) rsmall = std::max(rsmall, sp.radius);
  InsertGrid grid;
  grid.init(lo, hi, 2.0 * rsmall);
  std::vector<Vec3> big_x;
  std::vector<double> big_r;
  // Small particles are stored by position in a flat list, referenced from the grid.
  std::vector<Vec3> small_x;
  std::vector<double> small_r;
  auto add = [&](const Vec3& x, double r) {
    if (r > rsplit) { big_x.push_back(x); big_r.push_back(r); return; }
    const int cx = grid.cx(x.x, lo.x, grid.nx), cy = grid.cx(x.y, lo.y, grid.ny), cz = grid.cx(x.z, lo.z, grid.nz);
    grid.cells[(static_cast<std::size_t>(cz) * grid.ny + cy) * grid.nx + cx].push_back(static_cast<int>(small_x.size()));
    small_x.push_back(x);
    small_r.push_back(r);
  };
  for (std::size_t i = 0; i < sim.size(); ++i) add(sim.positions()[i], sim.radii()[i]);
  auto free_at = [&](const Vec3& x, double r) {
    for (std::size_t b = 0; b < big_x.size(); ++b) {
      const Vec3 d = x - big_x[b];
      const double s = r + big_r[b];
      if (dot(d, d) < s * s) return false;
    }
    const int reach = static_cast<int>(std::ceil((r + rsmall) / grid.h));
    const int cx = grid.cx(x.x, lo.x, grid.nx), cy = grid.cx(x.y, lo.y, grid.ny), cz = grid.cx(x.z, lo.z, grid.nz);
    for (int z = std::max(0, cz - reach); z <= std::min(grid.nz - 1, cz + reach); ++z)
      for (int y = std::max(0, cy - reach); y <= std::min(grid.ny - 1, cy + reach); ++y)
        for (int xx = std::max(0, cx - reach); xx <= std::min(grid.nx - 1, cx + reach); ++xx)
          for (int k : grid.cells[(static_cast<std::size_t>(z) * grid.ny + y) * grid.nx + xx]) {
            const Vec3 d = x - small_x[k];
            const double s = r + small_r[k];
            if (dot(d, d) < s * s) return false;
          }
    return true;
  };
  const int max_tries = 20000;
  if (solid > 0.55 * region_volume) {
    // Name the species that takes the most volume.
    int worst = todo.empty() ? 0 : todo[0].first;
    double wv = -1;
    for (const auto& [s, c] : todo) {
      const double r = sc.species[s].radius;
      const double v = static_cast<double>(c) * r * r * r;
      if (v > wv) { wv = v; worst = s; }
    }
    std::ostringstream key, os;
    key << "species[" << worst << "].count";
    os << "the particles cannot fit: their solid volume is " << solid / region_volume
       << " of the vessel volume (random insertion needs well below 0.55); reduce the counts";
    throw SceneError(key.str(), os.str());
  }
  for (const auto& [s, count] : todo) {
    const double r = sc.species[s].radius;
    std::ostringstream key;
    key << "species[" << s << "].count";
    for (std::int64_t c = 0; c < count; ++c) {
      bool placed = false;
      for (int tries = 0; tries < max_tries; ++tries) {
        const Vec3 x = sample(g, r);
        if (!fits(x, r) || !free_at(x, r)) continue;
        add(x, r);
        sim.add_particle(s, x);
        placed = true;
        break;
      }
      if (!placed) {
        std::ostringstream os;
        os << "cannot place particle " << c + 1 << " of " << count << " of species '"
           << sc.species[s].name << "' (radius " << r << " m) after " << max_tries
           << " random tries: the vessel is too full (solid fraction " << solid / region_volume
           << ")";
        throw SceneError(key.str(), os.str());
      }
    }
  }
}
}  // namespace

void Simulation::insert_in_mill(std::uint64_t seed) {
  if (!scene_.mill.enabled) throw SceneError("mill", "insert_in_mill: the scene has no mill");
  const auto& m = scene_.mill;
  std::vector<std::pair<int, std::int64_t>> todo;
  for (int s = 0; s < ns_; ++s)
    if (scene_.species[s].count > 0) todo.push_back({s, scene_.species[s].count});
  const Vec3 lo{-m.radius, -m.radius, -0.5 * m.length}, hi{m.radius, m.radius, 0.5 * m.length};
  auto sample = [&](std::mt19937_64& g, double r) {
    const double R = m.radius - r;
    for (;;) {
      const double x = (2 * uniform01(g) - 1) * R, y = (2 * uniform01(g) - 1) * R;
      const double z = (2 * uniform01(g) - 1) * (0.5 * m.length - r);
      if (x * x + y * y <= R * R) return Vec3{x, y, z};
    }
  };
  auto fit = [&](const Vec3& x, double r) { return fits(x, r); };
  rsa_insert(*this, scene_, todo, lo, hi, seed, sample, fit, kPi * m.radius * m.radius * m.length);
}

void Simulation::insert_in_box(int s, std::int64_t count, const Vec3& lo, const Vec3& hi,
                               std::uint64_t seed) {
  const double r = scene_.species.at(s).radius;
  if (hi.x - lo.x < 2 * r || hi.y - lo.y < 2 * r || hi.z - lo.z < 2 * r)
    throw SceneError("bed.box", "box smaller than a particle");
  auto sample = [&](std::mt19937_64& g, double rr) {
    return Vec3{lo.x + rr + uniform01(g) * (hi.x - lo.x - 2 * rr),
                lo.y + rr + uniform01(g) * (hi.y - lo.y - 2 * rr),
                lo.z + rr + uniform01(g) * (hi.z - lo.z - 2 * rr)};
  };
  auto fit = [](const Vec3&, double) { return true; };
  rsa_insert(*this, scene_, {{s, count}}, lo, hi, seed, sample, fit,
             (hi.x - lo.x) * (hi.y - lo.y) * (hi.z - lo.z));
}

}  // namespace millsim::dem
