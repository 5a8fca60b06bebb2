// io::Case — strict, typed access to TOML case files (see case.hpp).
#include "apps/io/case.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <toml++/toml.h>

namespace millsim::io {

namespace {

// One step of a dotted key: a table member name, or an array index.
struct Step {
  std::string name;  // empty for an index step
  std::size_t index = 0;
  bool is_index = false;
};

std::vector<Step> split_key(std::string_view key) {
  std::vector<Step> steps;
  std::size_t i = 0;
  while (i < key.size()) {
    if (key[i] == '.') {
      ++i;
      continue;
    }
    if (key[i] == '[') {
      const auto close = key.find(']', i);
      if (close == std::string_view::npos) throw CaseError("malformed key '" + std::string(key) + "'");
      Step s;
      s.is_index = true;
      s.index = std::stoul(std::string(key.substr(i + 1, close - i - 1)));
      steps.push_back(s);
      i = close + 1;
      continue;
    }
    std::size_t j = i;
    while (j < key.size() && key[j] != '.' && key[j] != '[') ++j;
    Step s;
    s.name = std::string(key.substr(i, j - i));
    steps.push_back(s);
    i = j;
  }
  if (steps.empty()) throw CaseError("empty key");
  return steps;
}

std::string format_double(double v) {
  std::ostringstream os;
  os.precision(12);
  os << v;
  return os.str();
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

const char* type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    default: return "a date/time";
  }
}

// Collect the dotted paths of all leaves (values, arrays of values). Arrays of tables are
// recursed with [i].
void collect_leaves(const toml::node& n, const std::string& prefix, std::vector<std::string>& out) {
  if (const auto* t = n.as_table()) {
    if (t->empty() && !prefix.empty()) out.push_back(prefix);
    for (const auto& [k, v] : *t)
      collect_leaves(v, prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str()), out);
    return;
  }
  if (const auto* a = n.as_array()) {
    const bool tables = !a->empty() && std::all_of(a->begin(), a->end(), [](const toml::node& e) { return e.is_table(); });
    if (tables) {
      for (std::size_t i = 0; i < a->size(); ++i) collect_leaves(*a->get(i), prefix + "[" + std::to_string(i) + "]", out);
      return;
    }
  }
  out.push_back(prefix);
}

bool covered(const std::string& leaf, const std::set<std::string>& used) {
  // A leaf is covered if it, or a table/array above it, was read or ignored.
  for (std::size_t len = leaf.size();; ) {
    if (used.count(leaf.substr(0, len))) return true;
    const auto cut = leaf.find_last_of(".[", len - 1);
    if (cut == std::string::npos || cut == 0) return false;
    len = cut;
  }
}

std::string canonical(std::string_view key) {
  std::string s;
  for (const auto& st : split_key(key)) {
    if (st.is_index) {
      s.push_back('[');
      s.append(std::to_string(st.index));
      s.push_back(']');
    } else {
      if (!s.empty()) s.push_back('.');
      s.append(st.name);
    }
  }
  return s;
}

// Case files must be ASCII (a leading UTF-8 byte-order mark is allowed; strings can carry any
// character as a \uXXXX escape). Reason: toml++ 3.3 reaches __builtin_unreachable (undefined
// behaviour) in is_non_ascii_horizontal_whitespace() for several ranges of non-ASCII code
// points (U+00A1-U+0499 among them) wherever its lexer tests for whitespace — found by
// bench/fuzz/run, in places that a pre-scan of strings and comments cannot predict reliably.
// Returns the 1-based line of the first non-ASCII byte, or 0.
std::size_t first_non_ascii_line(const std::string& t) {
  std::size_t line = 1;
  const std::size_t start = t.rfind("\xEF\xBB\xBF", 0) == 0 ? 3 : 0;
  for (std::size_t i = start; i < t.size(); ++i) {
    if (t[i] == '\n') ++line;
    if (static_cast<unsigned char>(t[i]) >= 0x80) return line;
  }
  return 0;
}

}  // namespace

bool Range::contains(double v) const {
  if (!std::isfinite(v)) return false;
  if (lo_open ? !(v > lo) : !(v >= lo)) return false;
  if (hi_open ? !(v < hi) : !(v <= hi)) return false;
  return true;
}

std::string Range::describe() const {
  auto b = [](double x) {
    if (std::isinf(x)) return std::string(x < 0 ? "-inf" : "inf");
    return format_double(x);
  };
  return std::string(lo_open || std::isinf(lo) ? "(" : "[") + b(lo) + ", " + b(hi) +
         (hi_open || std::isinf(hi) ? ")" : "]");
}

