#pragma once
// The [pbm] section of a case file -> plain millsim_pbm structs (docs/case/pbm.md lists every
// key, its unit, range and default). Used by `millsim pbm` and, with the rates coming from
// the DEM instead of the case, by `millsim run`. Header-only like the other apps helpers
// (apps/CMakeLists.txt compiles only main.cpp and cmd_*.cpp).
//
// Units: sizes in mm (`*_mm`), times in minutes (`times_min`), rates per minute (`*_per_min`)
// in the file; everything is converted to SI (m, s, 1/s) here. Every error is an
// io::CaseError "FILE: key 'pbm.K': message"; errors found by the library (a b column not
// summing to 1, phi_j out of range, ...) are re-thrown that way, naming the key they came from.
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "apps/io/case.hpp"
#include "pbm/breakage.hpp"
#include "pbm/error.hpp"
#include "pbm/grid.hpp"
#include "pbm/model.hpp"
#include "pbm/rates.hpp"
#include "pbm/solver.hpp"

namespace millsim::app {

struct PbmSetup {
  pbm::SizeGrid grid;            // m, coarse -> fine
  std::vector<double> m0;        // initial mass fractions (sum 1)
  std::vector<double> k;         // 1/s, one per class, as the rate law gave (empty: external)
  Eigen::MatrixXd b;             // N x N, mass-conserving
  pbm::Finest finest = pbm::Finest::Pan;
  std::vector<double> times;     // output times, s, strictly increasing, >= 0
  pbm::SolverOptions options;
  std::string rate_kind;         // "austin" | "table" | "external"
  std::string b_kind;            // "austin_luckie" | "austin_luckie_nonnormalised" | "table"
  std::string b_source;          // the CSV file for a table b read from a file
  // The model with the current rates (k must be set).
  pbm::Model model() const { return pbm::Model(grid, b, k, finest); }
};

namespace detail {

// Runs f(); a pbm::Error it throws becomes io::CaseError naming `key`.
template <class F>
auto pbm_guard(const io::Case& c, const std::string& key, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const pbm::Error& e) {
    c.fail(key, e.what());
  }
}

inline std::string read_text_file(const io::Case& c, const std::string& key, const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) c.fail(key, "cannot open file '" + path + "'");
  std::ostringstream s;
  s << in.rdbuf();
  if (!in.good() && !in.eof()) c.fail(key, "error reading file '" + path + "'");
  return s.str();
}

}  // namespace detail

