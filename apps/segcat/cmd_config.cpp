// `segcat config`: every parameter with its value (defaults, or as loaded with --config) as JSON.
#include "commands.hpp"
#include "segcat/config.hpp"

#include <iostream>

namespace segcat::cli {

void addConfigCommand(CLI::App& app, GlobalOptions& global) {
  auto* cmd = app.add_subcommand("config", "print all parameters with their values as JSON");
  cmd->add_option("--config", global.config_file, "load parameters from this JSON file first");
  cmd->callback([&global] {
    const Config config = loadConfig(global.config_file);
    std::cout << configToJson(config).dump(2) << '\n';
  });
}

}  // namespace segcat::cli
