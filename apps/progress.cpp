// The progress reporter of the long runs (see progress.hpp).
#include "apps/progress.hpp"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "apps/io/h5.hpp"

namespace millsim::app {

namespace {

const char* const kDash = "\u2014";  // "—": not known
ProgressReporter* g_open = nullptr;  // the reporter whose terminal line is open

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// 1.25 M, 830 k, 12.3 G (sep: between the number and the prefix).
std::string si(double v, const char* sep = " ") {
  if (!(v > 0) || !std::isfinite(v)) return v == 0 ? "0" : kDash;
  const std::string s(sep);
  if (v >= 1e9) return fmt("%.3g", v / 1e9) + s + "G";
  if (v >= 1e6) return fmt("%.3g", v / 1e6) + s + "M";
  if (v >= 1e3) return fmt("%.3g", v / 1e3) + s + "k";
  return fmt("%.3g", v);
}

// Simulated seconds with the decimals the total calls for.
std::string sim_time(double t, double total) {
  const char* f = total >= 100 ? "%.0f" : total >= 10 ? "%.1f" : total >= 1 ? "%.2f" : "%.3f";
  return fmt(f, t);
}

std::string rate(const dem::RunProgress& p) {
  const double r = p.particle_steps_per_s();
  return (r > 0 ? si(r) : std::string(kDash)) + " particle-steps/s";
}

// Display columns of UTF-8 text (one a code point).
int columns(const std::string& s) {
  int n = 0;
  for (unsigned char c : s) n += (c & 0xC0) != 0x80;
  return n;
}

// The first `w` columns of UTF-8 text.
std::string cut(const std::string& s, int w) {
  int n = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if ((static_cast<unsigned char>(s[i]) & 0xC0) != 0x80 && n++ == w) return s.substr(0, i);
  }
  return s;
}

bool truthy(const char* v) {
  if (v == nullptr || *v == '\0') return false;
  const std::string s(v);
  return s != "0" && s != "false";
}

}  // namespace

ProgressMode progress_mode(const cli::CommonOptions& opt) {
  if (opt.quiet) return ProgressMode::Off;
  if (truthy(std::getenv("CI"))) return ProgressMode::Log;
  return isatty(STDERR_FILENO) != 0 ? ProgressMode::Terminal : ProgressMode::Log;
}

std::string format_duration(double s) {
  if (!(s >= 0) || !std::isfinite(s)) return kDash;
  const long long n = std::llround(s);
  char b[48];
  if (s < 9.95) std::snprintf(b, sizeof b, "%.1fs", s);
  else if (n < 60) std::snprintf(b, sizeof b, "%llds", n);
  else if (n < 3600) std::snprintf(b, sizeof b, "%lldm%02llds", n / 60, n % 60);
  else std::snprintf(b, sizeof b, "%lldh%02lldm", n / 3600, (n % 3600) / 60);
  return b;
}

double time_left(const dem::RunProgress& p) {
  if (p.phase != dem::RunPhase::Sample) return -1;
  if (p.phase_done) return 0;
  if (!(p.t_done > 0) || !(p.wall > 0)) return -1;
  return std::max(0.0, p.t_total - p.t_done) * p.wall / p.t_done;
}

std::string progress_status(const dem::RunProgress& p) {
  const std::string name = dem::run_phase_name(p.phase);
  if (p.phase == dem::RunPhase::Insert) {
    if (!p.phase_done) return name + "ing particles";
    return name + " done: " + std::to_string(p.particles) + " particles in " + format_duration(p.wall);
  }
  const std::string total = fmt("%g", p.t_total);
  // A phase with a cap that ran past it (the spin-up finishes the steady window it is in).
  const std::string cap = !p.up_to ? ""
                          : p.t_done > p.t_total * (1 + 1e-9) ? " (past its cap of " + total + " s: the window in progress was finished)"
                                                              : " (up to " + total + " s)";
  if (p.phase_done)
    return name + " done: " + sim_time(p.t_done, p.t_total) + " s" + cap +
           ", " + si(static_cast<double>(p.steps), "") + " steps in " + format_duration(p.wall) + ", " + rate(p);
  return name + " " + sim_time(p.t_done, p.t_total) + (p.up_to ? " of up to " : " of ") + total + " s | " + rate(p) +
         " | left " + format_duration(time_left(p));
}

std::string status_record(const dem::RunProgress& p, const std::string& step) {
  char b[512];
  std::snprintf(b, sizeof b,
                "phase=%d done=%d up_to=%d t_done=%.17g t_total=%.17g t_sim=%.17g steps=%lld particles=%lld "
                "wall=%.17g step=",
                static_cast<int>(p.phase), p.phase_done ? 1 : 0, p.up_to ? 1 : 0, p.t_done, p.t_total, p.t_sim,
                static_cast<long long>(p.steps), static_cast<long long>(p.particles), p.wall);
  return b + step + "\n";
}

