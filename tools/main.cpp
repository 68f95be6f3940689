// lisar: LiDAR-to-SAR urban simulation. Thin main: every subcommand lives in tools/cmd_*.cpp.
#include <algorithm>
#include <cstdio>
#include <map>

#include "command_registry.hpp"
#include "lisar/core/error.hpp"
#include "lisar/core/interrupt.hpp"
#include "lisar/core/json_options.hpp"
#include "lisar/core/progress.hpp"

int main(int argc, char** argv) {
  CLI::App app{"lisar " LISAR_VERSION ": LiDAR point clouds to predicted SAR images"};
  app.require_subcommand(1);
  app.set_version_flag("--version", LISAR_VERSION);
  bool quiet = false;
  app.add_flag("-q,--quiet", quiet, "No progress bars");
  auto& registry = lisar::tools::commandRegistry();
  std::sort(registry.begin(), registry.end(),
            [](const auto& a, const auto& b) { return a.name < b.name; });
  std::map<CLI::App*, lisar::tools::Action> actions;
  for (auto& command : registry) {
    CLI::App* sub = app.add_subcommand(command.name, command.description);
    actions[sub] = command.setup(*sub);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  lisar::Progress::setQuiet(quiet);
  lisar::installInterruptCleanup();  // SIGINT/SIGTERM: temporaries removed, exit 130/143
  try {
    for (auto& [sub, action] : actions)
      if (sub->parsed()) return action();
  } catch (const lisar::Error& e) {
    std::fprintf(stderr, "lisar: %s\n", e.what());
    return 1;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "lisar: out of memory\n");
    return 1;
  } catch (const std::exception& e) {  // a library's exception: its text without the prefix
    std::fprintf(stderr, "lisar: %s\n", lisar::jsonErrorText(e).c_str());
    return 1;
  }
  return 1;
}