Case::Case() : table_(new toml::table) {}
Case::Case(Case&& o) noexcept
    : path_(std::move(o.path_)), original_text_(std::move(o.original_text_)),
      overrides_(std::move(o.overrides_)), table_(o.table_), used_(std::move(o.used_)), known_(std::move(o.known_)) {
  o.table_ = nullptr;
}
Case& Case::operator=(Case&& o) noexcept {
  if (this != &o) {
    delete table_;
    path_ = std::move(o.path_);
    original_text_ = std::move(o.original_text_);
    overrides_ = std::move(o.overrides_);
    table_ = o.table_;
    o.table_ = nullptr;
    used_ = std::move(o.used_);
    known_ = std::move(o.known_);
  }
  return *this;
}
Case::~Case() { delete table_; }

Case Case::load(const std::string& path, const std::vector<std::string>& overrides) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw CaseError(path + ": case file not found");
  if (std::filesystem::is_directory(path, ec)) throw CaseError(path + ": is a directory, not a case file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CaseError(path + ": cannot open case file");
  std::stringstream ss;
  ss << in.rdbuf();
  return from_string(ss.str(), path, overrides);
}

Case Case::from_string(const std::string& text, const std::string& name,
                       const std::vector<std::string>& overrides) {
  Case c;
  c.path_ = name;
  c.original_text_ = text;
  if (text.find_first_not_of(" \t\r\n") == std::string::npos)
    throw CaseError(name + ": case file is empty");
  if (text.find('\0') != std::string::npos)
    throw CaseError(name + ": not a text file (contains NUL bytes)");
  if (const std::size_t bad = first_non_ascii_line(text))
    throw CaseError(name + ":" + std::to_string(bad) +
                    ": non-ASCII character: case files must be ASCII (write other characters in strings as \\uXXXX escapes)");
  try {
    *c.table_ = toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    const auto& src = e.source();
    throw CaseError(name + ":" + std::to_string(src.begin.line) + ":" + std::to_string(src.begin.column) +
                    ": TOML syntax error: " + std::string(e.description()));
  }
  for (const auto& ov : overrides) c.apply_override(ov);
  return c;
}

void Case::apply_override(const std::string& ov) {
  const auto eq = ov.find('=');
  if (eq == std::string::npos || eq == 0)
    throw CaseError(path_ + ": --set '" + ov + "': expected KEY=VALUE");
  std::string key = ov.substr(0, eq), value = ov.substr(eq + 1);
  auto trim = [](std::string& s) {
    s.erase(0, s.find_first_not_of(" \t"));
    s.erase(s.find_last_not_of(" \t") + 1);
  };
  trim(key);
  trim(value);
  toml::table parsed;
  try {
    const std::string as_toml = "v = " + value;
    if (first_non_ascii_line(as_toml))
      throw CaseError(path_ + ": --set '" + ov + "': non-ASCII character (write it as a \\uXXXX escape in a quoted string)");
    parsed = toml::parse(as_toml);
  } catch (const toml::parse_error&) {
    // A bare word: take it as a string.
    std::string esc;
    for (char ch : value) {
      if (ch == '"' || ch == '\\') esc += '\\';
      esc += ch;
    }
    try {
      parsed = toml::parse("v = \"" + esc + "\"");
    } catch (const toml::parse_error& e) {
      throw CaseError(path_ + ": --set '" + ov + "': cannot parse value: " + std::string(e.description()));
    }
  }
  toml::node* newval = parsed.get("v");
  std::vector<Step> steps;
  try {
    steps = split_key(key);
  } catch (const std::exception&) {
    throw CaseError(path_ + ": --set '" + ov + "': malformed key");
  }
  toml::node* cur = table_;
  for (std::size_t i = 0; i + 1 < steps.size(); ++i) {
    const Step& s = steps[i];
    if (s.is_index) {
      auto* arr = cur->as_array();
      if (!arr || s.index >= arr->size())
        throw CaseError(path_ + ": --set '" + ov + "': no array element " + std::to_string(s.index));
      cur = arr->get(s.index);
    } else {
      auto* tbl = cur->as_table();
      if (!tbl) throw CaseError(path_ + ": --set '" + ov + "': '" + s.name + "' is not inside a table");
      if (!tbl->contains(s.name)) tbl->insert(s.name, toml::table{});
      cur = tbl->get(s.name);
    }
  }
  const Step& last = steps.back();
  if (last.is_index) {
    auto* arr = cur->as_array();
    if (!arr || last.index >= arr->size())
      throw CaseError(path_ + ": --set '" + ov + "': no array element " + std::to_string(last.index));
    arr->replace(arr->begin() + static_cast<std::ptrdiff_t>(last.index), *newval);
  } else {
    auto* tbl = cur->as_table();
    if (!tbl) throw CaseError(path_ + ": --set '" + ov + "': parent of '" + last.name + "' is not a table");
    tbl->insert_or_assign(last.name, *newval);
  }
  overrides_.push_back(key + "=" + value);
}

