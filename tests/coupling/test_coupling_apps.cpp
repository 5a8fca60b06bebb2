// The coupling commands through the millsim program (subprocesses) and the spectrum HDF5
// layout of apps/coupling_app.hpp.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "apps/coupling_app.hpp"
#include "synthetic.hpp"

using namespace millsim;
namespace fs = std::filesystem;

namespace {
fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("millsim_coupling_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}
int run(const std::string& args) {
  const std::string cmd = std::string(MILLSIM_EXE) + " " + args + " > /dev/null 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}
void write_run(const fs::path& file, const dem::Spectrum& s) {
  io::H5Writer h(file.string());
  app::write_spectrum(h, s);
  h.commit();
}
}  // namespace

TEST(CouplingApps, SpectrumRoundTrip) {
  const auto dir = scratch("roundtrip");
  auto s = test::synthetic_mills()[2];
  s.feed_feed_charge = "compliance";
  s.contacts[1] = 7;
  s.ed_normal[2] = 1.5e-3;
  write_run(dir / "run.h5", s);
  const io::H5Reader r((dir / "run.h5").string());
  const auto t = app::read_spectrum(r);
  EXPECT_EQ(t.n_windows, s.n_windows);
  EXPECT_EQ(t.n_classes, s.n_classes);
  EXPECT_EQ(t.bins.n_bins, s.bins.n_bins);
  EXPECT_EQ(t.impacts, s.impacts);
  EXPECT_EQ(t.energy, s.energy);
  EXPECT_EQ(t.overflow_energy, s.overflow_energy);
  EXPECT_EQ(t.underflow_impacts, s.underflow_impacts);
  EXPECT_EQ(t.contacts, s.contacts);
  EXPECT_EQ(t.ed_normal, s.ed_normal);
  EXPECT_EQ(t.window_time, s.window_time);
  EXPECT_EQ(t.class_size, s.class_size);
  EXPECT_EQ(t.class_mass, s.class_mass);
  EXPECT_EQ(t.class_count, s.class_count);
  EXPECT_EQ(t.feed_feed_charge, "compliance");
  fs::remove_all(dir);
}

// `millsim fit` on run files whose "measured" k were made with known constants recovers them.
TEST(CouplingApps, FitCommandRecoversKnownConstants) {
  const auto dir = scratch("fit");
  const coupling::MaterialConstants truth{3.2, 0.06};
  const auto mills = test::synthetic_mills();
  const char* names[] = {"A-1", "B-2", "C-3", "D-4"};
  std::ofstream csv(dir / "measured.csv");
  csv << "# synthetic\ncase,media_diameter_mm,feed_diameter_mm,k_per_min\n";
  std::string args = "fit --quiet --measured " + (dir / "measured.csv").string() + " --out " +
                     (dir / "fit.h5").string();
  for (int c = 0; c < 4; ++c) {
    write_run(dir / ("mill_" + std::string(names[c]) + ".h5"), mills[c]);
    const double k = coupling::breakage_rates(mills[c], truth).classes[0].k * 60.0;
    char line[200];
    std::snprintf(line, sizeof line, "%s,10,%.6f,%.17g\n", names[c], 1e3 * mills[c].class_size[0], k);
    csv << line;
    args += " " + (dir / ("mill_" + std::string(names[c]) + ".h5")).string();
  }
  csv.close();
  ASSERT_EQ(run(args), 0) << args;
  const io::H5Reader r((dir / "fit.h5").string());
  EXPECT_NEAR(r.read_double("/fit/f_mat"), truth.f_mat, 1e-5 * truth.f_mat);
  EXPECT_NEAR(r.read_double("/fit/xe_min"), truth.xe_min, 1e-5 * truth.xe_min);
  EXPECT_LT(r.read_double("/fit/ssr"), 1e-14);
  EXPECT_TRUE(fs::exists(dir / "fit.txt"));
  // A run without a measured case: error, and no output file.
  fs::remove(dir / "fit.h5");
  write_run(dir / "other.h5", mills[0]);
  EXPECT_NE(run("fit --quiet --measured " + (dir / "measured.csv").string() + " --out " +
                (dir / "fit.h5").string() + " " + (dir / "other.h5").string()), 0);
  EXPECT_FALSE(fs::exists(dir / "fit.h5"));
  // ... unless it is named explicitly.
  EXPECT_EQ(run("fit --quiet --measured " + (dir / "measured.csv").string() + " --out " +
                (dir / "fit.h5").string() + " " + (dir / "other.h5").string() + "=A-1 " +
                (dir / "mill_B-2.h5").string()), 0);
  fs::remove_all(dir);
}
