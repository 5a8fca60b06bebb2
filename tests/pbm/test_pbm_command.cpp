// `millsim pbm` end to end: runs the real program on the shipped cases and checks the HDF5
// file against an independent answer (the matrix exponential of the model rebuilt from the
// same case by the reader), the units, the derived outputs and the CSV beside it.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include "apps/io/case.hpp"
#include "apps/io/h5.hpp"
#include "apps/pbm_case.hpp"
#include "pbm/psd.hpp"
#include "pbm/reference.hpp"

namespace fs = std::filesystem;
using namespace millsim;

namespace {

struct CmdRun {
  fs::path h5, csv;
  int rc = -1;
};

CmdRun run_case(const std::string& name, const std::string& extra = "") {
  // One directory per test and process: tests run in parallel (ctest -j) and several builds
  // may test at once on one machine.
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::temp_directory_path() /
                       ("millsim_test_pbm_" + name + "_" + std::string(info ? info->name() : "x") + "_" +
                        std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  CmdRun r;
  r.h5 = dir / (name + ".h5");
  r.csv = dir / (name + ".csv");
  const std::string cmd = std::string("\"") + MILLSIM_EXE + "\" pbm \"" + MILLSIM_CASES_DIR + "/" + name +
                          ".toml\" --quiet --out \"" + r.h5.string() + "\" " + extra;
  r.rc = std::system(cmd.c_str());
  return r;
}

Eigen::MatrixXd read_matrix(const io::H5Reader& h, const std::string& name) {
  std::vector<std::uint64_t> dims;
  const std::vector<double> v = h.read_doubles(name, &dims);
  EXPECT_EQ(dims.size(), 2u) << name;
  Eigen::MatrixXd m(static_cast<Eigen::Index>(dims[0]), static_cast<Eigen::Index>(dims[1]));
  for (std::uint64_t i = 0; i < dims[0]; ++i)
    for (std::uint64_t j = 0; j < dims[1]; ++j) m(Eigen::Index(i), Eigen::Index(j)) = v[i * dims[1] + j];
  return m;
}

void check_against_expm(const std::string& name, double tol) {
  const CmdRun r = run_case(name);
  ASSERT_EQ(r.rc, 0) << name;
  ASSERT_TRUE(fs::exists(r.h5));
  ASSERT_TRUE(fs::exists(r.csv));
  // The model rebuilt from the case (same reader), solved by the matrix exponential.
  const io::Case c = io::Case::load(std::string(MILLSIM_CASES_DIR) + "/" + name + ".toml");
  const app::PbmSetup s = app::read_pbm_section(c);
  const pbm::Model model = s.model();
  const Eigen::MatrixXd ref = pbm::MatrixExponential(model).at(
      Eigen::Map<const Eigen::VectorXd>(s.m0.data(), Eigen::Index(s.m0.size())), s.times);

  const io::H5Reader h(r.h5.string());
  const Eigen::MatrixXd mass = read_matrix(h, "/pbm/mass");
  ASSERT_EQ(mass.rows(), ref.rows());
  ASSERT_EQ(mass.cols(), ref.cols());
  EXPECT_LT((mass - ref).cwiseAbs().maxCoeff(), tol) << name;
  EXPECT_EQ(h.read_doubles("/pbm/time"), s.times);
  EXPECT_EQ(h.read_doubles("/pbm/size"), s.grid.x);
  const std::vector<double> k = h.read_doubles("/pbm/k");
  for (std::size_t i = 0; i < k.size(); ++i) EXPECT_DOUBLE_EQ(k[i], model.k()[Eigen::Index(i)]);
  EXPECT_LT((read_matrix(h, "/pbm/b") - model.b()).cwiseAbs().maxCoeff(), 1e-15);
  // Derived outputs: passing is the tail sum of the stored masses, d50 its log-linear median.
  const Eigen::MatrixXd P = read_matrix(h, "/pbm/passing");
  EXPECT_LT((P - pbm::cumulative_passing(mass)).cwiseAbs().maxCoeff(), 1e-15);
  const std::vector<double> d50 = h.read_doubles("/pbm/d50");
  for (Eigen::Index t = 0; t < P.rows(); ++t) {
    const double want = pbm::d50(s.grid, Eigen::VectorXd(P.row(t).transpose()));
    if (std::isnan(want)) EXPECT_TRUE(std::isnan(d50[std::size_t(t)]));
    else EXPECT_DOUBLE_EQ(d50[std::size_t(t)], want);
  }
  // Units.
  EXPECT_EQ(h.read_attr_string("/pbm/time", "unit"), "s");
  EXPECT_EQ(h.read_attr_string("/pbm/size", "unit"), "m");
  EXPECT_EQ(h.read_attr_string("/pbm/k", "unit"), "1/s");
  EXPECT_EQ(h.read_attr_string("/pbm/d50", "unit"), "m");
  EXPECT_EQ(h.read_attr_string("/pbm/mass", "unit"), "1");
  EXPECT_GT(h.read_ints("/pbm/solver/steps").at(0), 0);
  EXPECT_NE(h.read_string("/case").find("[pbm"), std::string::npos);
  // CSV: 3 comment lines, a header, one row per output time.
  std::ifstream in(r.csv);
  std::string line;
  int comments = 0, rows = 0;
  while (std::getline(in, line)) {
    if (line.rfind("#", 0) == 0) ++comments;
    else ++rows;
  }
  EXPECT_EQ(comments, 3);
  EXPECT_EQ(rows, int(s.times.size()) + 1);
}

}  // namespace

// rtol 1e-8 (austin), 1e-9 (table_b), 1e-8 (nonnormalised, with a sink): allow 10 x rtol.
TEST(PbmCommand, AustinCaseMatchesMatrixExponential) { check_against_expm("austin", 1e-7); }
TEST(PbmCommand, TableCaseMatchesMatrixExponential) { check_against_expm("table_b", 1e-8); }
TEST(PbmCommand, NonNormalisedSinkCaseMatchesMatrixExponential) { check_against_expm("nonnormalised", 1e-7); }

TEST(PbmCommand, OverrideChangesTheRun) {
  const CmdRun r = run_case("austin", "--set pbm.rtol=1e-11");
  ASSERT_EQ(r.rc, 0);
  const io::H5Reader h(r.h5.string());
  EXPECT_NE(h.read_string("/case").find("pbm.rtol=1e-11"), std::string::npos);
}
