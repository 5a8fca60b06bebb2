#pragma once
// Subcommand registry: each apps/cmd_<name>.cpp registers itself with
//   MILLSIM_COMMAND(pbm, "Run a population-balance-only case", cmd_pbm);
// main() dispatches on argv[1]. No central list to edit when a command is added.
#include <functional>
#include <map>
#include <string>

namespace millsim::cli {

struct CommandInfo {
  std::string summary;
  std::function<int(int, char**)> run;
};
std::map<std::string, CommandInfo>& command_registry();

struct CommandRegistrar {
  CommandRegistrar(const std::string& name, const std::string& summary, int (*fn)(int, char**)) {
    command_registry()[name] = CommandInfo{summary, fn};
  }
};

}  // namespace millsim::cli

#define MILLSIM_COMMAND(name, summary, fn) \
  static ::millsim::cli::CommandRegistrar millsim_registrar_##name(#name, summary, fn)
