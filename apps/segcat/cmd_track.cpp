// `segcat track INPUT -o OUT`: segmentation, SFVs and particle tracking on a stream, written as the
// SPEC §7 output folder (labels/, overlay/, frames.jsonl with id/consistent/sfv, summary.json).
#include "commands.hpp"
#include "progress.hpp"
#include "segcat/config.hpp"
#include "segcat/features.hpp"
#include "segcat/frame_images.hpp"
#include "segcat/io.hpp"
#include "segcat/output.hpp"
#include "segcat/pipeline.hpp"
#include "segcat/result_copy.hpp"

#include <algorithm>
#include <fstream>
#include <memory>

namespace segcat::cli {
namespace {

struct TrackOptions {
  std::string input;
  std::string output;
  bool overwrite = false;
  bool no_overlay = false;
  std::string sfv_stream;  // optional: SFVs in the framed 47-byte stream format
  SourceOptions source;
  VideoOptions video;
  RunOptions run;
};

nlohmann::json timingJson(const PipelineTiming& t) {
  return {{"segment", t.segment},
          {"features", t.features},
          {"motion", t.motion},
          {"track", t.track},
          {"total", t.total}};
}

void runTrack(const TrackOptions& o, const GlobalOptions& global) {
  const Config config = loadCommandConfig(global);
  auto source = openSource(o.input, o.source);
  const std::vector<std::string> inputs = inputPaths(o.input, o.source, global);
  OutputFolder folder(o.output, o.overwrite, inputs);
  std::unique_ptr<VideoOutput> video;
  if (!o.video.file.empty()) {
    video = std::make_unique<VideoOutput>(o.video.file, o.video.fps, o.overwrite, inputs, &folder);
  }
  std::ofstream sfv_out;
  if (!o.sfv_stream.empty()) {
    refuseOutputOverlappingInputs(o.sfv_stream, inputs);
    sfv_out.open(o.sfv_stream, std::ios::binary | std::ios::trunc);
    if (!sfv_out) throw Error(o.sfv_stream, "cannot write the SFV stream");
  }
  Pipeline pipeline(config);
  ProgressBar bar("track", source->size(), global.quiet);
  StageTimes times;
  int frames = 0, processed = 0;
  std::size_t segments = 0, consistent = 0, consistent_pixels = 0, pixels = 0;
  // Distinct track IDs, counted without keeping them (a set grew by ~10 KB per frame): the tracker
  // hands out new IDs in increasing order, so an ID above every earlier frame's is a new one.
  std::size_t track_ids = 0;
  std::int64_t highest_id = 0;
  MotionTally motion;

  // One frame's buffers in the stream runner.
  struct Slot {
    RgbdFrame frame;
    PipelineResult result;
    std::vector<Detection> detections;
    cv::Mat overlay, scratch16;
    nlohmann::json record;  // frames.jsonl line, without the real-time latency
    int index = 0;
  };
  const RunnerParams run_params = runnerParams(o.run, *source);
  FrameRunner runner(run_params);
  std::vector<Slot> slots(static_cast<std::size_t>(runner.slots()));
  const FrameImageWriter images(folder);
  const bool draw = !o.no_overlay || video;
  RealtimeReport realtime;
  RunnerStages stages;
  addReadStages(stages, *source, slots);
  // With two or more threads the segmenter's first half of a frame overlaps the previous frame.
  if (run_params.threads > 1) stages.prepare = [&](int s) { pipeline.prepare(slots[s].frame); };
  stages.process = [&](int s) {
    Slot& slot = slots[s];
    copyPipelineResult(pipeline.process(slot.frame), slot.result, slot.detections);
    slot.index = processed++;
  };
  stages.encode = [&](int s) {
    Slot& slot = slots[s];
    const PipelineResult& r = slot.result;
    images.writeLabels(slot.index, r.segmentation.labels, slot.scratch16);
    if (draw) drawTrackOverlay(slot.frame.color, r, slot.overlay);
    if (!o.no_overlay) images.writeOverlay(slot.index, slot.overlay);
    slot.record = {{"frame", slot.index},
                   {"name", slot.frame.name},
                   {"timestamp", slot.frame.timestamp},
                   {"segments", segmentsToJson(r)},
                   {"detections", nlohmann::json::array()},
                   {"motion", motionToJson(r.motion)},
                   {"timing_ms", timingJson(r.timing_ms)}};
  };
  stages.finish = [&](int s, const FrameTimes& t) {
    Slot& slot = slots[s];
    const PipelineResult& r = slot.result;
    if (run_params.realtime) {
      slot.record["index"] = slot.frame.index;
      slot.record["latency_ms"] = realtime.add(t);
    }
    if (video) video->add(slot.overlay, slot.frame.timestamp);
    if (sfv_out.is_open()) {
      writeSfvFrame(sfv_out, static_cast<std::uint32_t>(frames), slot.frame.timestamp, r.sfvs);
    }
    folder.appendFrame(slot.record);
    times.add(slot.record["timing_ms"]);
    motion.add(r.motion);
    std::int64_t frame_highest = highest_id;
    for (std::size_t i = 0; i < r.tracked.segments.size(); ++i) {
      const int n = r.segmentation.segments[i].pixels;
      const std::int64_t id = r.tracked.segments[i].id;
      if (id > highest_id) ++track_ids;  // IDs within a frame are distinct
      frame_highest = std::max(frame_highest, id);
      ++segments;
      pixels += static_cast<std::size_t>(n);
      if (r.tracked.segments[i].consistent) {
        ++consistent;
        consistent_pixels += static_cast<std::size_t>(n);
      }
    }
    highest_id = frame_highest;
    ++frames;
    bar.tick();
    return true;
  };
  const RunnerStats run_stats = runner.run(stages);
  bar.finish();
  if (frames == 0) throw Error(o.input, "no frames to track");
  if (sfv_out.is_open()) {
    sfv_out.close();
    if (!sfv_out) throw Error(o.sfv_stream, "write failed");
  }
  nlohmann::json summary = {
      {"command", "track"},
      {"input", source->name()},
      {"format", source->format()},
      {"frames", frames},
      {"timing_ms", times.summary()},
      {"segments_per_frame", static_cast<double>(segments) / frames},
      {"track_ids", track_ids},
      {"consistent_segment_share", segments ? static_cast<double>(consistent) / segments : 0.0},
      {"consistent_pixel_share", pixels ? static_cast<double>(consistent_pixels) / pixels : 0.0},
      {"detections", nlohmann::json::object()},
      {"motion", motion.json(config.motion)},
      {"config", configToJson(config)},
      {"run", runJson(run_params)}};
  if (run_params.realtime) summary["realtime"] = realtime.json(run_stats);
  if (video) {
    video->finish();
    summary["video"] = videoJson(*video);
  }
  folder.writeSummary(summary);
  folder.commit();
  if (video) video->commit();
  if (run_params.realtime) realtime.print("track", run_stats);
}

}  // namespace

void addTrackCommand(CLI::App& app, GlobalOptions& global) {
  auto* cmd = app.add_subcommand(
      "track", "segment a stream and track its segments: stable IDs and consistency (SPEC §7)");
  auto o = std::make_shared<TrackOptions>();
  cmd->add_option("INPUT", o->input, "recording: TUM/7-Scenes folder, PCD, pattern, openni2://")
      ->required();
  cmd->add_option("-o,--output", o->output, "output folder")->required();
  cmd->add_flag("--overwrite", o->overwrite, "replace an existing output folder");
  cmd->add_flag("--no-overlay", o->no_overlay, "do not write overlay/ images");
  addVideoOptions(*cmd, o->video);
  addRunOptions(*cmd, o->run);
  cmd->add_option("--sfv-stream", o->sfv_stream,
                  "also write every frame's SFVs to this file (framed 47-byte records)");
  cmd->add_option("--config", global.config_file, "load parameters from this JSON file");
  addMotionOption(*cmd, global);
  cmd->add_flag("--quiet", global.quiet, "no progress bar");
  addSourceOptions(*cmd, o->source);
  cmd->callback([o, &global] { runTrack(*o, global); });
}

}  // namespace segcat::cli
