// The bad-input corpus: every file in tests/apps/bad_cases/ is a broken case file that the
// millsim program must refuse. Header lines of each file:
//   # command: <subcommand>            (required)
//   # expect: <text>                   (required, repeatable: each must appear in stderr)
//   # args: <extra arguments>          (optional, e.g. --set pbm.rtol=-1)
//   # case: <path>                     (optional: run on this path instead of the file itself,
//                                        e.g. a file that does not exist)
// The test runs the real program in an empty directory with --out there and checks: exit code
// non-zero, stderr names the file and the key (the expect lines), and no output file of any
// kind is left behind (no .h5, .csv, .partial).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

struct BadCase {
  std::string file, command, args, case_path;
  std::vector<std::string> expects;
};

std::vector<BadCase> load_corpus() {
  std::vector<BadCase> out;
  for (const auto& e : fs::directory_iterator(MILLSIM_BAD_CASES_DIR)) {
    if (!e.is_regular_file()) continue;
    BadCase c;
    c.file = e.path().string();
    c.case_path = c.file;
    std::ifstream in(c.file, std::ios::binary);
    std::string line;
    while (std::getline(in, line) && line.rfind("# ", 0) == 0) {
      auto take = [&](const std::string& tag, std::string& dst) {
        if (line.rfind(tag, 0) == 0) { dst = line.substr(tag.size()); return true; }
        return false;
      };
      std::string v;
      if (take("# command: ", c.command)) continue;
      if (take("# args: ", c.args)) continue;
      if (take("# case: ", c.case_path)) continue;
      if (take("# expect: ", v)) c.expects.push_back(v);
    }
    out.push_back(c);
  }
  std::sort(out.begin(), out.end(), [](const BadCase& a, const BadCase& b) { return a.file < b.file; });
  return out;
}

// Readable test names and parameters in the CTest log (the file, not the struct's bytes).
void PrintTo(const BadCase& c, std::ostream* os) { *os << c.file; }

class BadInput : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadInput, RefusedWithClearErrorAndNoOutput) {
  const BadCase& c = GetParam();
  ASSERT_FALSE(c.command.empty()) << c.file << ": no '# command:' header";
  ASSERT_FALSE(c.expects.empty()) << c.file << ": no '# expect:' header";
  const fs::path dir = fs::temp_directory_path() / ("millsim_bad_" + fs::path(c.file).stem().string() + "_" +
                                                   std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string cmd = "cd '" + dir.string() + "' && CI=true '" MILLSIM_EXE "' " + c.command + " '" +
                          c.case_path + "' --out '" + (dir / "out.h5").string() + "' " + c.args + " 2>&1";
  std::string output;
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::array<char, 4096> buf{};
  std::size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) output.append(buf.data(), n);
  const int status = pclose(p);
  ASSERT_TRUE(WIFEXITED(status)) << "crashed: " << output;
  EXPECT_NE(WEXITSTATUS(status), 0) << c.file << " was accepted:\n" << output;
  for (const auto& e : c.expects) EXPECT_NE(output.find(e), std::string::npos) << "expected '" << e << "' in:\n" << output;
  std::vector<std::string> left;
  for (const auto& f : fs::recursive_directory_iterator(dir)) left.push_back(f.path().filename().string());
  EXPECT_TRUE(left.empty()) << c.file << " left output behind: " << (left.empty() ? "" : left[0]);
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Corpus, BadInput, ::testing::ValuesIn(load_corpus()),
                         [](const ::testing::TestParamInfo<BadCase>& i) {
                           std::string s = fs::path(i.param.file).stem().string();
                           for (char& ch : s) if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return s;
                         });

}  // namespace