std::string Case::text() const {
  std::string s = original_text_;
  if (!overrides_.empty()) {
    if (!s.empty() && s.back() != '\n') s += '\n';
    s += "\n# --- command-line overrides applied (millsim --set) ---\n";
    for (const auto& o : overrides_) s += "# " + o + "\n";
  }
  return s;
}

const toml::node* Case::find(std::string_view key) const {
  const toml::node* cur = table_;
  for (const auto& s : split_key(key)) {
    if (!cur) return nullptr;
    if (s.is_index) {
      const auto* arr = cur->as_array();
      cur = (arr && s.index < arr->size()) ? arr->get(s.index) : nullptr;
    } else {
      const auto* tbl = cur->as_table();
      cur = tbl ? tbl->get(s.name) : nullptr;
    }
  }
  return cur;
}

void Case::mark(std::string_view key) const {
  const auto c = canonical(key);
  used_.insert(c);
  known_.insert(c);
}

const toml::node& Case::require(std::string_view key) const {
  known_.insert(canonical(key));
  const toml::node* n = find(key);
  if (!n) fail(key, "required key is missing");
  mark(key);
  return *n;
}

void Case::fail(std::string_view key, const std::string& msg) const {
  throw CaseError(path_ + ": key '" + canonical(key) + "': " + msg);
}

bool Case::has(std::string_view key) const {
  known_.insert(canonical(key));
  return find(key) != nullptr;
}

std::size_t Case::array_size(std::string_view key) const {
  known_.insert(canonical(key));
  const toml::node* n = find(key);
  if (!n) return 0;
  if (!n->is_array()) fail(key, std::string("must be an array, got ") + type_name(*n));
  return n->as_array()->size();
}

std::vector<std::string> Case::table_keys(std::string_view key) const {
  const toml::node* n = key.empty() ? table_ : find(key);
  std::vector<std::string> out;
  if (!n) return out;
  if (!n->is_table()) fail(key, std::string("must be a table, got ") + type_name(*n));
  for (const auto& [k, v] : *n->as_table()) out.emplace_back(k.str());
  std::sort(out.begin(), out.end());
  return out;
}

static double node_number(const Case& c, std::string_view key, const toml::node& n) {
  if (const auto* i = n.as_integer()) return static_cast<double>(i->get());
  if (const auto* f = n.as_floating_point()) return f->get();
  c.fail(key, std::string("must be a number, got ") + type_name(n));
}

double Case::get_double(std::string_view key, Range r) const {
  const double v = node_number(*this, key, require(key));
  if (!std::isfinite(v)) fail(key, "must be a finite number, got " + format_double(v));
  if (!r.contains(v)) fail(key, "must be in " + r.describe() + ", got " + format_double(v));
  return v;
}
double Case::get_double(std::string_view key, double def, Range r) const {
  known_.insert(canonical(key));
  return find(key) ? get_double(key, r) : def;
}

std::int64_t Case::get_int(std::string_view key, std::int64_t lo, std::int64_t hi) const {
  const toml::node& n = require(key);
  const auto* i = n.as_integer();
  if (!i) fail(key, std::string("must be an integer, got ") + type_name(n));
  const std::int64_t v = i->get();
  if (v < lo || v > hi)
    fail(key, "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(v));
  return v;
}
std::int64_t Case::get_int(std::string_view key, std::int64_t def, std::int64_t lo, std::int64_t hi) const {
  known_.insert(canonical(key));
  return find(key) ? get_int(key, lo, hi) : def;
}

bool Case::get_bool(std::string_view key) const {
  const toml::node& n = require(key);
  const auto* b = n.as_boolean();
  if (!b) fail(key, std::string("must be true or false, got ") + type_name(n));
  return b->get();
}
bool Case::get_bool(std::string_view key, bool def) const {
  known_.insert(canonical(key));
  return find(key) ? get_bool(key) : def;
}

std::string Case::get_string(std::string_view key) const {
  const toml::node& n = require(key);
  const auto* s = n.as_string();
  if (!s) fail(key, std::string("must be a string, got ") + type_name(n));
  return s->get();
}
std::string Case::get_string(std::string_view key, const std::string& def) const {
  known_.insert(canonical(key));
  return find(key) ? get_string(key) : def;
}

static std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + ("'" + v[i] + "'");
  return s;
}

