// libFuzzer target for the case-file layer: arbitrary bytes as a case file, and as a
// command-line override. Any exception other than io::CaseError, any crash, leak or UB
// (ASan/UBSan) is a finding. Built and run by bench/fuzz/run (not part of CI).
#include <cstddef>
#include <cstdint>
#include <string>

#include "apps/io/case.hpp"

using millsim::io::Case;
using millsim::io::CaseError;
using millsim::io::Range;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> overrides;
  // The first line, if it starts with "#set ", is also applied as an override.
  if (text.rfind("#set ", 0) == 0) {
    const auto nl = text.find('\n');
    overrides.push_back(text.substr(5, nl == std::string::npos ? std::string::npos : nl - 5));
  }
  try {
    Case c = Case::from_string(text, "fuzz.toml", overrides);
    (void)c.text();
    // Walk a few typical keys with every getter kind; each may throw CaseError only.
    const char* keys[] = {"pbm.rtol", "pbm.sizes", "pbm.b.kind", "dem.species[0].radius",
                          "dem.mill.speed_rpm", "a", "a.b", "a[0]", "x[1].y"};
    for (const char* k : keys) {
      try { (void)c.get_double(k, Range::positive()); } catch (const CaseError&) {}
      try { (void)c.get_int(k, 0, 100); } catch (const CaseError&) {}
      try { (void)c.get_string(k); } catch (const CaseError&) {}
      try { (void)c.get_doubles(k, Range::any(), 0); } catch (const CaseError&) {}
      try { (void)c.get_matrix(k); } catch (const CaseError&) {}
      try { (void)c.array_size(k); } catch (const CaseError&) {}
      try { (void)c.table_keys(k); } catch (const CaseError&) {}
    }
    try { c.finish(); } catch (const CaseError&) {}
  } catch (const CaseError&) {
  }
  return 0;
}
