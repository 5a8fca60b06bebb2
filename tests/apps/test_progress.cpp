// The progress reporter of the long runs (apps/progress.hpp, issue 28): the rendering of a
// terminal line (rewritten with \r) and of a log (plain lines), the rate limiting by wall
// time (a fake clock), and the time-left arithmetic against hand-computed values.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "apps/progress.hpp"

namespace {
using millsim::app::ProgressMode;
using millsim::app::ProgressReporter;
using millsim::dem::RunPhase;
using millsim::dem::RunProgress;
const std::string kDash = "\u2014";

// A reporter writing to memory, on a clock the test sets.
struct Capture {
  char* buf = nullptr;
  std::size_t len = 0;
  std::FILE* f = open_memstream(&buf, &len);
  double t = 0;
  ProgressReporter::Options options(double width = 0) {
    ProgressReporter::Options o;
    o.clock = [this]() { return t; };
    o.width = static_cast<int>(width);
    return o;
  }
  std::string text() {
    std::fflush(f);
    return std::string(buf, len);
  }
  ~Capture() {
    std::fclose(f);
    std::free(buf);
  }
};

RunProgress sample(double t_done, double wall, double t_total = 10) {
  RunProgress p;
  p.phase = RunPhase::Sample;
  p.t_done = t_done;
  p.t_total = t_total;
  p.wall = wall;
  p.particles = 1000;
  p.steps = static_cast<std::int64_t>(t_done * 1e4);  // dt = 1e-4 s
  return p;
}

std::size_t count(const std::string& s, char c) {
  std::size_t n = 0;
  for (char x : s) n += x == c;
  return n;
}

TEST(Progress, FormatsDurations) {
  using millsim::app::format_duration;
  EXPECT_EQ(format_duration(-1), kDash);
  EXPECT_EQ(format_duration(0.04), "0.0s");
  EXPECT_EQ(format_duration(4.24), "4.2s");
  EXPECT_EQ(format_duration(42.4), "42s");
  EXPECT_EQ(format_duration(185), "3m05s");
  EXPECT_EQ(format_duration(3720), "1h02m");
}

// Hand-computed: 2.5 s of 10 s sampled in 50 s of wall time: 0.05 simulated s per wall s, so
// the 7.5 s left take 150 s = 2m30s; 2.5e4 steps x 1000 particles / 50 s = 500 k particle-steps/s.
TEST(Progress, TimeLeftOfTheSamplePhase) {
  const RunProgress p = sample(2.5, 50);
  EXPECT_DOUBLE_EQ(millsim::app::time_left(p), 150.0);
  EXPECT_EQ(millsim::app::progress_status(p), "sample 2.5 of 10 s | 500 k particle-steps/s | left 2m30s");
  // Nothing sampled yet, or not the sample phase: not known.
  EXPECT_LT(millsim::app::time_left(sample(0, 0.3)), 0);
  EXPECT_EQ(millsim::app::progress_status(sample(0, 0)), "sample 0.0 of 10 s | " + kDash + " particle-steps/s | left " + kDash);
  RunProgress s = sample(0.21, 4.2, 0.5);
  s.phase = RunPhase::Spinup;
  s.up_to = true;
  EXPECT_LT(millsim::app::time_left(s), 0);
  EXPECT_EQ(millsim::app::progress_status(s), "spin-up 0.210 of up to 0.5 s | 500 k particle-steps/s | left " + kDash);
  // A spin-up that ran past its cap to finish its steady window says so.
  RunProgress c = sample(0.5, 10, 0.2);
  c.phase = RunPhase::Spinup;
  c.up_to = true;
  c.phase_done = true;
  EXPECT_EQ(millsim::app::progress_status(c).rfind(
                "spin-up done: 0.500 s (past its cap of 0.2 s: the window in progress was finished), ", 0), 0u)
      << millsim::app::progress_status(c);
  RunProgress d = sample(10, 200);
  d.phase_done = true;
  EXPECT_EQ(millsim::app::time_left(d), 0);
  EXPECT_EQ(millsim::app::progress_status(d), "sample done: 10.0 s, 100k steps in 3m20s, 500 k particle-steps/s");
}

TEST(Progress, TerminalRewritesOneLineAboutOnceASecond) {
  Capture c;
  {
    ProgressReporter r("millsim k: ", ProgressMode::Terminal, c.f, c.options());
    r.update(sample(0.5, 10));  // first: drawn
    c.t = 0.5;
    r.update(sample(0.7, 10.5));  // within the second: not drawn
    c.t = 0.99;
    r.update(sample(0.8, 11));
    EXPECT_EQ(c.text(), "\rmillsim k: sample 0.5 of 10 s | 500 k particle-steps/s | left 3m10s");
    c.t = 1.0;
    r.update(sample(1.0, 20));  // a second later: rewritten in place, shorter (blanks over the rest)
    EXPECT_EQ(count(c.text(), '\r'), 2u);
    EXPECT_EQ(count(c.text(), '\n'), 0u);
    // "left 3m10s" -> "left 3m00s": same length, no blanks.
    EXPECT_EQ(c.text().substr(c.text().rfind('\r')), "\rmillsim k: sample 1.0 of 10 s | 500 k particle-steps/s | left 3m00s");
    c.t = 1.5;
    r.update(sample(1.02, 20.1));  // rate-limited again
    EXPECT_EQ(count(c.text(), '\r'), 2u);
    // A message: a line of its own over the status line; the next update draws at once.
    r.message("steady at t = 1 s");
    c.t = 1.6;
    r.update(sample(1.1, 22));
    EXPECT_EQ(count(c.text(), '\r'), 4u);
    const std::string shown = "millsim k: sample 1.0 of 10 s | 500 k particle-steps/s | left 3m00s";
    const std::string msg = "millsim k: steady at t = 1 s";
    EXPECT_NE(c.text().find("\r" + msg + std::string(shown.size() - msg.size(), ' ') + "\n\rmillsim k: sample 1.1"),
              std::string::npos)
        << c.text();
  }
  // The destructor ends the open line.
  EXPECT_EQ(c.text().back(), '\n');
}

TEST(Progress, TerminalDrawsAPhaseChangeAtOnceAndKeepsThePhaseEnd) {
  Capture c;
  ProgressReporter r("", ProgressMode::Terminal, c.f, c.options());
  RunProgress s = sample(0.1, 1, 0.5);
  s.phase = RunPhase::Settle;
  s.up_to = true;
  r.update(s);
  c.t = 0.2;
  s.t_done = 0.3;
  s.phase_done = true;
  r.update(s);  // the end of a phase: drawn at once, as a line of its own
  c.t = 0.3;
  r.update(sample(0, 0));  // a new phase: drawn at once
  const std::string out = c.text();
  EXPECT_EQ(count(out, '\r'), 3u) << out;
  EXPECT_EQ(count(out, '\n'), 1u) << out;
  EXPECT_NE(out.find("settle done: 0.300 s (up to 0.5 s)"), std::string::npos) << out;
  EXPECT_EQ(out.substr(out.rfind('\n') + 1, 8), "\rsample ");
  r.finish();
  EXPECT_EQ(c.text().back(), '\n');
}

TEST(Progress, TerminalLineIsCutToTheWidth) {
  Capture c;
  ProgressReporter r("millsim k: ", ProgressMode::Terminal, c.f, c.options(41));
  r.update(sample(0, 0));  // cut to 40 columns; "—" is 3 bytes, 1 column
  EXPECT_EQ(c.text(), "\rmillsim k: sample 0.0 of 10 s | " + kDash + " partic");
}

TEST(Progress, LogPrintsPlainLinesEvery30Seconds) {
  Capture c;
  ProgressReporter r("millsim k: ", ProgressMode::Log, c.f, c.options());
  for (int i = 0; i <= 650; ++i) {  // 65 s in 0.1 s chunks, 0.01 simulated s each
    c.t = 0.1 * i;
    r.update(sample(0.01 * i, c.t, 10));
  }
  std::string out = c.text();
  EXPECT_EQ(count(out, '\r'), 0u);
  ASSERT_EQ(count(out, '\n'), 3u) << out;  // at 0 s, 30 s, 60 s
  EXPECT_EQ(out.substr(0, out.find('\n')),
            "millsim k: sample 0.0 of 10 s | " + kDash + " particle-steps/s | left " + kDash);
  // At 30 s: 3 s of 10 sampled at 0.1 simulated s per wall s: 70 s left.
  EXPECT_NE(out.find("millsim k: sample 3.0 of 10 s | 1 M particle-steps/s | left 1m10s\n"), std::string::npos) << out;
  EXPECT_NE(out.find("millsim k: sample 6.0 of 10 s | 1 M particle-steps/s | left 40s\n"), std::string::npos) << out;
  // The end of the phase and a message: printed at once.
  RunProgress d = sample(10, 100);
  d.phase_done = true;
  c.t = 61;
  r.update(d);
  r.message("done");
  out = c.text();
  EXPECT_EQ(count(out, '\n'), 5u);
  EXPECT_NE(out.find("millsim k: sample done: 10.0 s, 100k steps in 1m40s, 1 M particle-steps/s\nmillsim k: done\n"),
            std::string::npos)
      << out;
}

TEST(Progress, OuterStepBeforeThePhase) {
  Capture c;
  ProgressReporter r("millsim run: ", ProgressMode::Log, c.f, c.options());
  r.set_step("refresh 1/3 at 10 min");
  r.update(sample(2.5, 50));
  EXPECT_EQ(c.text(), "millsim run: refresh 1/3 at 10 min: sample 2.5 of 10 s | 500 k particle-steps/s | left 2m30s\n");
}

TEST(Progress, OffPrintsNothingAndInstallsNoHooks) {
  Capture c;
  ProgressReporter r("millsim k: ", ProgressMode::Off, c.f, c.options());
  millsim::dem::RunHooks h;
  r.install(h);
  EXPECT_FALSE(h.progress);
  EXPECT_FALSE(h.message);
  r.update(sample(1, 1));
  r.message("x");
  r.finish();
  EXPECT_EQ(c.text(), "");
  r.print("an error");  // shown even when Off
  EXPECT_EQ(c.text(), "an error\n");
}

TEST(Progress, StatusRecordRoundTrip) {
  RunProgress p = sample(2.5, 50.25);
  p.phase = RunPhase::Spinup;
  p.up_to = true;
  p.t_sim = 3.125;
  const std::string rec = millsim::app::status_record(p, "initial DEM");
  RunProgress q;
  std::string step;
  ASSERT_TRUE(millsim::app::parse_status_record(rec, q, step)) << rec;
  EXPECT_EQ(step, "initial DEM");
  EXPECT_EQ(q.phase, RunPhase::Spinup);
  EXPECT_TRUE(q.up_to);
  EXPECT_FALSE(q.phase_done);
  EXPECT_EQ(q.t_done, p.t_done);
  EXPECT_EQ(q.t_total, p.t_total);
  EXPECT_EQ(q.t_sim, p.t_sim);
  EXPECT_EQ(q.wall, p.wall);
  EXPECT_EQ(q.steps, p.steps);
  EXPECT_EQ(q.particles, p.particles);
  EXPECT_FALSE(millsim::app::parse_status_record("phase=1 done", q, step));
}

}  // namespace
