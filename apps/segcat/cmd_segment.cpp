// `segcat segment INPUT -o OUT [reader flags]`: the segmenter on every frame; writes labels/,
// overlay/ (segments blended with the image, depth-cut edges in white), frames.jsonl, summary.json.
#include "commands.hpp"
#include "progress.hpp"
#include "segcat/config.hpp"
#include "segcat/frame_images.hpp"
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
  RunOptions run;
};

nlohmann::json timingJson(const SegmenterTiming& t) {
  return {{"graph", t.graph},
          {"contour_filter", t.contour_filter},
          {"creases", t.creases},
          {"sort", t.sort},
          {"union_find", t.union_find},
          {"joining", t.joining},
          {"cleanup", t.cleanup},
          {"merging", t.merging},
          {"blocks", t.blocks},
          {"segment", t.total},
          {"total", t.total}};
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
  StageTimes times;
  std::size_t frames = 0, segments = 0;
  int processed = 0;
  ProgressBar bar("segment", source->size(), global.quiet);

  // One frame's buffers in the stream runner.
  struct Slot {
    RgbdFrame frame;
    Segmentation segmentation;
    SegmenterTiming timing;
    cv::Mat cuts, overlay, scratch16;
    nlohmann::json record;  // frames.jsonl line, without the real-time latency
    int index = 0;
  };
  const RunnerParams run_params = runnerParams(options.run, *source);
  FrameRunner runner(run_params);
  std::vector<Slot> slots(static_cast<std::size_t>(runner.slots()));
  const FrameImageWriter images(out);
  const bool draw = options.overlay || video;
  RealtimeReport realtime;
  RunnerStages stages;
  addReadStages(stages, *source, slots);
  stages.process = [&](int s) {
    Slot& slot = slots[s];
    segmenter.segment(slot.frame, slot.segmentation);
    if (draw) segmenter.depthCutMask(slot.cuts);
    slot.timing = segmenter.lastTiming();
    slot.index = processed++;
  };
  stages.encode = [&](int s) {
    Slot& slot = slots[s];
    images.writeLabels(slot.index, slot.segmentation.labels, slot.scratch16);
    if (draw) {
      drawLabelOverlay(slot.frame.color, slot.segmentation.labels, nullptr, 0.5, slot.overlay);
      slot.overlay.setTo(cv::Scalar(255, 255, 255), slot.cuts);
      if (options.overlay) images.writeOverlay(slot.index, slot.overlay);
    }
    nlohmann::json record;
    record["frame"] = slot.index;
    record["name"] = slot.frame.name;
    record["timestamp"] = slot.frame.timestamp;
    nlohmann::json list = nlohmann::json::array();
    for (int l = 1; l <= slot.segmentation.count(); ++l) {
      const SegmentInfo& info = slot.segmentation.segments[l - 1];
      list.push_back(
          {{"label", l}, {"pixels", info.pixels}, {"touches_border", info.touches_border}});
    }
    record["segments"] = std::move(list);
    record["timing_ms"] = timingJson(slot.timing);
    slot.record = std::move(record);
  };
  stages.finish = [&](int s, const FrameTimes& t) {
    Slot& slot = slots[s];
    if (run_params.realtime) {
      slot.record["index"] = slot.frame.index;
      slot.record["latency_ms"] = realtime.add(t);
    }
    if (video) video->add(slot.overlay, slot.frame.timestamp);
    times.add(slot.record["timing_ms"]);
    out.appendFrame(slot.record);
    segments += static_cast<std::size_t>(slot.segmentation.count());
    ++frames;
    bar.tick();
    return true;
  };
  const RunnerStats run_stats = runner.run(stages);
  bar.finish();
  if (frames == 0) throw Error(options.input, "no frames to segment");
  nlohmann::json summary;
  summary["input"] = options.input;
  summary["format"] = source->format();
  summary["frames"] = frames;
  summary["mean_segments"] = static_cast<double>(segments) / static_cast<double>(frames);
  summary["timing_ms"] = times.summary();
  summary["segmenter"] = config.segmenter;
  summary["run"] = runJson(run_params);
  if (run_params.realtime) summary["realtime"] = realtime.json(run_stats);
  if (video) {
    video->finish();
    summary["video"] = videoJson(*video);
  }
  out.writeSummary(summary);
  out.commit();
  if (video) video->commit();
  if (run_params.realtime) realtime.print("segment", run_stats);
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
  addRunOptions(*cmd, options->run);
  addSourceOptions(*cmd, options->source);
  cmd->add_option("--config", global.config_file, "load parameters from this JSON file first");
  cmd->add_flag("--quiet", global.quiet, "no progress bar");
  cmd->callback([options, &global] { run(*options, global); });
}

}  // namespace segcat::cli
