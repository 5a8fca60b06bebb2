// Issue 6, "Faults", with the real program: `millsim dem` on a short quick-drum scene (one
// thread; 2 threads are covered in tests/dem/test_faults.cpp) with a checkpoint every 30 ms of
// wall time (dem.checkpoint.interval_min = 0.0005)
//   - stopped with SIGTERM once its checkpoint is in the sampling phase: exit status 143, a
//     message naming --resume, the checkpoint present, no output file; `--resume` finishes
//     and its spectrum, ledger and times equal the uninterrupted run's bit for bit;
//   - killed with SIGKILL: the checkpoint survives, `--resume` gives the same identity;
//   - a run that finishes removes its checkpoint.
// The uninterrupted run (same case, same --set, same threads) is the independent answer.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "apps/io/h5.hpp"

namespace fs = std::filesystem;
using millsim::io::H5Reader;

namespace {

const fs::path& workdir() {
  static const fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("millsim_faults_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}

std::vector<std::string> base_args(const std::string& out) {
  return {MILLSIM_EXE, "dem", std::string(MILLSIM_SOURCE_DIR) + "/cases/quick/drum.toml", "--out", out,
          "--threads", "1", "--quiet",
          "--set", "dem.species[1].count=40", "--set", "dem.species[2].count=40",
          "--set", "dem.procedure.settle_max_time=0.1", "--set", "dem.procedure.spinup_max_time=0.12",
          "--set", "dem.procedure.steady_window=0.04", "--set", "dem.procedure.sample_time=0.4",
          "--set", "dem.procedure.windows=2", "--set", "dem.checkpoint.interval_min=0.0005"};
}

// `millsim run` (DEM -> k -> PBM) on the quick run scene, shortened the same way: its initial
// DEM run is checkpointed and resumable like `millsim dem`.
std::vector<std::string> run_args(const std::string& out) {
  return {MILLSIM_EXE, "run", std::string(MILLSIM_SOURCE_DIR) + "/cases/coupling/quick_run.toml", "--out", out,
          "--threads", "1", "--quiet", "--no-plots",
          "--set", "dem.species[1].count=60",
          "--set", "dem.procedure.settle_max_time=0.1", "--set", "dem.procedure.spinup_max_time=0.12",
          "--set", "dem.procedure.steady_window=0.04", "--set", "dem.procedure.sample_time=0.4",
          "--set", "dem.procedure.windows=2", "--set", "dem.checkpoint.interval_min=0.0005"};
}

// Starts the program with stdout/stderr to files; returns the pid.
pid_t spawn(std::vector<std::string> args, const fs::path& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

int wait_status(pid_t pid) {
  int st = 0;
  ::waitpid(pid, &st, 0);
  return st;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Phase of the checkpoint now on disk (-1: none yet or unreadable at this instant).
int checkpoint_phase(const fs::path& p) {
  if (!fs::exists(p)) return -1;
  try {
    H5Reader r(p.string());
    return static_cast<int>(r.read_ints("/checkpoint/progress/phase").at(0));
  } catch (const std::exception&) {
    return -1;
  }
}

const fs::path& full_run() {
  static const fs::path out = [] {
    const fs::path o = workdir() / "full.h5";
    const int st = wait_status(spawn(base_args(o.string()), workdir() / "full.log"));
    EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << slurp(workdir() / "full.log");
    return o;
  }();
  return out;
}

// Every dataset of the result's identity, bit for bit.
void expect_same_result(const fs::path& a, const fs::path& b) {
  H5Reader ra(a.string()), rb(b.string());
  for (const char* name : {"/dem/spectrum/impacts", "/dem/spectrum/energy", "/dem/spectrum/contacts",
                           "/dem/spectrum/ed_normal", "/dem/spectrum/ed_tangential",
                           "/dem/spectrum/overflow_impacts", "/dem/spectrum/underflow_impacts",
                           "/dem/spectrum/underflow_energy", "/dem/frequency", "/dem/ledger/wall_work",
                           "/dem/ledger/dissipated_normal_damping", "/dem/ledger/kinetic_end",
                           "/dem/ledger/elastic_end", "/dem/power", "/dem/torque", "/dem/run/t_settled",
                           "/dem/run/t_steady", "/dem/run/t_end", "/dem/spinup/mean_speed"}) {
    const auto va = ra.read_doubles(name), vb = rb.read_doubles(name);
    ASSERT_EQ(va.size(), vb.size()) << name;
    std::size_t diff = 0;
    for (std::size_t i = 0; i < va.size(); ++i) diff += va[i] != vb[i] ? 1 : 0;
    EXPECT_EQ(diff, 0u) << name << ": values that differ";
  }
  EXPECT_EQ(ra.read_ints("/dem/run/steps"), rb.read_ints("/dem/run/steps"));
  EXPECT_EQ(ra.read_ints("/dem/run/logged_contacts"), rb.read_ints("/dem/run/logged_contacts"));
  double impacts = 0;
  for (double v : ra.read_doubles("/dem/spectrum/impacts")) impacts += v;
  EXPECT_GT(impacts, 100.0) << "the comparison should cover a real spectrum";
}

// Starts a run, waits for a checkpoint in the sampling phase (taken at the first of its
// 0.1 s chunks; the 0.4 s sampled leave later chunk boundaries to stop at), sends `sig`.
int interrupt(const std::string& name, int sig, bool run_cmd = false) {
  const fs::path out = workdir() / (name + ".h5");
  const fs::path ck = workdir() / (name + ".ckpt.h5");
  const pid_t pid = spawn(run_cmd ? run_args(out.string()) : base_args(out.string()), workdir() / (name + ".log"));
  const auto t0 = std::chrono::steady_clock::now();
  while (checkpoint_phase(ck) < 2) {
    int st = 0;
    if (::waitpid(pid, &st, WNOHANG) == pid) {
      ADD_FAILURE() << "the run ended before it could be interrupted: " << slurp(workdir() / (name + ".log"));
      return st;
    }
    if (std::chrono::steady_clock::now() - t0 > std::chrono::seconds(60)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ::kill(pid, sig);
  return wait_status(pid);
}

// Removes the scratch directory when the program ends.
struct Cleanup : ::testing::Environment {
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(workdir(), ec);
  }
};
const auto* const kCleanup = ::testing::AddGlobalTestEnvironment(new Cleanup);

}  // namespace

TEST(Faults, FinishedRunRemovesItsCheckpoint) {
  const fs::path& out = full_run();
  EXPECT_TRUE(fs::exists(out));
  EXPECT_FALSE(fs::exists(workdir() / "full.ckpt.h5"));
  EXPECT_FALSE(fs::exists(workdir() / "full.ckpt.h5.partial"));
}

TEST(Faults, SigtermStopsCleanlyAndResumeEqualsUninterrupted) {
  const fs::path& full = full_run();
  const int st = interrupt("term", SIGTERM);
  ASSERT_TRUE(WIFEXITED(st)) << "killed by a signal instead of stopping";
  EXPECT_EQ(WEXITSTATUS(st), 143);
  const std::string log = slurp(workdir() / "term.log");
  EXPECT_NE(log.find("stopped by SIGTERM"), std::string::npos) << log;
  EXPECT_NE(log.find("--resume"), std::string::npos) << log;
  EXPECT_TRUE(fs::exists(workdir() / "term.ckpt.h5"));
  EXPECT_FALSE(fs::exists(workdir() / "term.h5")) << "a stopped run must leave no output file";
  EXPECT_FALSE(fs::exists(workdir() / "term.h5.partial"));

  auto args = base_args((workdir() / "term.h5").string());
  args.push_back("--resume");
  const int st2 = wait_status(spawn(args, workdir() / "term_resume.log"));
  ASSERT_TRUE(WIFEXITED(st2) && WEXITSTATUS(st2) == 0) << slurp(workdir() / "term_resume.log");
  expect_same_result(full, workdir() / "term.h5");
}

TEST(Faults, SigkillThenResumeEqualsUninterrupted) {
  const fs::path& full = full_run();
  const int st = interrupt("kill", SIGKILL);
  ASSERT_TRUE(WIFSIGNALED(st));
  EXPECT_EQ(WTERMSIG(st), SIGKILL);
  EXPECT_FALSE(fs::exists(workdir() / "kill.h5"));
  ASSERT_GE(checkpoint_phase(workdir() / "kill.ckpt.h5"), 0) << "the last complete checkpoint survives";

  auto args = base_args((workdir() / "kill.h5").string());
  args.push_back("--resume");
  const int st2 = wait_status(spawn(args, workdir() / "kill_resume.log"));
  ASSERT_TRUE(WIFEXITED(st2) && WEXITSTATUS(st2) == 0) << slurp(workdir() / "kill_resume.log");
  expect_same_result(full, workdir() / "kill.h5");
}

// millsim run: SIGTERM in the DEM sampling stops cleanly (no output, no CSV), --resume
// finishes, and the result (DEM spectrum, k, PSD history) equals the uninterrupted run's.
TEST(Faults, RunCommandSigtermThenResumeEqualsUninterrupted) {
  const fs::path full = workdir() / "run_full.h5";
  const int st0 = wait_status(spawn(run_args(full.string()), workdir() / "run_full.log"));
  ASSERT_TRUE(WIFEXITED(st0) && WEXITSTATUS(st0) == 0) << slurp(workdir() / "run_full.log");
  EXPECT_FALSE(fs::exists(workdir() / "run_full.ckpt.h5")) << "a finished run removes its checkpoint";
  const int st = interrupt("run_term", SIGTERM, true);
  ASSERT_TRUE(WIFEXITED(st)) << "killed by a signal instead of stopping";
  EXPECT_EQ(WEXITSTATUS(st), 143);
  EXPECT_NE(slurp(workdir() / "run_term.log").find("millsim run: stopped by SIGTERM"), std::string::npos)
      << slurp(workdir() / "run_term.log");
  EXPECT_NE(slurp(workdir() / "run_term.log").find("--resume"), std::string::npos) << slurp(workdir() / "run_term.log");
  EXPECT_FALSE(fs::exists(workdir() / "run_term.h5"));
  EXPECT_FALSE(fs::exists(workdir() / "run_term.csv"));
  auto args = run_args((workdir() / "run_term.h5").string());
  args.push_back("--resume");
  const int st2 = wait_status(spawn(args, workdir() / "run_term_resume.log"));
  ASSERT_TRUE(WIFEXITED(st2) && WEXITSTATUS(st2) == 0) << slurp(workdir() / "run_term_resume.log");
  expect_same_result(full, workdir() / "run_term.h5");
  H5Reader a(full.string()), b((workdir() / "run_term.h5").string());
  for (const char* name : {"/coupling/k", "/pbm/mass"}) EXPECT_EQ(a.read_doubles(name), b.read_doubles(name)) << name;
  EXPECT_TRUE(fs::exists(workdir() / "run_term.csv"));
}

// A resume with another case text is refused (naming the checkpoint), and leaves no output.
TEST(Faults, ResumeWithOtherCaseRefused) {
  const int st = interrupt("other", SIGTERM);
  ASSERT_TRUE(WIFEXITED(st));
  auto args = base_args((workdir() / "other.h5").string());
  args.push_back("--set");
  args.push_back("dem.procedure.sample_time=0.4");
  args.push_back("--resume");
  const int st2 = wait_status(spawn(args, workdir() / "other_resume.log"));
  ASSERT_TRUE(WIFEXITED(st2));
  EXPECT_NE(WEXITSTATUS(st2), 0);
  const std::string log = slurp(workdir() / "other_resume.log");
  EXPECT_NE(log.find("another case text"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(workdir() / "other.h5"));
}

// A numerical fault (here an overlap limit of 0.1 % of the radius, which the settling bed
// exceeds; the blow-up of a too-large time step is tested in tests/dem/test_faults.cpp) exits
// 3 with the step, ids and a hint, writes no output and keeps the last good checkpoint.
TEST(Faults, NumericalFaultExitsWithHint) {
  auto args = base_args((workdir() / "fault.h5").string());
  args.push_back("--set");
  args.push_back("dem.guards.max_overlap_fraction=0.001");
  const int st = wait_status(spawn(args, workdir() / "fault.log"));
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 3);
  const std::string log = slurp(workdir() / "fault.log");
  EXPECT_NE(log.find("numerical fault"), std::string::npos) << log;
  EXPECT_NE(log.find("at step"), std::string::npos) << log;
  EXPECT_NE(log.find("particle"), std::string::npos) << log;
  EXPECT_NE(log.find("dt_rayleigh_fraction <="), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(workdir() / "fault.h5"));
  if (log.find("last good checkpoint is kept") != std::string::npos) {
    EXPECT_GE(checkpoint_phase(workdir() / "fault.ckpt.h5"), 0);
  }
}