bool parse_status_record(const std::string& text, dem::RunProgress& p, std::string& step) {
  const std::size_t s = text.find(" step=");
  if (s == std::string::npos) return false;
  int phase = 0, done = 0, up_to = 0;
  long long steps = 0, particles = 0;
  dem::RunProgress q;
  if (std::sscanf(text.c_str(), "phase=%d done=%d up_to=%d t_done=%lf t_total=%lf t_sim=%lf steps=%lld particles=%lld wall=%lf",
                  &phase, &done, &up_to, &q.t_done, &q.t_total, &q.t_sim, &steps, &particles, &q.wall) != 9)
    return false;
  if (phase < 0 || phase > 3) return false;
  q.phase = static_cast<dem::RunPhase>(phase);
  q.phase_done = done != 0;
  q.up_to = up_to != 0;
  q.steps = steps;
  q.particles = particles;
  p = q;
  step = text.substr(s + 6);
  while (!step.empty() && (step.back() == '\n' || step.back() == '\r')) step.pop_back();
  return true;
}

ProgressReporter::Options ProgressReporter::default_options(ProgressMode mode) {
  Options o;
  if (mode == ProgressMode::Terminal) {
    winsize ws{};
    if (ioctl(STDERR_FILENO, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0) o.width = ws.ws_col;
    else if (const char* c = std::getenv("COLUMNS")) o.width = std::max(0, std::atoi(c));
  }
  if (const char* f = std::getenv("MILLSIM_PROGRESS_FILE")) o.status_file = f;
  return o;
}

ProgressReporter::ProgressReporter(std::string prefix, ProgressMode mode, std::FILE* out, Options options)
    : prefix_(std::move(prefix)), mode_(mode), out_(out), opt_(std::move(options)) {}

ProgressReporter::~ProgressReporter() {
  finish();
  if (g_open == this) g_open = nullptr;
}

double ProgressReporter::now() const {
  if (opt_.clock) return opt_.clock();
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

void ProgressReporter::install(dem::RunHooks& hooks) {
  if (!active() && opt_.status_file.empty()) return;
  hooks.progress = [this](const dem::RunProgress& p) { update(p); };
  hooks.message = [this](const std::string& m) { message(step_.empty() ? m : step_ + ": " + m); };
}

bool ProgressReporter::due() const {
  if (mode_ == ProgressMode::Off) return false;
  if (!shown_ || redraw_) return true;
  return now() - last_ >= (mode_ == ProgressMode::Terminal ? opt_.terminal_interval : opt_.log_interval);
}

void ProgressReporter::update(const dem::RunProgress& p) {
  const bool change = !seen_ || p.phase != phase_;
  seen_ = true;
  phase_ = p.phase;
  if (!opt_.status_file.empty()) write_status(p, change || p.phase_done);
  if (mode_ == ProgressMode::Off) return;
  if (!p.phase_done && !change && !due()) return;  // the cheap path of most chunks
  const std::string line = (step_.empty() ? "" : step_ + ": ") + progress_status(p);
  if (p.phase_done) {
    emit(line, true);
  } else if (mode_ == ProgressMode::Terminal) {
    emit(line, false);
  } else if (!shown_ || due()) {
    emit(line, false);
  }
}

void ProgressReporter::show(const std::string& line, bool force) {
  if (mode_ == ProgressMode::Off) return;
  if (force || due()) emit(line, false);
}

void ProgressReporter::emit(const std::string& line, bool keep) {
  std::string text = prefix_ + line;
  shown_ = true;
  redraw_ = false;
  last_ = now();
  if (mode_ == ProgressMode::Terminal) {
    if (opt_.width > 1 && columns(text) > opt_.width - 1) text = cut(text, opt_.width - 1);
    const int w = columns(text);
    // Overwrite the previous line; blanks over what is left of a longer one.
    std::fprintf(out_, "\r%s%s", text.c_str(), std::string(std::max(0, open_width_ - w), ' ').c_str());
    if (keep) {
      std::fputc('\n', out_);
      line_open_ = false;
      open_width_ = 0;
      redraw_ = true;
      if (g_open == this) g_open = nullptr;
    } else {
      line_open_ = true;
      open_width_ = w;
      g_open = this;
    }
  } else {
    std::fprintf(out_, "%s\n", text.c_str());
  }
  std::fflush(out_);
}

void ProgressReporter::message(const std::string& text) {
  if (mode_ == ProgressMode::Off) return;
  emit(text, true);
}

void ProgressReporter::print(const std::string& text) {
  finish();
  std::fprintf(out_, "%s\n", text.c_str());
  std::fflush(out_);
}

void ProgressReporter::finish() {
  if (!line_open_) return;
  std::fputc('\n', out_);
  std::fflush(out_);
  line_open_ = false;
  open_width_ = 0;
  redraw_ = true;
  if (g_open == this) g_open = nullptr;
}

void ProgressReporter::write_status(const dem::RunProgress& p, bool force) {
  const double t = now();
  if (!force && status_written_ && t - last_status_ < 1.0) return;
  status_written_ = true;
  last_status_ = t;
  try {
    io::write_text_atomic(opt_.status_file, status_record(p, step_));
  } catch (const std::exception&) {
    // Progress never stops a run.
  }
}

void end_progress_line() {
  if (g_open != nullptr) g_open->finish();
}

}  // namespace millsim::app
