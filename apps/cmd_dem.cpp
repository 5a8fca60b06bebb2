// millsim dem CASE.toml [--out run.h5]: one DEM scene (science.md §3-5): insert, settle at
// rest, rotate to a steady state (windowed mean particle speed), sample with impact logging.
// Reads [dem] (apps/dem_case.hpp, docs/case/dem.md); writes one HDF5 file:
//   /case                     the case text as run
//   /dem/spectrum/...         impact-energy spectra (layout: apps/coupling_app.hpp)
//   /dem/frequency, /dem/cumulative, /dem/bin_edges   per-particle frequency, cumulative fractions
//   /dem/ledger/...           energy ledger over the sampled time (J)
//   /dem/power (W), /dem/torque (N m), /dem/timing/... (s), /dem/run/..., /dem/spinup/...
//   /dem/events               raw contacts (effect raw_events; chunked, compressed)
// With effect "snapshots": VTK PolyData files <out stem>_vtk/particles_NNNN.vtp + mill_NNNN.vtp.
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "apps/checkpoint.hpp"
#include "apps/cli.hpp"
#include "apps/command.hpp"
#include "apps/dem_case.hpp"
#include "apps/dem_output.hpp"
#include "apps/io/h5.hpp"
#include "apps/progress.hpp"

namespace millsim {
namespace {

int cmd_dem(int argc, char** argv) {
  namespace po = boost::program_options;
  cli::CommonOptions opt;
  po::options_description desc("options");
  po::positional_options_description pos;
  cli::add_common_options(desc, pos, opt);
  bool resume = false;
  desc.add_options()("resume", po::bool_switch(&resume),
                     "continue from the checkpoint FILE.ckpt.h5 of --out (docs/case/dem.md, Checkpoints)");
  if (!cli::parse(argc, argv,
                  "millsim dem CASE.toml [--out FILE.h5] [--threads N] [--set KEY=VALUE ...] [--resume]\n"
                  "A DEM mill scene ([dem], docs/case/dem.md): settle, spin up to a steady state, sample;\n"
                  "writes impact-energy spectra, the energy ledger, power draw and timing to FILE.h5.",
                  desc, pos, opt))
    return 0;
  const io::Case c = cli::load_case(opt);
  const dem::Scene scene = app::read_dem_scene(c);
  // A scene file may also carry the sections `millsim k` / `millsim run` read; `dem` does not
  // use them (they are still validated by those commands).
  c.ignore("coupling");
  c.ignore("pbm");
  if (!scene.mill.enabled) c.fail("dem.mill", "millsim dem needs a mill ([dem.mill]); single impacts: millsim impact");
  const app::CheckpointSettings cks = app::read_checkpoint_settings(c);
  c.finish();
  cli::apply_threads(opt);
  const std::string out = cli::output_path(opt, ".h5");

  dem::RunHooks hooks;
  app::ProgressReporter progress("millsim dem: ", app::progress_mode(opt));
  progress.install(hooks);
  std::filesystem::path vtk_dir;
  int snap = 0;
  if (scene.effects.snapshots) {
    std::filesystem::path p(out);
    vtk_dir = p.parent_path() / (p.stem().string() + "_vtk");
    std::filesystem::create_directories(vtk_dir);
    hooks.snapshot = [&](const dem::Simulation& sim, const std::string&) {
      char name[64];
      std::snprintf(name, sizeof name, "particles_%04d.vtp", snap);
      io::write_text_atomic((vtk_dir / name).string(), app::vtk_particles(sim));
      std::snprintf(name, sizeof name, "mill_%04d.vtp", snap);
      io::write_text_atomic((vtk_dir / name).string(), app::vtk_mill(scene, sim.drum_angle()));
      ++snap;
    };
  }
  dem::RunResult r;
  if (const int rc = app::run_mill_checkpointed(c, scene, hooks, opt.threads, out, resume, cks, "dem", r); rc != 0)
    return rc;
  io::H5Writer h(out);
  h.write_string("/case", c.text());
  app::write_dem_result(h, r, scene);
  h.commit();
  app::finish_checkpoint(out, cks);
  progress.finish();
  if (!opt.quiet) {
    std::printf("millsim dem: %s -> %s\n%s", c.path().c_str(), out.c_str(), app::dem_summary(r, scene).c_str());
    if (scene.effects.snapshots) std::printf("snapshots: %d in %s\n", snap, vtk_dir.string().c_str());
  }
  return 0;
}

}  // namespace
MILLSIM_COMMAND(dem, "DEM mill scene: impact-energy spectra, energy ledger, power draw", cmd_dem);
}  // namespace millsim
