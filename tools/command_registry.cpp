#include "command_registry.hpp"

namespace lisar::tools {

std::vector<RegisteredCommand>& commandRegistry() {
  static std::vector<RegisteredCommand> registry;
  return registry;
}

Command::Command(std::string name, std::string description, Setup setup) {
  commandRegistry().push_back({std::move(name), std::move(description), std::move(setup)});
}

}  // namespace lisar::tools
