// `segcat segment INPUT -o OUT [reader flags]`: the segmenter on every frame; writes labels/,
// overlay/ (segments blended with the image, depth-cut edges in white), frames.jsonl, summary.json.
#include "commands.hpp"
#include "progress.hpp"
#include "segcat/config.hpp"
#include "segcat/output.hpp"
#include "segcat/segmentation.hpp"

#include <memory>
#include <string>
#include <vector>

namespace segcat::cli {
namespace {

struct SegmentOptions {
  std::string input;
  std::string output;
  bool overwrite = false;
  bool overlay = true;
  SourceOptions source;
  VideoOptions video;
};

nlohmann::json timingJson(const SegmenterTiming& t) {
  return {{"graph", t.graph},           {"contour_filter", t.contour_filter},
          {"creases", t.creases},       {"sort", t.sort},
          {"union_find", t.union_find}, {"joining", t.joining},
          {"cleanup", t.cleanup},       {"merging", t.merging},
          {"segment", t.total},         {"total", t.total}};
}

void run(const SegmentOptions& options, const GlobalOptions& global) {
  const Config config = loadConfig(global.config_file);
  auto source = openSource(options.input, options.source);
  const std::vector<std::string> inputs = inputPaths(options.input, options.source, global);
  OutputFolder out(options.output, options.overwrite, inputs);
  std::unique_ptr<VideoOutput> video;
  if (!options.video.file.empty()) {
    video = std::make_unique<VideoOutput>(options.video.file, options.video.fps, options.overwrite,
                                          inputs, &out);
  }
  Segmenter segmenter(config.segmenter);
  Segmentation segmentation;
  StageTimes times;
  RgbdFrame frame;
  cv::Mat overlay, cuts;
  std::size_t frames = 0, segments = 0;
  ProgressBar bar("segment", source->size(), global.quiet);
  while (source->next(frame)) {
    segmenter.segment(frame, segmentation);
    const int index = static_cast<int>(frames);
    out.writeLabels(index, segmentation.labels);
    if (options.overlay || video) {
      drawLabelOverlay(frame.color, segmentation.labels, nullptr, 0.5, overlay);
      segmenter.depthCutMask(cuts);
      overlay.setTo(cv::Scalar(255, 255, 255), cuts);
      if (options.overlay) out.writeOverlay(index, overlay);
      if (video) video->add(overlay, frame.timestamp);
    }
    nlohmann::json record;
    record["frame"] = index;
    record["name"] = frame.name;
    record["timestamp"] = frame.timestamp;
    nlohmann::json list = nlohmann::json::array();
    for (int l = 1; l <= segmentation.count(); ++l) {
      const SegmentInfo& s = segmentation.segments[l - 1];
      list.push_back({{"label", l}, {"pixels", s.pixels}, {"touches_border", s.touches_border}});
    }
    record["segments"] = std::move(list);
    record["timing_ms"] = timingJson(segmenter.lastTiming());
    times.add(record["timing_ms"]);
    out.appendFrame(record);
    segments += static_cast<std::size_t>(segmentation.count());
    ++frames;
    bar.tick();
  }
  bar.finish();
  if (frames == 0) throw Error(options.input, "no frames to segment");
  nlohmann::json summary;
  summary["input"] = options.input;
  summary["format"] = source->format();
  summary["frames"] = frames;
  summary["mean_segments"] = static_cast<double>(segments) / static_cast<double>(frames);
  summary["timing_ms"] = times.summary();
  summary["segmenter"] = config.segmenter;
  if (video) {
    video->finish();
    summary["video"] = videoJson(*video);
  }
  out.writeSummary(summary);
  out.commit();
  if (video) video->commit();
}

}  // namespace

void addSegmentCommand(CLI::App& app, GlobalOptions& global) {
  auto options = std::make_shared<SegmentOptions>();
  auto* cmd =
      app.add_subcommand("segment", "segment every frame (labels/, overlay/, frames.jsonl)");
  cmd->add_option("input", options->input, "input folder, .pcd file, or openni2://[URI]")
      ->required();
  cmd->add_option("-o,--output", options->output, "output folder")->required();
  cmd->add_flag("--overwrite", options->overwrite, "replace an existing output folder");
  cmd->add_flag("!--no-overlay", options->overlay, "do not write overlay/ pictures");
  addVideoOptions(*cmd, options->video);
  addSourceOptions(*cmd, options->source);
  cmd->add_option("--config", global.config_file, "load parameters from this JSON file first");
  cmd->add_flag("--quiet", global.quiet, "no progress bar");
  cmd->callback([options, &global] { run(*options, global); });
}

}  // namespace segcat::cli
