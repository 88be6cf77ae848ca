// `segcat info PATH [reader flags] [--json]`: what a recording is, as segcat reads it — format,
// frame count, resolution, intrinsics, depth range and valid share, poses.
#include "commands.hpp"
#include "progress.hpp"
#include "segcat/config.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <vector>

namespace segcat::cli {
namespace {

// Depth statistics over all delivered frames without keeping the pixels: exact min/max and a
// 1 mm histogram (to 65.535 m, beyond counts in the last bin) for the median.
class DepthStats {
 public:
  DepthStats() : histogram_(kBins, 0) {}

  void add(const cv::Mat& depth) {
    total_ += depth.total();
    for (int r = 0; r < depth.rows; ++r) {
      const float* row = depth.ptr<float>(r);
      for (int c = 0; c < depth.cols; ++c) {
        const float z = row[c];
        if (!(z > 0.0f)) continue;
        ++valid_;
        min_ = std::min(min_, z);
        max_ = std::max(max_, z);
        const auto bin = static_cast<std::size_t>(z * 1000.0f);
        ++histogram_[std::min(bin, kBins - 1)];
      }
    }
  }

  std::uint64_t valid() const { return valid_; }
  std::uint64_t total() const { return total_; }
  double min() const { return min_; }
  double max() const { return max_; }
  double validShare() const { return total_ == 0 ? 0.0 : static_cast<double>(valid_) / total_; }
  // Median to 1 mm (centre of the bin holding the middle valid pixel).
  double median() const {
    std::uint64_t seen = 0;
    for (std::size_t b = 0; b < kBins; ++b) {
      seen += histogram_[b];
      if (2 * seen >= valid_) return (static_cast<double>(b) + 0.5) / 1000.0;
    }
    return 0.0;
  }

