// The [dem]/[impact] case readers (apps/dem_case.cpp) and `millsim dem` on bad scenes
// (issue 3, "must show" 8): a clear error naming the file and the key, and no output file.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "apps/checkpoint.hpp"
#include "apps/dem_case.hpp"
#include "apps/io/case.hpp"
#include "dem/run.hpp"

using namespace millsim;
namespace fs = std::filesystem;

namespace {
const std::string kSrc = MILLSIM_SOURCE_DIR;

std::string error_of(const std::string& path, const std::vector<std::string>& sets, bool run = false) {
  try {
    const io::Case c = io::Case::load(path, sets);
    const dem::Scene s = app::read_dem_scene(c);
    c.finish();
    if (run) {
      try {
        dem::Simulation sim(s, 1);
        sim.insert_in_mill(s.seed);
      } catch (const dem::SceneError& e) {
        app::rethrow_scene_error(c, e);
      }
    }
  } catch (const io::CaseError& e) {
    return e.what();
  }
  return "";
}

// Runs `millsim ARGS` in dir (CI=true: no progress line); its exit status and what it printed.
struct Ran {
  int status = -1;
  std::string out;
};
Ran run_millsim(const fs::path& dir, const std::string& args) {
  const std::string cmd = "cd '" + dir.string() + "' && CI=true '" MILLSIM_EXE "' " + args + " 2>&1";
  Ran r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[512];
  while (fgets(buf, sizeof buf, p)) r.out += buf;
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}
}  // namespace

TEST(DemCase, ShippedCasesParse) {
  struct K { const char* name; std::int64_t media, feed; double rm, rf; };
  // science.md §5 table.
  const K kot[] = {{"30-3", 17, 3290, 0.015, 0.0015},   {"20-3", 60, 3290, 0.010, 0.0015},
                   {"10-3", 478, 3290, 0.005, 0.0015},  {"5-3", 3820, 3290, 0.0025, 0.0015},
                   {"30-6", 17, 411, 0.015, 0.003},     {"3-1.5", 17684, 26320, 0.0015, 0.00075}};
  for (const auto& k : kot) {
    SCOPED_TRACE(k.name);
    const io::Case c = io::Case::load(kSrc + "/cases/kotake/" + k.name + ".toml");
    const dem::Scene s = app::read_dem_scene(c);
    // The guards as `millsim dem` reads them: raised to 0.9 R for these soft mills (the case
    // file's comment gives the Hertz estimate).
    const app::CheckpointSettings ck = app::read_checkpoint_settings(c);
    EXPECT_DOUBLE_EQ(ck.limits.max_overlap_fraction, 0.9);
    c.ignore("coupling");  // read by millsim k / run (tests/coupling); here only the scene
    c.finish();
    ASSERT_EQ(s.species.size(), 2u);
    EXPECT_EQ(s.species[0].count, k.media);
    EXPECT_EQ(s.species[1].count, k.feed);
    EXPECT_DOUBLE_EQ(s.species[0].radius, k.rm);
    EXPECT_DOUBLE_EQ(s.species[1].radius, k.rf);
    EXPECT_DOUBLE_EQ(s.dt, 7.5e-6);
    EXPECT_DOUBLE_EQ(s.mill.radius, 0.072);
    EXPECT_DOUBLE_EQ(s.mill.length, 0.0645);
    EXPECT_NEAR(s.mill.speed, 108 * 2 * 3.14159265358979 / 60, 1e-9);
    EXPECT_DOUBLE_EQ(s.procedure.sample_time, 10.0);
    EXPECT_TRUE(s.effects.tangential && s.effects.rolling && s.effects.gravity && s.effects.impact_log);
    // 1 kg media, 100 g feed (science.md §5), within the rounding of the counts.
    const double pi = 3.14159265358979;
    const double mm = k.media * 4.0 / 3 * pi * std::pow(k.rm, 3) * 4000;
    const double mf = k.feed * 4.0 / 3 * pi * std::pow(k.rf, 3) * 2150;
    EXPECT_NEAR(mm, 1.0, 0.05);
    EXPECT_NEAR(mf, 0.1, 0.005);
  }
  {
    const io::Case c = io::Case::load(kSrc + "/cases/quick/drum.toml");
    const dem::Scene s = app::read_dem_scene(c);
    c.finish();
    EXPECT_EQ(s.feed_species_by_class().size(), 2u);  // polydisperse feed
  }
  for (const char* f : {"bead_on_ball", "ball_on_bead_on_plate", "ball_on_bed", "head_on_pair", "bead_on_wall"}) {
    SCOPED_TRACE(f);
    const io::Case c = io::Case::load(kSrc + "/cases/impact/" + f + ".toml");
    const dem::Scene s = app::read_dem_scene(c);
    const dem::ImpactSpec spec = app::read_impact_spec(c, s);
    c.finish();
    EXPECT_FALSE(spec.bodies.empty());
  }
}

