#include "commands.hpp"

#include <cmath>
#include <cstdio>
#include <functional>
#include <sstream>

namespace segcat::cli {
namespace {

// "1", "0.5", "1e+06": the shortest text of a bound.
std::string boundText(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.10g", v);
  return text;
}

// `parse` (std::stod, std::stoi) over the whole text; nullopt when it stops early or throws.
template <class T, class Parse>
std::optional<T> parseWhole(const std::string& text, Parse parse) {
  std::size_t used = 0;
  T value{};
  try {
    value = parse(text, &used);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  if (used == 0 || used != text.size()) return std::nullopt;
  return value;
}

// Checks that the whole text is a finite number and `ok` holds for it; else the message.
CLI::Validator numberCheck(std::function<bool(double)> ok, std::string requirement) {
  return CLI::Validator(
      [ok = std::move(ok), requirement](std::string& text) -> std::string {
        const std::optional<double> parsed = parseWholeDouble(text);
        if (!parsed) return "'" + text + "' is not a number";
        const double value = *parsed;
        if (!std::isfinite(value) || !ok(value)) {
          return "must be " + requirement + ", got '" + text + "'";
        }
        return {};
      },
      requirement);
}

}  // namespace

std::optional<double> parseWholeDouble(const std::string& text) {
  return parseWhole<double>(
      text, [](const std::string& t, std::size_t* used) { return std::stod(t, used); });
}

std::optional<int> parseWholeInt(const std::string& text) {
  return parseWhole<int>(
      text, [](const std::string& t, std::size_t* used) { return std::stoi(t, used); });
}

CLI::Validator atLeast(double min) {
  return numberCheck([min](double v) { return v >= min; }, "at least " + boundText(min));
}

CLI::Validator inRange(double min, double max) {
  return numberCheck([min, max](double v) { return v >= min && v <= max; },
                     "in " + boundText(min) + ".." + boundText(max));
}

CLI::Validator positive() {
  return numberCheck([](double v) { return v > 0; }, "positive");
}

void addSourceOptions(CLI::App& cmd, SourceOptions& o) {
  cmd.add_option("--format", o.format,
                 "input format (default: detected): tum|7scenes|pattern|pcd|rosbag|openni2")
      ->check(CLI::IsMember({"", "tum", "7scenes", "pattern", "pcd", "rosbag", "openni2"}));
  cmd.add_option("--depth-scale", o.depth_scale, "raw depth units per metre (TUM 5000, mm 1000)")
      ->check(positive());
  cmd.add_option_function<std::string>(
      "--intrinsics",
      [&o](const std::string& text) {
        std::array<double, 4> k{};
        std::stringstream ss(text);
        std::string part;
        for (std::size_t i = 0; i < 4; ++i) {
          if (!std::getline(ss, part, ',')) {
            throw CLI::ValidationError("--intrinsics", "expected fx,fy,cx,cy, got '" + text + "'");
          }
          const std::optional<double> value = parseWholeDouble(part);
          k[i] = value.value_or(0.0);
          if (!value || !std::isfinite(k[i])) {
            throw CLI::ValidationError("--intrinsics",
                                       "'" + part + "' is not a finite number in '" + text + "'");
          }
        }
        if (std::getline(ss, part, ',')) {
          throw CLI::ValidationError("--intrinsics",
                                     "expected 4 values fx,fy,cx,cy, got '" + text + "'");
        }
        if (k[0] <= 0 || k[1] <= 0) {
          throw CLI::ValidationError("--intrinsics",
                                     "focal lengths must be positive in '" + text + "'");
        }
        o.intrinsics = k;
      },
      "camera intrinsics fx,fy,cx,cy in pixels (overrides the reader's)");
  cmd.add_option("--intrinsics-file", o.intrinsics_file,
                 "file with fx fy cx cy, or a 3x3 camera matrix");
  cmd.add_option("--color", o.color_pattern,
                 "colour image pattern, e.g. 'raw_imgs/%04d_rgb_raw.jpg'");
  cmd.add_option("--depth", o.depth_pattern,
                 "depth image pattern, e.g. 'depth_imgs/%04d_depth_raw.png'");
  cmd.add_option("--poses", o.poses_file,
                 "TUM trajectory file, one line per frame (pattern input)");
  cmd.add_option("--depth-encoding", o.depth_encoding, "dataset depth encoding: nyu-raw|sun")
      ->check(CLI::IsMember({"", "nyu-raw", "sun"}));
  cmd.add_option("--color-topic", o.color_topic,
                 "ROS bag: sensor_msgs/Image colour topic (rgb8|bgr8|mono8)")
      ->capture_default_str();
  cmd.add_option("--depth-topic", o.depth_topic,
                 "ROS bag: sensor_msgs/Image depth topic (16UC1 mm, or --depth-scale; 32FC1 m)")
      ->capture_default_str();
  cmd.add_option("--info-topic", o.info_topic, "ROS bag: sensor_msgs/CameraInfo topic (K)")
      ->capture_default_str();
  cmd.add_option("--pose-topic", o.pose_topic,
                 "ROS bag: geometry_msgs/PoseStamped (world-from-camera) or tf topic");
  cmd.add_option("--pose-frames", o.pose_frames,
                 "ROS bag, tf --pose-topic: PARENT,CHILD frame ids of the world-from-camera "
                 "transform");
  cmd.add_option("--start", o.start, "first frame index")->check(inRange(0, 1 << 30));
  cmd.add_option("--count", o.count, "number of frames (-1 = all)")->check(inRange(-1, 1 << 30));
  cmd.add_option("--step", o.step, "take every N-th frame")->check(inRange(1, 1 << 30));
}

void addMotionOption(CLI::App& cmd, GlobalOptions& global) {
  cmd.add_option("--motion", global.motion,
                 "camera motion for the tracker's particles: pose (the input's poses), odometry "
                 "(estimated), none (image space, the thesis), auto (pose if the frames have one, "
                 "else odometry; default unless the config says otherwise)")
      ->check(CLI::IsMember({"auto", "pose", "odometry", "none"}));
}

void addVideoOptions(CLI::App& cmd, VideoOptions& video) {
  auto* file = cmd.add_option("--video", video.file,
                              "also write the overlay stream as a video: FILE.mp4|.mkv (H.264) or "
                              ".avi (MJPG)");
  cmd.add_option("--fps", video.fps,
                 "frame rate of --video (default: from the input's timestamps, else 30)")
      ->check(positive())
      ->needs(file);
}

void addRunOptions(CLI::App& cmd, RunOptions& run) {
  cmd.add_option("--threads", run.threads,
                 "threads sharing reading, the pipeline and writing (1 = one thread; default " +
                     std::to_string(RunnerParams{}.threads) + ")")
      ->check(inRange(1, 64));
  cmd.add_flag("--realtime", run.realtime,
               "deliver the recording at the pace of its timestamps, as a camera would, and drop "
               "the frames the pipeline is too busy to take (counted in summary.json)");
}

RunnerParams runnerParams(const RunOptions& run, const FrameSource& source) {
  RunnerParams params;
  params.threads = run.threads;
  params.realtime = run.realtime || source.format() == "openni2";
  return params;
}

nlohmann::json RealtimeReport::add(const FrameTimes& times) {
  const double result = 1000.0 * (times.processed - times.captured);
  const double written = 1000.0 * (times.encoded - times.captured);
  result_ms.add(result);
  written_ms.add(written);
  return {{"result", result}, {"written", written}};
}

nlohmann::json RealtimeReport::json(const RunnerStats& stats) const {
  return {{"frames_captured", stats.read},
          {"frames_processed", stats.finished},
          {"dropped", stats.dropped},
          {"latency_ms", {{"result", result_ms.json()}, {"written", written_ms.json()}}}};
}

void RealtimeReport::print(const std::string& command, const RunnerStats& stats) const {
  std::printf(
      "%s: real time: %lld frames processed, %lld dropped; latency capture -> written "
      "p50 %.1f ms, p99 %.1f ms, max %.1f ms\n",
      command.c_str(), static_cast<long long>(stats.finished),
      static_cast<long long>(stats.dropped), written_ms.quantile(0.5), written_ms.quantile(0.99),
      written_ms.max());
  std::fflush(stdout);
}

nlohmann::json runJson(const RunnerParams& params) {
  return {{"threads", params.threads}, {"realtime", params.realtime}};
}

nlohmann::json videoJson(const VideoOutput& video) {
  return {{"file", video.path().string()},
          {"frames", video.frames()},
          {"fps", video.fps()},
          {"fourcc", video.fourcc()}};
}

std::vector<std::string> inputPaths(const std::string& input, const SourceOptions& source,
                                    const GlobalOptions& global,
                                    const std::vector<std::string>& extra) {
  std::vector<std::string> paths = {input, global.config_file, source.intrinsics_file,
                                    source.poses_file};
  paths.insert(paths.end(), extra.begin(), extra.end());
  return paths;
}

Config loadCommandConfig(const GlobalOptions& global) {
  Config config = loadConfig(global.config_file);
  if (!global.motion.empty()) config.motion.source = global.motion;
  return config;
}

}  // namespace segcat::cli
