#pragma once
// Subcommands register a setup function at static-initialisation time:
//   static lisar::tools::Command info{"info", "Summarise a point-cloud file", setupInfo};
// setup adds options to the CLI11 subcommand and returns the action run when it is chosen.
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace lisar::tools {

using Action = std::function<int()>;
using Setup = std::function<Action(CLI::App& sub)>;

struct Command {
  Command(std::string name, std::string description, Setup setup);
};

struct RegisteredCommand {
  std::string name, description;
  Setup setup;
};
std::vector<RegisteredCommand>& commandRegistry();

}  // namespace lisar::tools
