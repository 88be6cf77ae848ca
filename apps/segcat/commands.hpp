// The segcat command line: one file per command, each registering its subcommand here.
#pragma once

#include "segcat/config.hpp"
#include "segcat/io.hpp"
#include "segcat/json_text.hpp"
#include "segcat/output.hpp"
#include "segcat/runner.hpp"

#include <CLI/CLI.hpp>

#include <optional>
#include <string>
#include <vector>

namespace segcat::cli {

// Flags every command takes.
struct GlobalOptions {
  std::string config_file;  // --config FILE: parameters (JSON, as printed by `segcat config`)
  bool quiet = false;       // --quiet: no progress bar
  bool json = false;        // --json where a command prints a report
  std::string motion;  // --motion auto|pose|odometry|none: overrides the config's motion.source
};

// The whole of `text` as a number ("1e3", "inf" too; "1x", "" and out-of-range are nullopt).
std::optional<double> parseWholeDouble(const std::string& text);
std::optional<int> parseWholeInt(const std::string& text);

// Numeric flag checks with one-line messages ("must be at least 1, got '0'"); NaN and infinities
// are refused by all of them.
CLI::Validator atLeast(double min);
CLI::Validator inRange(double min, double max);
CLI::Validator positive();  // > 0

// --video FILE and --fps F on the commands that draw overlays (segment, track, detect).
struct VideoOptions {
  std::string file;  // "" = no video
  double fps = 0.0;  // 0 = from the input's timestamps
};
void addVideoOptions(CLI::App& cmd, VideoOptions& video);
// summary.json's "video": file, frames, fps, fourcc.
nlohmann::json videoJson(const VideoOutput& video);

// --threads N and --realtime on the stream commands (segment, track, detect): run options, not
// config keys (docs/architecture.md "The stream runner").
struct RunOptions {
  int threads = RunnerParams{}.threads;  // --threads: threads sharing the stages
  bool realtime = false;                 // --realtime: pace by timestamps, drop when behind
};
void addRunOptions(CLI::App& cmd, RunOptions& run);
// The runner's parameters; a live source (openni2) always runs in real time.
RunnerParams runnerParams(const RunOptions& run, const FrameSource& source);

// The real-time figures of a run: frames captured, processed and dropped, and the latency from
// capture to the result (pipeline done) and to the frame's images written.
struct RealtimeReport {
  LatencyStats result_ms, written_ms;
  // frames.jsonl's "latency_ms" of one frame (ms) and adds it to the percentiles.
  nlohmann::json add(const FrameTimes& times);
  // summary.json's "realtime".
  nlohmann::json json(const RunnerStats& stats) const;
  // One line on stdout: captured, processed, dropped, latency p50/p99.
  void print(const std::string& command, const RunnerStats& stats) const;
};
// summary.json's "run": threads, realtime (and "realtime" when it was on).
nlohmann::json runJson(const RunnerParams& params);

// The reading stages of a stream command whose slots hold a `frame`: read into the slot, skip
// without decoding, and the recording's timestamps for --realtime (a camera, openni2, gets none:
// its frames are captured as they come).
template <class Slot>
void addReadStages(RunnerStages& stages, FrameSource& source, std::vector<Slot>& slots) {
  stages.read = [&source, &slots](int s) { return source.next(slots[s].frame); };
  stages.skip = [&source] { return source.skip(); };
  if (source.format() != "openni2") {
    stages.timestamp = [&slots](int s) { return slots[s].frame.timestamp; };
  }
}

// Adds --motion to a command that tracks.
void addMotionOption(CLI::App& cmd, GlobalOptions& global);
// The config file's parameters (defaults without --config) with the command line's --motion.
Config loadCommandConfig(const GlobalOptions& global);

// Every file or folder a stream-reading command reads (INPUT, --config, --intrinsics-file, --poses
// and `extra`): an output must not be, contain or lie inside any of them.
std::vector<std::string> inputPaths(const std::string& input, const SourceOptions& source,
                                    const GlobalOptions& global,
                                    const std::vector<std::string>& extra = {});

// Adds every reader flag (SPEC §7 inputs) and --start/--count/--step to a stream-reading command.
void addSourceOptions(CLI::App& cmd, SourceOptions& options);

void addConfigCommand(CLI::App& app, GlobalOptions& global);
void addInfoCommand(CLI::App& app, GlobalOptions& global);
void addSynthCommand(CLI::App& app, GlobalOptions& global);
void addEvalCommand(CLI::App& app, GlobalOptions& global);
// `eval` subcommands, added by addEvalCommand.
void addEvalSegmentationCommand(CLI::App& eval, GlobalOptions& global);
void addTrackCommand(CLI::App& app, GlobalOptions& global);
void addEvalTrackingCommands(CLI::App& eval, GlobalOptions& global);  // consistency, tracking
void addEvalDetectionCommand(CLI::App& eval, GlobalOptions& global);
void addTemplatesCommand(CLI::App& app, GlobalOptions& global);
void addSegmentCommand(CLI::App& app, GlobalOptions& global);
void addDetectCommand(CLI::App& app, GlobalOptions& global);
void addMapCommand(CLI::App& app, GlobalOptions& global);
void addLearnCommand(CLI::App& app, GlobalOptions& global);

}  // namespace segcat::cli
