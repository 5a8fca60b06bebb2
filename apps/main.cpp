// millsim: coupled DEM - population-balance simulator for batch ball milling.
// Dispatches `millsim <subcommand> ...` to the registered commands (apps/command.hpp).
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>

#include "apps/command.hpp"
#include "apps/io/case.hpp"

namespace millsim::cli {
std::map<std::string, CommandInfo>& command_registry() {
  static std::map<std::string, CommandInfo> reg;
  return reg;
}
}  // namespace millsim::cli

static void usage(std::ostream& os) {
  os << "millsim — coupled DEM / population-balance simulator for batch ball milling\n\n"
        "usage: millsim <command> [options]      millsim <command> --help\n\ncommands:\n";
  for (const auto& [name, info] : millsim::cli::command_registry()) {
    os << "  " << name;
    for (std::size_t i = name.size(); i < 10; ++i) os << ' ';
    os << info.summary << '\n';
  }
  os << "\nCommon options of every command that reads a case: --set KEY=VALUE (repeatable,\n"
        "overrides a case key), --out FILE, --threads N, --quiet. See README.md and\n"
        "docs/case-format.md.\n";
}

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(std::cerr);
    return 2;
  }
  const std::string sub = argv[1];
  if (sub == "--help" || sub == "-h" || sub == "help") {
    usage(std::cout);
    return 0;
  }
  if (sub == "--version") {
    std::cout << "millsim 0.1.0\n";
    return 0;
  }
  auto& reg = millsim::cli::command_registry();
  auto it = reg.find(sub);
  if (it == reg.end()) {
    std::cerr << "millsim: unknown command '" << sub << "'\n\n";
    usage(std::cerr);
    return 2;
  }
  try {
    return it->second.run(argc - 1, argv + 1);
  } catch (const std::exception& e) {
    std::cerr << "millsim " << sub << ": error: " << e.what() << '\n';
    return 1;
  }
}