std::string Case::get_choice(std::string_view key, const std::vector<std::string>& allowed) const {
  const std::string v = get_string(key);
  if (std::find(allowed.begin(), allowed.end(), v) == allowed.end())
    fail(key, "unknown value '" + v + "'; allowed: " + join(allowed));
  return v;
}
std::string Case::get_choice(std::string_view key, const std::string& def,
                             const std::vector<std::string>& allowed) const {
  known_.insert(canonical(key));
  return find(key) ? get_choice(key, allowed) : def;
}

std::vector<double> Case::get_doubles(std::string_view key, Range r, std::size_t min_size,
                                      std::size_t max_size) const {
  const toml::node& n = require(key);
  const auto* a = n.as_array();
  if (!a) fail(key, std::string("must be an array of numbers, got ") + type_name(n));
  if (a->size() < min_size || a->size() > max_size) {
    std::string want = max_size == std::numeric_limits<std::size_t>::max()
                           ? "at least " + std::to_string(min_size)
                           : (min_size == max_size ? std::to_string(min_size)
                                                   : std::to_string(min_size) + " to " + std::to_string(max_size));
    fail(key, "must have " + want + " elements, got " + std::to_string(a->size()));
  }
  std::vector<double> out;
  out.reserve(a->size());
  for (std::size_t i = 0; i < a->size(); ++i) {
    const std::string ek = canonical(key) + "[" + std::to_string(i) + "]";
    const double v = node_number(*this, ek, *a->get(i));
    if (!std::isfinite(v)) fail(ek, "must be a finite number, got " + format_double(v));
    if (!r.contains(v)) fail(ek, "must be in " + r.describe() + ", got " + format_double(v));
    out.push_back(v);
  }
  return out;
}

std::vector<std::string> Case::get_strings(std::string_view key) const {
  const toml::node& n = require(key);
  const auto* a = n.as_array();
  if (!a) fail(key, std::string("must be an array of strings, got ") + type_name(n));
  std::vector<std::string> out;
  for (std::size_t i = 0; i < a->size(); ++i) {
    const auto* s = a->get(i)->as_string();
    if (!s) fail(canonical(key) + "[" + std::to_string(i) + "]", std::string("must be a string, got ") + type_name(*a->get(i)));
    out.push_back(s->get());
  }
  return out;
}

std::vector<std::vector<double>> Case::get_matrix(std::string_view key, Range r) const {
  const std::size_t rows = array_size(key);
  if (rows == 0) fail(key, "must be a non-empty array of arrays of numbers");
  std::vector<std::vector<double>> m;
  for (std::size_t i = 0; i < rows; ++i) {
    const std::string rk = canonical(key) + "[" + std::to_string(i) + "]";
    m.push_back(get_doubles(rk, r, 1));
    if (m.back().size() != m.front().size())
      fail(rk, "row has " + std::to_string(m.back().size()) + " elements, the first row " +
                   std::to_string(m.front().size()));
  }
  mark(key);
  return m;
}

void Case::ignore(std::string_view key) const { mark(key); }

void Case::finish() const {
  std::vector<std::string> leaves;
  collect_leaves(*table_, "", leaves);
  for (const auto& leaf : leaves) {
    if (leaf.empty() || covered(leaf, used_)) continue;
    std::string best;
    std::size_t best_d = 4;
    for (const auto& k : known_) {
      const std::size_t d = edit_distance(leaf, k);
      if (d < best_d) {
        best_d = d;
        best = k;
      }
    }
    std::string msg = path_ + ": unknown key '" + leaf + "'";
    if (!best.empty()) msg += "; did you mean '" + best + "'?";
    else msg += " (not used by this command; see docs/case-format.md)";
    throw CaseError(msg);
  }
}

std::string Case::resolve_path(const std::string& p) const {
  std::filesystem::path fp(p);
  if (fp.is_absolute()) return p;
  return (std::filesystem::path(path_).parent_path() / fp).lexically_normal().string();
}

}  // namespace millsim::io
