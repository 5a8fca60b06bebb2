#include "apps/dem_case.hpp"

#include "dem/contact_laws.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

namespace millsim::app {

namespace {
using io::Range;

std::string at(const std::string& arr, std::size_t i, const std::string& field) {
  std::ostringstream os;
  os << arr << '[' << i << "]." << field;
  return os.str();
}

dem::Vec3 get_vec3(const io::Case& c, const std::string& key, Range r = Range::any()) {
  const auto v = c.get_doubles(key, r, 3, 3);
  return {v[0], v[1], v[2]};
}

int material_of(const io::Case& c, const dem::Scene& s, const std::string& key) {
  const std::string name = c.get_string(key);
  const int m = s.material_index(name);
  if (m < 0) {
    std::string known;
    for (const auto& mm : s.materials) known += " " + mm.name;
    c.fail(key, "unknown material '" + name + "'; known:" + known);
  }
  return m;
}

dem::Interaction read_interaction(const io::Case& c, const std::string& p, const dem::Interaction& def) {
  dem::Interaction in;
  in.restitution = c.get_double(p + ".restitution", def.restitution, Range::open_closed(0, 1));
  in.sliding_friction = c.get_double(p + ".sliding_friction", def.sliding_friction, Range::closed(0, 10));
  in.rolling_friction = c.get_double(p + ".rolling_friction", def.rolling_friction, Range::closed(0, 10));
  return in;
}
}  // namespace

void rethrow_scene_error(const io::Case& c, const dem::SceneError& e) {
  c.fail(e.key.empty() ? std::string("dem") : "dem." + e.key, e.what());
}

dem::Scene read_dem_scene(const io::Case& c) {
  dem::Scene s;
  // Materials: a table of named materials.
  const auto names = c.table_keys("dem.materials");
  if (names.empty()) c.fail("dem.materials", "at least one material is required ([dem.materials.NAME])");
  for (const auto& n : names) {
    const std::string p = "dem.materials." + n;
    dem::Material m;
    m.name = n;
    m.shear_modulus = c.get_double(p + ".shear_modulus", Range::positive());
    m.poisson = c.get_double(p + ".poisson", 0.3, Range::open(-1.0, 0.5));
    m.density = c.get_double(p + ".density", Range::positive());
    s.materials.push_back(m);
  }
  // Pair properties: a default for every pair, then per-pair overrides.
  const dem::Interaction def = read_interaction(c, "dem.interaction", dem::Interaction{});
  for (int a = 0; a < s.n_materials(); ++a)
    for (int b = a; b < s.n_materials(); ++b) s.set_interaction(a, b, def);
  for (std::size_t i = 0; i < c.array_size("dem.interactions"); ++i) {
    const std::string p = at("dem.interactions", i, "");
    const std::string base = p.substr(0, p.size() - 1);
    const auto pair = c.get_strings(base + ".materials");
    if (pair.size() != 2) c.fail(base + ".materials", "must name exactly two materials");
    const int a = s.material_index(pair[0]), b = s.material_index(pair[1]);
    if (a < 0 || b < 0) c.fail(base + ".materials", "unknown material '" + (a < 0 ? pair[0] : pair[1]) + "'");
    s.set_interaction(a, b, read_interaction(c, base, def));
  }
  // Species.
  const std::size_t ns = c.array_size("dem.species");
  if (ns == 0) c.fail("dem.species", "at least one species is required ([[dem.species]])");
  for (std::size_t i = 0; i < ns; ++i) {
    dem::Species sp;
    sp.name = c.get_string(at("dem.species", i, "name"));
    for (const auto& o : s.species)
      if (o.name == sp.name) c.fail(at("dem.species", i, "name"), "duplicate species name '" + sp.name + "'");
    sp.material = material_of(c, s, at("dem.species", i, "material"));
    sp.role = c.get_choice(at("dem.species", i, "role"), {"feed", "media"}) == "feed" ? dem::Role::Feed : dem::Role::Media;
    sp.radius = c.get_double(at("dem.species", i, "radius"), Range::open(0.0, 1.0));
    sp.count = c.get_int(at("dem.species", i, "count"), 0, 0, 100000000);
    s.species.push_back(sp);
  }
  // Effects: named explicitly; an unknown name is an error.
  try {
    s.effects = dem::effects_from_names(c.get_strings("dem.effects"));
  } catch (const dem::SceneError& e) {
    c.fail("dem.effects", e.what());
  }
  s.gravity = c.has("dem.gravity") ? get_vec3(c, "dem.gravity") : dem::Vec3{0, -9.81, 0};
  s.attraction = c.get_choice("dem.attraction", "allow", {"allow", "clip"}) == "clip" ? dem::Attraction::Clip
                                                                                      : dem::Attraction::Allow;
  {  // The normal contact law (dem/contact_laws.hpp), and the linear law's stiffness speed.
    std::vector<std::string> laws(dem::Laws::names.begin(), dem::Laws::names.end());
    s.normal_law = dem::law_index(c.get_choice("dem.contact.normal", "viscous", laws));
    s.char_velocity = c.get_double("dem.contact.characteristic_velocity", 1.0, Range::open_closed(0, 1000));
    if (c.has("dem.contact.characteristic_velocity") && s.normal_law != dem::law_index("linear") &&
        s.normal_law != dem::law_index("walton_braun"))
      c.fail("dem.contact.characteristic_velocity", "only the linear and walton_braun laws have a characteristic velocity");
    const bool tn = s.normal_law == dem::law_index("thornton_ning");
    if (tn && !c.has("dem.contact.yield_pressure"))
      c.fail("dem.contact.yield_pressure", "the thornton_ning law needs the contact pressure of the yield (Pa, > 0)");
    if (!tn && c.has("dem.contact.yield_pressure"))
      c.fail("dem.contact.yield_pressure", "only the thornton_ning law has a yield pressure");
    s.yield_pressure = c.get_double("dem.contact.yield_pressure", 0.0, Range::open_closed(0, 1e12));
  }
  s.feed_feed_charge = c.get_choice("dem.feed_feed_charge", "whole", {"whole", "compliance"});
  if (c.has("dem.dt") && c.has("dem.dt_rayleigh_fraction"))
    c.fail("dem.dt", "give either dt or dt_rayleigh_fraction, not both");
  s.dt = c.get_double("dem.dt", 0.0, Range::closed(0.0, 1.0));
  if (c.has("dem.dt") && !(s.dt > 0)) c.fail("dem.dt", "must be > 0");
  s.dt_rayleigh_fraction = c.get_double("dem.dt_rayleigh_fraction", 0.2, Range::open_closed(0, 1));
  s.dt_limit_fraction = c.get_double("dem.dt_limit_fraction", 0.3, Range::open_closed(0, 1));
  s.skin = c.get_double("dem.skin", 0.0, Range::nonneg());
  s.balance = c.get_choice("dem.balance", "measured", {"work", "measured"}) == "measured" ? dem::Balance::Measured
                                                                                    : dem::Balance::Work;
  s.seed = static_cast<std::uint64_t>(c.get_int("dem.seed", 1, 0, std::numeric_limits<std::int64_t>::max()));
  // Mill.
  if (c.has("dem.mill")) {
    auto& m = s.mill;
    m.enabled = true;
    m.radius = 0.5 * c.get_double("dem.mill.diameter", Range::open(0.0, 100.0));
    m.length = c.get_double("dem.mill.length", Range::open(0.0, 100.0));
    m.speed = c.get_double("dem.mill.speed_rpm", Range::closed(-1e5, 1e5)) * 2.0 * std::numbers::pi / 60.0;
    m.ramp_time = c.get_double("dem.mill.ramp_time", 0.2, Range::nonneg());
    m.material = material_of(c, s, "dem.mill.material");
    m.shell_curvature = c.get_bool("dem.mill.shell_curvature", false);
    if (c.has("dem.mill.lifters")) {
      m.lifters.count = static_cast<int>(c.get_int("dem.mill.lifters.count", 0, 64));
      m.lifters.height = c.get_double("dem.mill.lifters.height", Range::positive());
      m.lifters.width = c.get_double("dem.mill.lifters.width", Range::positive());
    }
  }
  for (std::size_t i = 0; i < c.array_size("dem.planes"); ++i) {
    dem::Plane p;
    p.point = get_vec3(c, at("dem.planes", i, "point"));
    p.normal = get_vec3(c, at("dem.planes", i, "normal"));
    const double nn = dem::norm(p.normal);
    if (!(nn > 0)) c.fail(at("dem.planes", i, "normal"), "must be non-zero");
    p.normal *= 1.0 / nn;
    p.velocity = c.has(at("dem.planes", i, "velocity")) ? get_vec3(c, at("dem.planes", i, "velocity")) : dem::Vec3{};
    p.material = material_of(c, s, at("dem.planes", i, "material"));
    s.planes.push_back(p);
  }
  // Procedure.
  auto& pr = s.procedure;
  pr.settle_max_time = c.get_double("dem.procedure.settle_max_time", pr.settle_max_time, Range::nonneg());
  pr.settle_speed = c.get_double("dem.procedure.settle_speed", pr.settle_speed, Range::positive());
  pr.spinup_max_time = c.get_double("dem.procedure.spinup_max_time", pr.spinup_max_time, Range::nonneg());
  pr.steady_window = c.get_double("dem.procedure.steady_window", pr.steady_window, Range::positive());
  pr.steady_tolerance = c.get_double("dem.procedure.steady_tolerance", pr.steady_tolerance, Range::open(0, 1));
  pr.sample_time = c.get_double("dem.procedure.sample_time", pr.sample_time, Range::nonneg());
  pr.windows = static_cast<int>(c.get_int("dem.procedure.windows", pr.windows, 1, 1000));
  pr.snapshot_interval = c.get_double("dem.procedure.snapshot_interval", pr.snapshot_interval, Range::nonneg());
  if (s.effects.snapshots && !(pr.snapshot_interval > 0))
    c.fail("dem.procedure.snapshot_interval", "effect 'snapshots' needs snapshot_interval > 0");
  try {
    dem::validate(s);
  } catch (const dem::SceneError& e) {
    rethrow_scene_error(c, e);
  }
  return s;
}

dem::ImpactSpec read_impact_spec(const io::Case& c, const dem::Scene& s) {
  dem::ImpactSpec spec;
  auto species_of = [&](const std::string& key) {
    const std::string n = c.get_string(key);
    for (std::size_t i = 0; i < s.species.size(); ++i)
      if (s.species[i].name == n) return static_cast<int>(i);
    c.fail(key, "unknown species '" + n + "'");
  };
  const std::size_t nb = c.array_size("impact.bodies");
  if (nb == 0) c.fail("impact.bodies", "at least one body is required ([[impact.bodies]])");
  for (std::size_t i = 0; i < nb; ++i) {
    dem::ImpactBody b;
    b.species = species_of(at("impact.bodies", i, "species"));
    b.x = get_vec3(c, at("impact.bodies", i, "position"));
    b.v = c.has(at("impact.bodies", i, "velocity")) ? get_vec3(c, at("impact.bodies", i, "velocity")) : dem::Vec3{};
    b.w = c.has(at("impact.bodies", i, "angular_velocity")) ? get_vec3(c, at("impact.bodies", i, "angular_velocity")) : dem::Vec3{};
    spec.bodies.push_back(b);
  }
  if (c.has("impact.bed")) {
    spec.bed.species = species_of("impact.bed.species");
    spec.bed.count = c.get_int("impact.bed.count", 1, 1000000);
    spec.bed.lo = get_vec3(c, "impact.bed.box_min");
    spec.bed.hi = get_vec3(c, "impact.bed.box_max");
    spec.bed.settle_time = c.get_double("impact.bed.settle_time", 0.3, Range::positive());
    if (!(spec.bed.hi.x > spec.bed.lo.x && spec.bed.hi.y > spec.bed.lo.y && spec.bed.hi.z > spec.bed.lo.z))
      c.fail("impact.bed.box_max", "must be above box_min in x, y and z");
  }
  spec.end_time = c.get_double("impact.end_time", 0.05, Range::positive());
  spec.stop_on_separation = c.get_bool("impact.stop_on_separation", true);
  return spec;
}

}  // namespace millsim::app
