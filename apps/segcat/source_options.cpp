#include "commands.hpp"

#include <sstream>

namespace segcat::cli {

void addSourceOptions(CLI::App& cmd, SourceOptions& o) {
  cmd.add_option("--format", o.format,
                 "input format (default: detected): tum|7scenes|pattern|pcd|openni2")
      ->check(CLI::IsMember({"", "tum", "7scenes", "pattern", "pcd", "openni2"}));
  cmd.add_option("--depth-scale", o.depth_scale, "raw depth units per metre (TUM 5000, mm 1000)")
      ->check(CLI::PositiveNumber);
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
          std::size_t used = 0;
          try {
            k[i] = std::stod(part, &used);
          } catch (const std::exception&) {
            used = 0;
          }
          if (used == 0 || used != part.size() || !(k[i] == k[i])) {
            throw CLI::ValidationError("--intrinsics",
                                       "'" + part + "' is not a number in '" + text + "'");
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
  cmd.add_option("--start", o.start, "first frame index")->check(CLI::NonNegativeNumber);
  cmd.add_option("--count", o.count, "number of frames (-1 = all)")->check(CLI::Range(-1, 1 << 30));
  cmd.add_option("--step", o.step, "take every N-th frame")->check(CLI::PositiveNumber);
}

void addMotionOption(CLI::App& cmd, GlobalOptions& global) {
  cmd.add_option("--motion", global.motion,
                 "camera motion for the tracker's particles: pose (the input's poses), odometry "
                 "(estimated), none (image space, the thesis), auto (pose if the frames have one, "
                 "else odometry; default unless the config says otherwise)")
      ->check(CLI::IsMember({"auto", "pose", "odometry", "none"}));
}

Config loadCommandConfig(const GlobalOptions& global) {
  Config config = loadConfig(global.config_file);
  if (!global.motion.empty()) config.motion.source = global.motion;
  return config;
}

}  // namespace segcat::cli
