// io::Case: strict case-file reading. Each error must name the file and the key.
#include <gtest/gtest.h>

#include <cmath>

#include "apps/io/case.hpp"

using millsim::io::Case;
using millsim::io::CaseError;
using millsim::io::Range;

namespace {
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const CaseError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Case, TypedGettersAndRanges) {
  auto c = Case::from_string("[pbm]\nrtol = 1e-6\nn = 20\nname = 'x'\nsizes = [3.0, 2, 1]\nflag = true\n", "t.toml");
  EXPECT_DOUBLE_EQ(c.get_double("pbm.rtol", Range::open(0, 1)), 1e-6);
  EXPECT_EQ(c.get_int("pbm.n", 1, 1000), 20);
  EXPECT_EQ(c.get_string("pbm.name"), "x");
  EXPECT_EQ(c.get_doubles("pbm.sizes", Range::positive()).size(), 3u);
  EXPECT_TRUE(c.get_bool("pbm.flag"));
  EXPECT_DOUBLE_EQ(c.get_double("pbm.atol", 1e-12, Range::positive()), 1e-12);
  EXPECT_NO_THROW(c.finish());
}

TEST(Case, OutOfRangeNamesFileKeyAndRange) {
  auto c = Case::from_string("[pbm]\nrtol = -3\n", "cases/t.toml");
  const auto msg = error_of([&] { c.get_double("pbm.rtol", Range::open(0, 1)); });
  EXPECT_NE(msg.find("cases/t.toml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'pbm.rtol'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("(0, 1)"), std::string::npos) << msg;
}

TEST(Case, NanAndInfAreRejected) {
  auto c = Case::from_string("a = nan\nb = inf\nc = [1.0, nan]\n", "t.toml");
  EXPECT_NE(error_of([&] { c.get_double("a"); }).find("finite"), std::string::npos);
  EXPECT_NE(error_of([&] { c.get_double("b"); }).find("finite"), std::string::npos);
  EXPECT_NE(error_of([&] { c.get_doubles("c"); }).find("'c[1]'"), std::string::npos);
}

TEST(Case, WrongTypeIsNamed) {
  auto c = Case::from_string("a = 'three'\nn = 2.5\n", "t.toml");
  EXPECT_NE(error_of([&] { c.get_double("a"); }).find("must be a number"), std::string::npos);
  EXPECT_NE(error_of([&] { c.get_int("n", 0, 10); }).find("must be an integer"), std::string::npos);
}

TEST(Case, MissingRequiredKey) {
  auto c = Case::from_string("[pbm]\n", "t.toml");
  const auto msg = error_of([&] { c.get_double("pbm.rtol"); });
  EXPECT_NE(msg.find("'pbm.rtol': required key is missing"), std::string::npos) << msg;
}

TEST(Case, MisspeltKeyIsAnErrorWithSuggestion) {
  auto c = Case::from_string("[pbm]\nrtoll = 1e-6\n", "t.toml");
  EXPECT_DOUBLE_EQ(c.get_double("pbm.rtol", 1e-8, Range::positive()), 1e-8);
  const auto msg = error_of([&] { c.finish(); });
  EXPECT_NE(msg.find("unknown key 'pbm.rtoll'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("did you mean 'pbm.rtol'"), std::string::npos) << msg;
}

TEST(Case, ArraysOfTables) {
  auto c = Case::from_string("[[s]]\nr = 1.0\n[[s]]\nr = 2.0\nq = 1\n", "t.toml");
  ASSERT_EQ(c.array_size("s"), 2u);
  EXPECT_DOUBLE_EQ(c.get_double("s[1].r"), 2.0);
  EXPECT_DOUBLE_EQ(c.get_double("s[0].r"), 1.0);
  const auto msg = error_of([&] { c.finish(); });
  EXPECT_NE(msg.find("'s[1].q'"), std::string::npos) << msg;
}

TEST(Case, ChoicesListAllowedValues) {
  auto c = Case::from_string("kind = 'austen'\n", "t.toml");
  const auto msg = error_of([&] { c.get_choice("kind", {"austin", "table"}); });
  EXPECT_NE(msg.find("'austin', 'table'"), std::string::npos) << msg;
}

TEST(Case, OverridesReplaceAndAdd) {
  auto c = Case::from_string("[pbm]\nrtol = 1e-6\n[[s]]\nr = 1.0\n", "t.toml",
                             {"pbm.rtol=1e-10", "pbm.kind=austin", "s[0].r = 3", "new.v=[1,2]"});
  EXPECT_DOUBLE_EQ(c.get_double("pbm.rtol"), 1e-10);
  EXPECT_EQ(c.get_string("pbm.kind"), "austin");
  EXPECT_DOUBLE_EQ(c.get_double("s[0].r"), 3.0);
  EXPECT_EQ(c.get_doubles("new.v").size(), 2u);
  EXPECT_NE(c.text().find("# pbm.rtol=1e-10"), std::string::npos);
}

TEST(Case, EmptyGarbageAndSyntaxErrors) {
  EXPECT_NE(error_of([] { Case::from_string("  \n", "e.toml"); }).find("empty"), std::string::npos);
  EXPECT_NE(error_of([] { Case::from_string(std::string("a\0b", 3), "g.toml"); }).find("not a text file"),
            std::string::npos);
  const auto msg = error_of([] { Case::from_string("a = = 3\n", "s.toml"); });
  EXPECT_NE(msg.find("s.toml:1:"), std::string::npos) << msg;
  EXPECT_NE(error_of([] { Case::load("/nonexistent/x.toml"); }).find("not found"), std::string::npos);
}

TEST(Case, MatrixRowsMustMatch) {
  auto c = Case::from_string("m = [[1.0, 2.0], [3.0]]\n", "t.toml");
  EXPECT_NE(error_of([&] { c.get_matrix("m"); }).find("'m[1]'"), std::string::npos);
}

// Found by bench/fuzz/run: toml++ 3.3 asserts on this input in debug builds; in the build
// we ship it must be a clean syntax error with the line and column.
TEST(Case, BacktickKeyFromFuzzer) {
  const auto msg = error_of([] { Case::from_string("a = 1\n[`bm]\nrtol = 1\n", "f.toml"); });
  EXPECT_NE(msg.find("f.toml:2:2: TOML syntax error"), std::string::npos) << msg;
}

// Found by bench/fuzz/run: toml++ 3.3 has undefined behaviour for some non-ASCII characters
// wherever its lexer tests for whitespace; case files must therefore be ASCII.
TEST(Case, NonAsciiIsRejectedFromFuzzer) {
  for (const char* t : {"a \xEF\xBB\xBD\n#sp", "ap=9II'I9m\xC6\x9Dm\n", "\"\"\"a = 1\\\n =\"1\\\n\xEF\xBB\xB9H",
                        "name = \"Glas \xC3\xA4\"\n"}) {
    const auto msg = error_of([&] { Case::from_string(t, "f.toml"); });
    EXPECT_NE(msg.find(": non-ASCII character"), std::string::npos) << msg;
  }
  // A leading byte-order mark is fine, and \u escapes carry any character.
  auto c = Case::from_string("\xEF\xBB\xBFname = \"Glas \\u00e4\"\n", "u.toml");
  EXPECT_EQ(c.get_string("name"), "Glas \xC3\xA4");
}
