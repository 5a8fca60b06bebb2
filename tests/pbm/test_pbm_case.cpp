// The [pbm] case reader (apps/pbm_case.hpp): unit conversion and errors naming the key.
#include <gtest/gtest.h>

#include <cmath>

#include "apps/io/case.hpp"
#include "apps/pbm_case.hpp"

using millsim::io::Case;
using millsim::io::CaseError;

namespace {

const char* kAustin = R"(
[pbm]
top_mm = 4.0
ratio = 2.0
classes = 5
feed_class = 2
times_min = [0, 1.5, 10]
rtol = 1e-9
[pbm.rates]
kind = "austin"
a_per_min = 0.6
alpha = 1.5
mu_mm = 3.0
lambda = 2.0
[pbm.b]
kind = "austin_luckie"
phi = 0.4
gamma = 0.9
beta = 3.5
)";

const char* kTable = R"(
[pbm]
sizes_mm = [3.0, 2.0, 1.0]
m0 = [0.5, 0.5, 0.0]
t_end_min = 2
outputs = 4
[pbm.rates]
kind = "table"
k_per_min = [0.6, 0.3, 0.0]
[pbm.b]
kind = "table"
matrix = [[0, 0, 0], [0.7, 0, 0], [0.3, 1.0, 0]]
)";

// The error message of reading `text` with `--set` overrides, or "" if it reads.
std::string error_of(const char* text, std::vector<std::string> sets) {
  try {
    const Case c = Case::from_string(text, "case.toml", sets);
    millsim::app::read_pbm_section(c);
    c.finish();
  } catch (const CaseError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(PbmCase, UnitsAreConvertedToSI) {
  const Case c = Case::from_string(kAustin, "case.toml");
  const auto s = millsim::app::read_pbm_section(c);
  c.finish();
  ASSERT_EQ(s.grid.size(), 5u);
  EXPECT_DOUBLE_EQ(s.grid.x[0], 4e-3);
  EXPECT_DOUBLE_EQ(s.grid.x[4], 4e-3 / 16.0);
  EXPECT_EQ(s.m0, (std::vector<double>{0, 1, 0, 0, 0}));
  EXPECT_EQ(s.times, (std::vector<double>{0.0, 90.0, 600.0}));
  EXPECT_DOUBLE_EQ(s.options.rtol, 1e-9);
  for (std::size_t i = 0; i < 5; ++i) {
    const double x_mm = 4.0 / std::pow(2.0, double(i));
    const double k_per_min = 0.6 * std::pow(x_mm / 1.0, 1.5) / (1.0 + std::pow(x_mm / 3.0, 2.0));
    EXPECT_NEAR(s.k[i], k_per_min / 60.0, 1e-15) << "class " << i + 1;
  }
  EXPECT_NEAR(s.b.col(0).sum(), 1.0, 1e-14);
}

TEST(PbmCase, TablesAndEvenlySpacedTimes) {
  const Case c = Case::from_string(kTable, "case.toml");
  const auto s = millsim::app::read_pbm_section(c);
  c.finish();
  EXPECT_EQ(s.times, (std::vector<double>{0, 30, 60, 90, 120}));
  EXPECT_DOUBLE_EQ(s.k[1], 0.3 / 60.0);
  EXPECT_DOUBLE_EQ(s.b(1, 0), 0.7);
}

TEST(PbmCase, BadInputNamesTheKey) {
  auto has = [](const std::string& msg, const std::string& key) {
    return msg.find("case.toml") != std::string::npos && msg.find("'" + key + "'") != std::string::npos;
  };
  EXPECT_TRUE(has(error_of(kTable, {"pbm.sizes_mm=[1.0, 2.0, 0.5]"}), "pbm.sizes_mm"));
  EXPECT_TRUE(has(error_of(kTable, {"pbm.rates.k_per_min=[0.1, -0.2, 0.0]"}), "pbm.rates.k_per_min[1]"));
  EXPECT_TRUE(has(error_of(kTable, {"pbm.rates.k_per_min=[0.1, nan, 0.0]"}), "pbm.rates.k_per_min[1]"));
  const std::string col = error_of(kTable, {"pbm.b.matrix=[[0,0,0],[0.7,0,0],[0.2,1,0]]"});
  EXPECT_TRUE(has(col, "pbm.b.matrix")) << col;
  EXPECT_NE(col.find("column 1"), std::string::npos) << col;
  EXPECT_NE(col.find("0.9"), std::string::npos) << col;
  EXPECT_TRUE(has(error_of(kTable, {"pbm.rates.kind=\"magic\""}), "pbm.rates.kind"));
  EXPECT_TRUE(has(error_of(kTable, {"pbm.b.kind=\"magic\""}), "pbm.b.kind"));
  EXPECT_TRUE(has(error_of(kAustin, {"pbm.rtoll=1e-3"}), "pbm.rtoll"));
  EXPECT_TRUE(has(error_of(kAustin, {"pbm.times_min=[0, 2, 1]"}), "pbm.times_min"));
  EXPECT_TRUE(has(error_of(kAustin, {"pbm.b.phi=1.5"}), "pbm.b.phi"));
  EXPECT_TRUE(has(error_of(kAustin, {"pbm.b.kind=\"table\"", "pbm.b.file=\"missing.csv\""}), "pbm.b.file"));
  EXPECT_TRUE(has(error_of(kAustin, {"pbm.b.kind=\"austin_luckie_nonnormalised\"", "pbm.b.delta=3.0"}), "pbm.b.delta"));
  EXPECT_TRUE(has(error_of(kAustin, {"pbm.m0=[0.5, 0.4, 0, 0, 0]"}), "pbm.feed_class"));  // both given
  EXPECT_EQ(error_of(kAustin, {}), "");
}
