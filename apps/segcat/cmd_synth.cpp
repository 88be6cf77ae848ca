// `segcat synth`: renders a synthetic RGB-D sequence with ground truth (docs/synth.md).
#include "commands.hpp"
#include "progress.hpp"
#include "segcat/config.hpp"
#include "segcat/output.hpp"
#include "segcat/synth.hpp"

#include <filesystem>
#include <iostream>
#include <memory>

namespace segcat::cli {

namespace {
struct SynthOptions {
  std::string scene = "office-tour";
  int frames = 300;
  std::uint32_t seed = 1;
  std::string output;
  int width = 0;
  int height = 0;
  bool no_noise = false;
  std::string path;
  bool overwrite = false;
  std::string preview;
  int preview_rows = 4;
};
}  // namespace

void addSynthCommand(CLI::App& app, GlobalOptions& global) {
  auto options = std::make_shared<SynthOptions>();
  auto* cmd = app.add_subcommand(
      "synth", "render a synthetic RGB-D sequence (TUM folder + ground-truth masks and poses)");
  cmd->add_option("--scene", options->scene,
                  "preset (office-tour, tabletop-static, cabinet-orbit) or a scene .json file")
      ->capture_default_str();
  cmd->add_option("--frames", options->frames, "number of frames (30 Hz)")
      ->capture_default_str()
      ->check(inRange(1, 1 << 24));
  cmd->add_option("--seed", options->seed, "random seed of scene, path and noise")
      ->capture_default_str();
  cmd->add_option("-o,--output", options->output, "output folder")->required();
  cmd->add_option("--width", options->width, "image width (intrinsics scale with it)")
      ->check(inRange(16, 8192));
  cmd->add_option("--height", options->height, "image height")->check(inRange(16, 8192));
  cmd->add_flag("--no-noise", options->no_noise, "exact frames: no sensor noise or dropouts");
  cmd->add_option("--path", options->path,
                  "camera path: robot, handheld, orbit, static (default: the scene's)");
  cmd->add_option("--preview", options->preview,
                  "also write a contact sheet PNG (colour, depth, instances, categories)");
  cmd->add_option("--preview-rows", options->preview_rows, "frames in the contact sheet")
      ->capture_default_str();
  cmd->add_flag("--overwrite", options->overwrite, "replace a non-empty output folder");
  cmd->add_option("--config", global.config_file, "load parameters from this JSON file");
  cmd->add_flag("--quiet", global.quiet, "no progress bar");
  cmd->callback([options, &global] {
    const Config config = loadConfig(global.config_file);
    synth::SynthParams params = config.synth;
    if (options->width != 0 || options->height != 0) {
      if (options->width <= 0 || options->height <= 0) {
        throw Error("--width/--height", "give both, as positive numbers of pixels");
      }
      params.setResolution(options->width, options->height);
    }
    if (options->no_noise) params.sensor.enabled = false;
    if (options->frames <= 0) throw Error("--frames", "must be at least 1");
    const bool is_file = (options->scene.size() > 5 &&
                          options->scene.substr(options->scene.size() - 5) == ".json") ||
                         std::filesystem::is_regular_file(options->scene);
    const synth::Scene scene = is_file ? synth::loadSceneJson(options->scene)
                                       : synth::makeScene(options->scene, options->seed);
    synth::WriteOptions write;
    write.frames = options->frames;
    write.seed = options->seed;
    write.overwrite = options->overwrite;
    write.inputs = {is_file ? options->scene : std::string(), global.config_file};
    write.path =
        synth::pathKindFromName(options->path.empty() ? scene.rig.default_path : options->path);
    ProgressBar bar("synth", static_cast<std::size_t>(options->frames), global.quiet);
    // Contact-sheet frames spread evenly over the sequence.
    std::vector<cv::Mat> rows;
    const int n_rows = std::clamp(options->preview_rows, 1, options->frames);
    auto wanted = [&](int i) {
      for (int r = 0; r < n_rows; ++r) {
        if (i == (2 * r + 1) * options->frames / (2 * n_rows)) return true;
      }
      return false;
    };
    synth::writeSequence(scene, params, write, options->output,
                         [&](int i, const RgbdFrame& frame, const synth::FrameTruth& truth) {
                           if (!options->preview.empty() && wanted(i)) {
                             rows.push_back(synth::contactSheetRow(frame, truth, 240));
                           }
                           bar.tick();
                         });
    bar.finish();
    if (!options->preview.empty()) {
      cv::Mat sheet;
      cv::vconcat(rows, sheet);
      writeImage(options->preview, sheet);
    }
    if (!global.quiet) {
      std::cerr << "segcat: wrote " << options->frames << " frames of '" << scene.name << "' ("
                << scene.objects.size() << " objects, " << synth::pathKindName(write.path)
                << " path) to " << options->output << '\n';
    }
  });
}

}  // namespace segcat::cli