 private:
  static constexpr std::size_t kBins = 65536;
  std::vector<std::uint64_t> histogram_;
  std::uint64_t valid_ = 0, total_ = 0;
  float min_ = std::numeric_limits<float>::infinity(), max_ = 0.0f;
};

struct InfoReport {
  std::string input, format, intrinsics_origin;
  std::size_t frames = 0, with_pose = 0;
  std::optional<Intrinsics> first_intrinsics;
  bool resolution_varies = false;
  double intrinsics_spread =
      0.0;  // px: largest difference of fx, fy, cx, cy from the first frame's
  double first_time = 0.0, last_time = 0.0;
  DepthStats depth;
  std::vector<std::string> warnings;
};

constexpr double kSpreadShown = 0.005;  // px: smaller differences print as equal (2 decimals)

std::string fixed(double v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

void printText(const InfoReport& r) {
  std::cout << "input        " << r.input << '\n' << "format       " << r.format << '\n';
  std::cout << "frames       " << r.frames << '\n';
  if (r.first_intrinsics) {
    const Intrinsics& k = *r.first_intrinsics;
    std::cout << "resolution   " << k.width << "x" << k.height
              << (r.resolution_varies ? " (first frame; varies)" : "") << '\n';
    std::cout << "intrinsics   fx " << fixed(k.fx, 2) << "  fy " << fixed(k.fy, 2) << "  cx "
              << fixed(k.cx, 2) << "  cy " << fixed(k.cy, 2)
              << (r.intrinsics_spread > kSpreadShown ? " (first frame; others differ by up to " +
                                                           fixed(r.intrinsics_spread, 2) + " px)"
                                                     : "")
              << '\n';
    if (!r.intrinsics_origin.empty()) std::cout << "calibration  " << r.intrinsics_origin << '\n';
  }
  if (r.depth.valid() > 0) {
    std::cout << "depth        min " << fixed(r.depth.min(), 3) << " m  median "
              << fixed(r.depth.median(), 3) << " m  max " << fixed(r.depth.max(), 3) << " m\n";
  } else {
    std::cout << "depth        no valid pixel\n";
  }
  std::cout << "valid depth  " << fixed(100.0 * r.depth.validShare(), 1) << " % of pixels\n";
  std::cout << "poses        " << r.with_pose << " of " << r.frames << " frames\n";
  if (r.frames > 0) {
    std::cout << "time         " << fixed(r.first_time, 6) << " .. " << fixed(r.last_time, 6)
              << " s (" << fixed(r.last_time - r.first_time, 3) << " s)\n";
  }
  std::cout << "warnings     " << r.warnings.size() << '\n';
}

void printJson(const InfoReport& r) {
  nlohmann::json j;
  j["input"] = r.input;
  j["format"] = r.format;
  j["frames"] = r.frames;
  if (r.first_intrinsics) {
    const Intrinsics& k = *r.first_intrinsics;
    j["width"] = k.width;
    j["height"] = k.height;
    j["intrinsics"] = {{"fx", k.fx}, {"fy", k.fy},       {"cx", k.cx},
                       {"cy", k.cy}, {"width", k.width}, {"height", k.height}};
    j["intrinsics_spread_px"] = r.intrinsics_spread;
    j["intrinsics_origin"] = r.intrinsics_origin;
    j["resolution_varies"] = r.resolution_varies;
  }
  if (r.depth.valid() > 0) {
    j["depth"] = {{"min", r.depth.min()}, {"median", r.depth.median()}, {"max", r.depth.max()}};
  } else {
    j["depth"] = nullptr;
  }
  j["valid_depth_share"] = r.depth.validShare();
  j["frames_with_pose"] = r.with_pose;
  if (r.frames > 0) j["time"] = {{"first", r.first_time}, {"last", r.last_time}};
  j["warnings"] = r.warnings;
  std::cout << toJsonText(j, 2) << '\n';
}

}  // namespace

void addInfoCommand(CLI::App& app, GlobalOptions& global) {
  auto* cmd = app.add_subcommand(
      "info", "describe an RGB-D input: format, frames, resolution, intrinsics, depth, poses");
  auto path = std::make_shared<std::string>();
  auto options = std::make_shared<SourceOptions>();
  cmd->add_option("path", *path, "input folder, .pcd file, or openni2://[URI]")->required();
  addSourceOptions(*cmd, *options);
  cmd->add_option("--config", global.config_file, "load parameters from this JSON file first");
  cmd->add_flag("--json", global.json, "print the report as JSON");
  cmd->add_flag("--quiet", global.quiet, "no progress bar");
  cmd->callback([path, options, &global] {
    loadConfig(global.config_file);  // validates --config like every command
    auto source = openSource(*path, *options);
    InfoReport report;
    report.input = source->name();
    report.format = source->format();
    RgbdFrame frame;
    {
      ProgressBar bar("info", source->size(), global.quiet);
      while (source->next(frame)) {
        if (!report.first_intrinsics) {
          report.first_intrinsics = frame.intrinsics;
          report.first_time = frame.timestamp;
        } else {
          const Intrinsics& k = *report.first_intrinsics;
          report.resolution_varies |=
              frame.intrinsics.width != k.width || frame.intrinsics.height != k.height;
          for (const double d : {frame.intrinsics.fx - k.fx, frame.intrinsics.fy - k.fy,
                                 frame.intrinsics.cx - k.cx, frame.intrinsics.cy - k.cy}) {
            report.intrinsics_spread = std::max(report.intrinsics_spread, std::abs(d));
          }
        }
        report.last_time = frame.timestamp;
        report.depth.add(frame.depth);
        report.with_pose += frame.world_from_camera.has_value() ? 1 : 0;
        ++report.frames;
        bar.tick();
      }
    }
    report.warnings = source->warnings();
    report.intrinsics_origin = source->intrinsicsOrigin();
    if (global.json) {
      printJson(report);
    } else {
      printText(report);
    }
  });
}

}  // namespace segcat::cli
