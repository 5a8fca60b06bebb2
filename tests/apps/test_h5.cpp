// io::H5Writer / H5Reader round trip, and the never-half-written guarantee.
#include <gtest/gtest.h>

#include <filesystem>

#include "apps/io/h5.hpp"

namespace fs = std::filesystem;
using namespace millsim::io;

TEST(H5, RoundTripWithUnits) {
  const std::string p = (fs::temp_directory_path() / "millsim_test_rt.h5").string();
  fs::remove(p);
  {
    H5Writer w(p);
    w.write("/pbm/time", std::vector<double>{0.0, 60.0}, {}, "s");
    w.write("/pbm/mass", std::vector<double>{1, 0, 0.5, 0.5}, {2, 2}, "1");
    w.write("/n", std::vector<std::int64_t>{3, 4}, {}, "1");
    w.write("/x", 2.5, "m");
    w.write_string("/case", "a = 1\n");
    w.write_compressed("/raw/events", std::vector<double>(30, 1.0), 10, 3, "J");
    w.attr("/pbm", "note", "hello");
    EXPECT_FALSE(fs::exists(p));  // not before commit
    w.commit();
  }
  ASSERT_TRUE(fs::exists(p));
  H5Reader r(p);
  std::vector<std::uint64_t> dims;
  EXPECT_EQ(r.read_doubles("/pbm/mass", &dims), (std::vector<double>{1, 0, 0.5, 0.5}));
  EXPECT_EQ(dims, (std::vector<std::uint64_t>{2, 2}));
  EXPECT_EQ(r.read_attr_string("/pbm/time", "unit"), "s");
  EXPECT_EQ(r.read_ints("/n")[1], 4);
  EXPECT_DOUBLE_EQ(r.read_double("/x"), 2.5);
  EXPECT_EQ(r.read_string("/case"), "a = 1\n");
  EXPECT_EQ(r.read_doubles("/raw/events").size(), 30u);
  EXPECT_TRUE(r.has("/pbm/time"));
  EXPECT_FALSE(r.has("/nope/x"));
  fs::remove(p);
}

TEST(H5, UncommittedWriterLeavesNoFile) {
  const std::string p = (fs::temp_directory_path() / "millsim_test_fail.h5").string();
  fs::remove(p);
  try {
    H5Writer w(p);
    w.write("/a", std::vector<double>{1.0});
    throw std::runtime_error("simulated failure");
  } catch (const std::runtime_error&) {
  }
  EXPECT_FALSE(fs::exists(p));
  EXPECT_FALSE(fs::exists(p + ".partial"));
}

TEST(H5, ReaderNamesMissingFile) {
  try {
    H5Reader r("/nonexistent/run.h5");
    FAIL();
  } catch (const H5Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/run.h5"), std::string::npos);
  }
}
