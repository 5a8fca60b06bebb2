// millsim impact CASE.toml [--out FILE.h5]: single-impact scenes (sphere-sphere, sphere-wall,
// a ball onto a settled bed) through the same contact kernel as the mill. Reads [dem]
// (materials, species, planes, effects; no mill) and [impact] (docs/case/dem.md). Prints, per
// contact, E_d (Eq. 18), E_coll (Eqs. 16-17), duration, peak overlap and force, and the
// launched bodies' rebound velocities; writes them to FILE.h5 under /impact.
#include <cstdio>

#include "apps/cli.hpp"
#include "apps/command.hpp"
#include "apps/dem_case.hpp"
#include "apps/dem_output.hpp"
#include "apps/io/h5.hpp"

namespace millsim {
namespace {

int cmd_impact(int argc, char** argv) {
  namespace po = boost::program_options;
  cli::CommonOptions opt;
  po::options_description desc("options");
  po::positional_options_description pos;
  cli::add_common_options(desc, pos, opt);
  if (!cli::parse(argc, argv,
                  "millsim impact CASE.toml [--out FILE.h5] [--set KEY=VALUE ...]\n"
                  "Single impacts ([dem] + [impact], docs/case/dem.md): E_d, E_coll, contact duration,\n"
                  "peak overlap and force of every contact, rebound velocities.",
                  desc, pos, opt))
    return 0;
  const io::Case c = cli::load_case(opt);
  const dem::Scene scene = app::read_dem_scene(c);
  if (scene.mill.enabled) c.fail("dem.mill", "millsim impact takes no mill; mill scenes: millsim dem");
  const dem::ImpactSpec spec = app::read_impact_spec(c, scene);
  c.finish();
  cli::apply_threads(opt);
  const std::string out = cli::output_path(opt, ".h5");
  dem::ImpactResult r;
  try {
    r = dem::run_impact(scene, spec, opt.threads > 0 ? opt.threads : 1);
  } catch (const dem::SceneError& e) {
    app::rethrow_scene_error(c, e);
  }
  io::H5Writer h(out);
  h.write_string("/case", c.text());
  app::write_impact_result(h, r, scene);
  h.commit();
  if (!opt.quiet) std::printf("millsim impact: %s -> %s\n%s", c.path().c_str(), out.c_str(), app::impact_summary(r, scene).c_str());
  return 0;
}

}  // namespace
MILLSIM_COMMAND(impact, "Single-impact scenes: E_d, E_coll, duration, peak force, rebound", cmd_impact);
}  // namespace millsim
