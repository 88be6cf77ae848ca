// RGB-D input (SPEC §7 inputs): one FrameSource per kind of recording, opened by openSource().
#pragma once

#include "segcat/core.hpp"

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace segcat {

// A stream of frames. Readers convert every convention (×1/5000, mm, 65535, NaN) to RgbdFrame's.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // Reads the next frame into `frame` (reusing its buffers); false at the end of the stream.
  virtual bool next(RgbdFrame& frame) = 0;
  // Number of frames still to come from the start, when known in advance.
  virtual std::optional<std::size_t> size() const = 0;
  // Human-readable name of the source (its path or device URI).
  virtual std::string name() const = 0;
  // The detected format: "tum", "7scenes", "pattern", "pcd", "rosbag", "openni2", ...
  virtual std::string format() const = 0;
  // Steps over the next frame without delivering it; false at the end. Readers override this to
  // skip without decoding (used by --start/--step).
  virtual bool skip();
  // Every warning raised so far while opening or reading (each was also printed with warn()).
  virtual std::vector<std::string> warnings() const { return {}; }
  // Where the frames' intrinsics come from: "--intrinsics", a file path, "TUM fr3 (folder name)",
  // "estimated from the organized XYZ", "PrimeSense default", ...
  virtual std::string intrinsicsOrigin() const { return {}; }
};

// Everything the command line can say about how to read an input (reader flags, SPEC §7).
struct SourceOptions {
  std::string
      format;  // "" = auto-detect from the path; else tum|7scenes|pattern|pcd|rosbag|openni2
  std::optional<double>
      depth_scale;  // raw depth units per metre (TUM 5000, mm 1000); reader default if unset
  std::optional<std::array<double, 4>> intrinsics;  // fx, fy, cx, cy overriding the reader's
  std::string intrinsics_file;  // file with fx fy cx cy or a 3x3 matrix, overriding the reader's
  std::string color_pattern;    // printf pattern for colour images, e.g. raw_imgs/%04d_rgb_raw.jpg
  std::string depth_pattern;    // printf pattern for depth images
  std::string poses_file;       // TUM trajectory lines, one per frame (pattern input)
  std::string depth_encoding;   // "" | "nyu-raw" | "sun" (dataset depth encodings)
  std::string color_topic = "/camera/rgb/image_color";  // ROS bag: sensor_msgs/Image colour topic
  std::string depth_topic = "/camera/depth/image";      // ROS bag: sensor_msgs/Image depth topic
  std::string info_topic = "/camera/rgb/camera_info";   // ROS bag: sensor_msgs/CameraInfo (K)
  std::string pose_topic;   // ROS bag: geometry_msgs/PoseStamped or tf2_msgs/TFMessage; "" = none
  std::string pose_frames;  // ROS bag, tf pose topic: "PARENT,CHILD" (world, camera) frame ids
  int start = 0;            // first frame index to deliver
  int count = -1;           // frames to deliver, -1 = all
  int step = 1;             // deliver every step-th frame
};

// A file name with one frame number, like "gt/instances/%06d.png": text around exactly one `%d` or
// `%0Nd` (N from 1 to 9) conversion, `%%` being a literal '%'. Anything else (%s, %n, %x, %*d, two
// numbers, no number) is an Error naming `flag`: a user's pattern never reaches printf.
class FrameNumberPattern {
 public:
  FrameNumberPattern() = default;
  FrameNumberPattern(const std::string& pattern, const std::string& flag);
  // The name of frame `frame` (negative frames get a '-' before the zero padding, like printf).
  std::string format(int frame) const;
  bool empty() const { return !valid_; }
  // `text` with every '%' doubled: a literal part (a folder name) of a pattern.
  static std::string escaped(const std::string& text);

 private:
  std::string prefix_, suffix_;  // with %% already resolved
  int width_ = 0;                // zero-padded width; 0 = as many digits as needed
  bool valid_ = false;
};

// Opens `path` (a folder, a file, or openni2://...) as a frame source; throws segcat::Error with
// the file and the reason when it cannot. The format is detected from the path unless
// options.format forces it; options.start/count/step apply to every format alike (size() accounts
// for them; RgbdFrame::index stays the index in the underlying stream). See docs/input-formats.md.
std::unique_ptr<FrameSource> openSource(const std::string& path, const SourceOptions& options);

}  // namespace segcat
