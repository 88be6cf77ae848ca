// segcat: recognise large object categories in RGB-D streams. See README.md.
#include "commands.hpp"

#include <iostream>

int main(int argc, char** argv) {
  CLI::App app{"segcat: object category recognition in RGB-D video"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "segcat 0.1.0");
  segcat::cli::GlobalOptions global;
  segcat::cli::addConfigCommand(app, global);
  segcat::cli::addInfoCommand(app, global);
  segcat::cli::addSynthCommand(app, global);
  segcat::cli::addEvalCommand(app, global);
  segcat::cli::addTrackCommand(app, global);
  segcat::cli::addTemplatesCommand(app, global);
  segcat::cli::addSegmentCommand(app, global);
  segcat::cli::addDetectCommand(app, global);
  segcat::cli::addMapCommand(app, global);
  segcat::cli::addLearnCommand(app, global);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::cerr << "segcat: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
