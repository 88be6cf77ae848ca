// segcat: recognise large object categories in RGB-D streams. See README.md.
#include "commands.hpp"
#include "segcat/version.hpp"

#include <opencv2/core/utils/logger.hpp>

#include <iostream>
#include <new>
#include <string>

namespace {

// Every error is one line (docs/reliability.md): line breaks in a library's message become spaces.
std::string oneLine(std::string text) {
  for (char& c : text) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  while (!text.empty() && text.back() == ' ') text.pop_back();
  return text;
}

}  // namespace

int main(int argc, char** argv) {
  // OpenCV's own log lines would come before (and in place of) ours, which name the file.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
  CLI::App app{"segcat: object category recognition in RGB-D video"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("segcat ") + segcat::kVersion);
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
    // --help and --version print as CLI11 does; a bad flag is one line and exit status 1.
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);
    std::cerr << "segcat: " << oneLine(e.what()) << " (see segcat --help)\n";
    return 1;
  } catch (const std::bad_alloc&) {
    std::cerr << "segcat: out of memory\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "segcat: " << oneLine(e.what()) << '\n';
    return 1;
  }
  return 0;
}