TEST(DemCase, BadScenesNameTheKey) {
  const std::string drum = kSrc + "/cases/quick/drum.toml";
  const std::string k303 = kSrc + "/cases/kotake/30-3.toml";
  auto has = [](const std::string& err, const std::string& what) {
    return err.find(what) != std::string::npos;
  };
  std::string e = error_of(drum, {"dem.species[0].radius=-0.001"});
  EXPECT_TRUE(has(e, "key 'dem.species[0].radius'")) << e;
  e = error_of(drum, {"dem.interaction.restitution=1.5"});
  EXPECT_TRUE(has(e, "key 'dem.interaction.restitution'")) << e;
  e = error_of(drum, {"dem.interaction.restitution=0.0"});
  EXPECT_TRUE(has(e, "key 'dem.interaction.restitution'")) << e;
  e = error_of(k303, {"dem.dt=1e-4"});
  EXPECT_TRUE(has(e, "key 'dem.dt'") && has(e, "stability limit")) << e;
  e = error_of(drum, {"dem.effects=[\"gravity\", \"magnetism\"]"});
  EXPECT_TRUE(has(e, "key 'dem.effects'") && has(e, "magnetism")) << e;
  e = error_of(drum, {"dem.species[1].count=200000"}, true);
  EXPECT_TRUE(has(e, "key 'dem.species[1].count'") && has(e, "cannot fit")) << e;
  e = error_of(drum, {"dem.procedure.sample_tim=1"});
  EXPECT_TRUE(has(e, "sample_tim")) << e;
  e = error_of(drum, {"dem.balance=\"fast\""});
  EXPECT_TRUE(has(e, "key 'dem.balance'") && has(e, "'work'") && has(e, "'measured'")) << e;
  // The contact laws (dem/contact_laws.hpp): an unknown law lists the known ones; each law's
  // own key is required where it is needed and refused elsewhere.
  e = error_of(drum, {"dem.contact.normal=\"plastic\""});
  EXPECT_TRUE(has(e, "key 'dem.contact.normal'") && has(e, "'hysteretic'") && has(e, "'thornton_ning'")) << e;
  e = error_of(drum, {"dem.contact.normal=\"thornton_ning\""});
  EXPECT_TRUE(has(e, "key 'dem.contact.yield_pressure'")) << e;
  e = error_of(drum, {"dem.contact.normal=\"thornton_ning\"", "dem.contact.yield_pressure=-1"});
  EXPECT_TRUE(has(e, "key 'dem.contact.yield_pressure'") && has(e, "(0, 1e+12]")) << e;
  e = error_of(drum, {"dem.contact.yield_pressure=3e6"});
  EXPECT_TRUE(has(e, "key 'dem.contact.yield_pressure'") && has(e, "only the thornton_ning")) << e;
  e = error_of(drum, {"dem.contact.characteristic_velocity=2"});
  EXPECT_TRUE(has(e, "key 'dem.contact.characteristic_velocity'")) << e;
  e = error_of(drum, {"dem.effects=[\"gravity\", \"impact_log\", \"friction_log\"]"});
  EXPECT_TRUE(has(e, "key 'dem.effects'") && has(e, "'friction_log' needs 'tangential'")) << e;
  e = error_of(drum, {"dem.effects=[\"gravity\", \"tangential\", \"friction_log\"]"});
  EXPECT_TRUE(has(e, "key 'dem.effects'") && has(e, "'friction_log' needs 'impact_log'")) << e;
  e = error_of(drum, {"dem.contact.normall=\"viscous\""});
  EXPECT_TRUE(has(e, "dem.contact.normall") && has(e, "did you mean 'dem.contact.normal'")) << e;
}

// The real program: exit code 1, the key in stderr, no output file left behind.
TEST(DemCase, CommandRefusesAndLeavesNoOutput) {
  const fs::path dir = fs::temp_directory_path() / ("millsim_dem_bad_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::pair<std::string, std::string> cases[] = {
      {"--set 'dem.species[1].count=200000'", "dem.species[1].count"},
      {"--set dem.interaction.restitution=1.5", "dem.interaction.restitution"},
      {"--set 'dem.effects=[\"gravity\",\"warp\"]'", "dem.effects"}};
  for (const auto& [args, key] : cases) {
    const Ran r = run_millsim(dir, "dem '" + kSrc + "/cases/quick/drum.toml' --out run.h5 " + args);
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("key '" + key + "'"), std::string::npos) << r.out;
    EXPECT_TRUE(fs::is_empty(dir)) << args;
  }
  fs::remove_all(dir);
}

// millsim k with coupling.energy = "dissipated_friction" on a scene without the effect
// friction_log: refused before the DEM runs, naming the file and the key; no output.
TEST(DemCase, FrictionMeasureNeedsTheFrictionLog) {
  const fs::path dir = fs::temp_directory_path() / ("millsim_k_bad_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const Ran r = run_millsim(dir, "k '" + kSrc + "/cases/kotake/30-3.toml' --out run.h5 "
                                 "--set 'coupling.energy=\"dissipated_friction\"'");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("30-3.toml"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("key 'coupling.energy'"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("friction_log"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::is_empty(dir));
  fs::remove_all(dir);
}