// Reads the whole [pbm] section. With rates_from_case = false, [pbm.rates] must be absent and
// k is left empty for the caller (DEM-derived rates, millsim run).
inline PbmSetup read_pbm_section(const io::Case& c, bool rates_from_case = true) {
  using io::Range;
  PbmSetup s;
  constexpr double mm = 1e-3, minute = 60.0;

  // ---- size grid: explicit sizes_mm, or top_mm + ratio + classes ----
  if (c.has("pbm.sizes_mm")) {
    for (const char* k : {"pbm.top_mm", "pbm.ratio", "pbm.classes"})
      if (c.has(k)) c.fail(k, "give either pbm.sizes_mm or pbm.top_mm/ratio/classes, not both");
    std::vector<double> x = c.get_doubles("pbm.sizes_mm", Range::positive(), 2, 100000);
    for (double& v : x) v *= mm;
    s.grid = detail::pbm_guard(c, "pbm.sizes_mm", [&] { return pbm::make_grid(x); });
  } else {
    const double top = c.get_double("pbm.top_mm", Range::positive()) * mm;
    const double ratio = c.get_double("pbm.ratio", std::sqrt(2.0), Range::open(1.0, 100.0));
    const auto n = static_cast<std::size_t>(c.get_int("pbm.classes", 2, 100000));
    s.grid = detail::pbm_guard(c, "pbm.classes", [&] { return pbm::make_geometric_grid(top, ratio, n); });
  }
  const std::size_t n = s.grid.size();

  // ---- initial state: feed_class (mono-sized) or m0 (one fraction per class) ----
  if (c.has("pbm.m0")) {
    if (c.has("pbm.feed_class")) c.fail("pbm.feed_class", "give either pbm.m0 or pbm.feed_class, not both");
    s.m0 = c.get_doubles("pbm.m0", Range::closed(0.0, 1.0), n, n);
    double sum = 0.0;
    for (double v : s.m0) sum += v;
    if (!(std::abs(sum - 1.0) <= 1e-6))
      c.fail("pbm.m0", "mass fractions sum to " + std::to_string(sum) + ", must be 1 within 1e-6");
    for (double& v : s.m0) v /= sum;  // exact unit total (a change of at most 1e-6 relative)
  } else {
    const auto fc = c.get_int("pbm.feed_class", 1, 1, static_cast<std::int64_t>(n));
    s.m0.assign(n, 0.0);
    s.m0[static_cast<std::size_t>(fc - 1)] = 1.0;
  }

  // ---- output times ----
  if (c.has("pbm.times_min")) {
    if (c.has("pbm.t_end_min") || c.has("pbm.outputs"))
      c.fail("pbm.times_min", "give either pbm.times_min or pbm.t_end_min/outputs, not both");
    s.times = c.get_doubles("pbm.times_min", Range::nonneg(), 1, 1000000);
    for (std::size_t i = 1; i < s.times.size(); ++i)
      if (!(s.times[i] > s.times[i - 1]))
        c.fail("pbm.times_min", "times must be strictly increasing (element " + std::to_string(i + 1) + ")");
    for (double& t : s.times) t *= minute;
  } else {
    const double t_end = c.get_double("pbm.t_end_min", Range::positive()) * minute;
    const auto outs = c.get_int("pbm.outputs", 60, 1, 1000000);
    for (std::int64_t i = 0; i <= outs; ++i) s.times.push_back(t_end * double(i) / double(outs));
  }

  // ---- finest class and solver ----
  s.finest = c.get_choice("pbm.finest", "pan", {"pan", "sink"}) == "sink" ? pbm::Finest::Sink : pbm::Finest::Pan;
  s.options.rtol = c.get_double("pbm.rtol", s.options.rtol, Range::closed(1e-14, 1e-2));
  s.options.atol = c.get_double("pbm.atol", s.options.atol, Range::closed(0.0, 1e-2));
  s.options.max_steps = static_cast<long>(c.get_int("pbm.max_steps", s.options.max_steps, 1, 1000000000));
  s.options.nonnegative = c.get_bool("pbm.nonnegative", s.options.nonnegative);
  s.options.linear_solver = c.get_choice("pbm.linear_solver", "triangular", {"triangular", "dense"}) == "dense"
                                ? pbm::LinearSolver::Dense
                                : pbm::LinearSolver::Triangular;

  // ---- rates ----
  if (!rates_from_case) {
    if (c.has("pbm.rates")) c.fail("pbm.rates", "this command takes the rates from the DEM; remove [pbm.rates]");
    s.rate_kind = "external";
  } else {
    s.rate_kind = c.get_choice("pbm.rates.kind", {"austin", "table"});
    if (s.rate_kind == "table") {
      std::vector<double> k = c.get_doubles("pbm.rates.k_per_min", Range::nonneg(), n, n);
      for (double& v : k) v /= minute;
      s.k = detail::pbm_guard(c, "pbm.rates.k_per_min", [&] { return pbm::TableRates(k).rates(s.grid); });
    } else {
      pbm::AustinParams p;
      p.a = c.get_double("pbm.rates.a_per_min", Range::nonneg()) / minute;
      p.alpha = c.get_double("pbm.rates.alpha", Range::closed(-10.0, 10.0));
      p.x_ref = c.get_double("pbm.rates.x_ref_mm", 1.0, Range::positive()) * mm;
      if (c.has("pbm.rates.mu_mm")) {
        p.mu = c.get_double("pbm.rates.mu_mm", Range::positive()) * mm;
        p.Lambda = c.get_double("pbm.rates.lambda", Range::closed(0.0, 100.0));
      } else {
        if (c.has("pbm.rates.lambda")) c.fail("pbm.rates.lambda", "needs pbm.rates.mu_mm (the size of the maximum)");
        p.mu = std::numeric_limits<double>::infinity();
      }
      s.k = detail::pbm_guard(c, "pbm.rates.a_per_min", [&] { return pbm::AustinRates(p).rates(s.grid); });
    }
  }

  // ---- breakage distribution ----
  s.b_kind = c.get_choice("pbm.b.kind", {"austin_luckie", "austin_luckie_nonnormalised", "table"});
  if (s.b_kind == "table") {
    const double tol = c.get_double("pbm.b.sum_tol", pbm::kColumnSumTol, Range::closed(0.0, 0.1));
    Eigen::MatrixXd m;
    std::string key;
    if (c.has("pbm.b.file")) {
      if (c.has("pbm.b.matrix")) c.fail("pbm.b.matrix", "give either pbm.b.file or pbm.b.matrix, not both");
      key = "pbm.b.file";
      const std::string path = c.resolve_path(c.get_string(key));
      const std::string text = detail::read_text_file(c, key, path);
      m = detail::pbm_guard(c, key, [&] { return pbm::parse_csv_matrix(text, path); });
      s.b_source = path;
    } else {
      key = "pbm.b.matrix";
      const auto rows = c.get_matrix(key, Range::nonneg());
      if (rows.size() != rows.front().size())
        c.fail(key, "must be square (N x N), got " + std::to_string(rows.size()) + " rows of " +
                        std::to_string(rows.front().size()));
      m.resize(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(rows.size()));
      for (std::size_t i = 0; i < rows.size(); ++i)
        for (std::size_t j = 0; j < rows.size(); ++j) m(Eigen::Index(i), Eigen::Index(j)) = rows[i][j];
    }
    s.b = detail::pbm_guard(c, key, [&] { return pbm::TableBreakage(m, tol).matrix(s.grid); });
  } else {
    const double phi = c.get_double("pbm.b.phi", Range::closed(0.0, 1.0));
    const double gamma = c.get_double("pbm.b.gamma", Range::open_closed(0.0, 100.0));
    const double beta = c.get_double("pbm.b.beta", Range::open_closed(0.0, 100.0));
    if (s.b_kind == "austin_luckie") {
      s.b = detail::pbm_guard(c, "pbm.b.phi", [&] { return pbm::AustinLuckie({phi, gamma, beta}).matrix(s.grid); });
    } else {
      const double delta = c.get_double("pbm.b.delta", Range::closed(-10.0, 10.0));
      s.b = detail::pbm_guard(c, "pbm.b.delta", [&] {
        return pbm::AustinLuckieNonNormalised({phi, gamma, beta, delta}).matrix(s.grid);
      });
    }
  }
  return s;
}

}  // namespace millsim::app
