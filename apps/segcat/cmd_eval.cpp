// `segcat eval <what>`: the evaluations of SPEC §8, one subcommand each (cmd_eval_<what>.cpp).
#include "commands.hpp"

namespace segcat::cli {

void addEvalCommand(CLI::App& app, GlobalOptions& global) {
  auto* eval = app.add_subcommand("eval", "measure quality on labelled data (SPEC §8)");
  eval->require_subcommand(1);
  addEvalSegmentationCommand(*eval, global);
  addEvalTrackingCommands(*eval, global);
  addEvalDetectionCommand(*eval, global);
}

}  // namespace segcat::cli
