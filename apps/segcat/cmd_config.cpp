// `segcat config`: every parameter with its value (defaults, or as loaded with --config) as JSON;
// `--ranges`: every parameter's valid range.
#include "commands.hpp"
#include "segcat/config.hpp"

#include <iostream>
#include <memory>

namespace segcat::cli {

void addConfigCommand(CLI::App& app, GlobalOptions& global) {
  auto* cmd = app.add_subcommand("config", "print all parameters with their values as JSON");
  cmd->add_option("--config", global.config_file, "load parameters from this JSON file first");
  auto ranges = std::make_shared<bool>(false);
  cmd->add_flag("--ranges", *ranges, "print the valid range [min, max] of every parameter instead");
  cmd->callback([&global, ranges] {
    if (*ranges) {
      std::cout << parameterRanges().dump(2) << '\n';
      return;
    }
    const Config config = loadConfig(global.config_file);
    std::cout << configToJson(config).dump(2) << '\n';
  });
}

}  // namespace segcat::cli
