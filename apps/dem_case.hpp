#pragma once
// The [dem] section of a case file -> dem::Scene (keys: docs/case/dem.md), and the
// [impact] section -> dem::ImpactSpec. Used by `millsim dem`, `millsim impact` and the
// coupling commands (`millsim k`, `run`, `sweep`). Every error names the file and the key.
#include <string>

#include "apps/io/case.hpp"
#include "dem/run.hpp"
#include "dem/scene.hpp"

namespace millsim::app {

// Reads and validates [dem] (materials, interactions, species, mill, planes, effects,
// time step, procedure). Throws io::CaseError naming the key.
dem::Scene read_dem_scene(const io::Case& c);
// Reads [impact] (bodies, optional bed) for a scene read by read_dem_scene.
dem::ImpactSpec read_impact_spec(const io::Case& c, const dem::Scene& scene);
// Turns a dem::SceneError raised while running (e.g. particles that cannot be inserted)
// into an io::CaseError naming the case key ("dem." + e.key).
[[noreturn]] void rethrow_scene_error(const io::Case& c, const dem::SceneError& e);

}  // namespace millsim::app
