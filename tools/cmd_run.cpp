// lisar run SCENE.json: the whole chain from one scene file (see lisar/pipeline/pipeline.hpp).
#include <cstdio>
#include <memory>

#include "command_registry.hpp"
#include "lisar/core/error.hpp"
#include "lisar/pipeline/pipeline.hpp"

namespace {

struct Opts {
  std::string scene;
  bool printDefaults = false;
  bool force = false;
};

lisar::tools::Action setup(CLI::App& sub) {
  auto opts = std::make_shared<Opts>();
  sub.add_option("scene", opts->scene, "Scene file (JSON): input, output and each stage's options");
  sub.add_flag("--print-defaults", opts->printDefaults,
               "Print every scene key with its default value and exit");
  sub.add_flag("--force", opts->force, "Redo every stage, even those that are up to date");
  return [opts] {
    if (opts->printDefaults) {
      std::printf("%s\n", lisar::pipeline::defaultScene().dump(2).c_str());
      return 0;
    }
    if (opts->scene.empty()) throw lisar::Error("run: a scene file is needed (see --help)");
    const auto summaries = lisar::pipeline::runSceneFile(opts->scene, {opts->force});
    std::printf("%-10s %-11s %8s  %s\n", "stage", "status", "seconds", "result");
    double total = 0;
    for (const auto& s : summaries) {
      std::printf("%-10s %-11s %8.2f  %s\n", s.name.c_str(), s.status.c_str(), s.seconds,
                  s.note.c_str());
      for (const auto& o : s.outputs) std::printf("%-10s %-11s %8s    -> %s\n", "", "", "", o.c_str());
      total += s.seconds;
    }
    std::printf("%-10s %-11s %8.2f\n", "total", "", total);
    return 0;
  };
}

lisar::tools::Command reg{"run", "Run the whole chain from one JSON scene file", setup};

}  // namespace
