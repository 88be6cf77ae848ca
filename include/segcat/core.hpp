// Core types shared by every stage (SPEC §2): camera intrinsics, one RGB-D frame, and the error
// type.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>

namespace segcat {

// Pinhole intrinsics of the registered depth/colour image, REP-103 optical frame
// (x right, y down, z forward), pixels.
struct Intrinsics {
  double fx = 525.0;  // focal length x, px (PrimeSense default)
  double fy = 525.0;  // focal length y, px
  double cx = 319.5;  // principal point x, px
  double cy = 239.5;  // principal point y, px
  int width = 640;    // image width, px
  int height = 480;   // image height, px

  // The same camera at another resolution (focal lengths and principal point scale with it).
  Intrinsics scaled(int new_width, int new_height) const;
  bool operator==(const Intrinsics&) const = default;
};

// Which way is up in the world frame of RgbdFrame::world_from_camera, and where the floor lies:
// what makes a segment's height above the floor measurable (SegmentFeatureVector::height).
struct WorldGravity {
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();  // unit vector against gravity, world frame
  double floor_height = 0.0;                      // m: the floor's coordinate along `up`
};

// One registered RGB-D frame in segcat's single convention; every reader converts into this.
struct RgbdFrame {
  cv::Mat color;  // CV_8UC3, BGR
  cv::Mat depth;  // CV_32F, metres, 0 = no reading (never NaN)
  Intrinsics intrinsics;
  double timestamp = 0.0;                              // seconds
  std::optional<Eigen::Isometry3d> world_from_camera;  // metres, when the source has poses
  // With world_from_camera: set by sources whose world frame is known to be level (segcat synth
  // tours: z up, floor at 0); else FeatureParams::world_up may declare it.
  std::optional<WorldGravity> gravity;
  std::string name;  // e.g. the colour file's stem
  int index = 0;     // position in the source stream
};

// Every failure on bad input: the file (or stream) it concerns and the reason, as one line.
class Error : public std::runtime_error {
 public:
  Error(std::string file, std::string reason);
  const std::string& file() const { return file_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string file_;
  std::string reason_;
};

// Writes one warning line to stderr ("segcat: warning: ...").
void warn(const std::string& message);

// Positions (camera poses, detections, map coordinates) farther than this from the origin, in
// metres, are refused as absurd wherever they are read (docs/reliability.md "Limits").
inline constexpr double kMaxCoordinate = 1e6;

// True when every coordinate of `p` is finite and within ±kMaxCoordinate.
inline bool isPlausiblePosition(const Eigen::Vector3d& p) {
  return p.allFinite() && p.cwiseAbs().maxCoeff() <= kMaxCoordinate;
}

// ---- reading input files (docs/reliability.md "Limits") ----------------------------------------

// The largest text or JSON input of each kind segcat reads whole; a longer file is an Error.
inline constexpr std::size_t kMaxTableBytes = 32u << 20;      // lists, trajectories, pose files
inline constexpr std::size_t kMaxIntrinsicsBytes = 1u << 20;  // intrinsics files
inline constexpr std::size_t kMaxConfigBytes = 4u << 20;      // --config, scene.json
inline constexpr std::size_t kMaxStoreBytes = 64u << 20;      // template stores
inline constexpr std::size_t kMaxJsonLineBytes = 16u << 20;   // one line of frames.jsonl
inline constexpr std::size_t kMaxImageBytes = 256u << 20;     // one image or PCD file

// Throws Error(path, reason) unless `path` names a regular file (symbolic links followed): a
// missing path, a folder, a FIFO, a device or a socket is refused before anything opens it.
// `what` names the kind of input in the message ("config file", "template store", ...).
void requireRegularFile(const std::string& path, const std::string& what);

// The whole of the regular file `path`, of at most `max_bytes`. Never blocks (a FIFO swapped in
// after the check is refused too) and never reads more than max_bytes + 1 bytes; every failure is
// an Error(path, reason).
std::string readInputFile(const std::string& path, std::size_t max_bytes, const std::string& what);

// Reads a regular text file line by line (frames.jsonl), each line at most max_line_bytes; the same
// checks as readInputFile, and an Error naming the file and line for a longer line.
class LineReader {
 public:
  LineReader(std::string path, std::size_t max_line_bytes, const std::string& what);
  ~LineReader();
  LineReader(const LineReader&) = delete;
  LineReader& operator=(const LineReader&) = delete;
  // The next line without its '\n'; false at the end of the file.
  bool next(std::string& line);
  int lineNumber() const { return line_number_; }  // 1-based number of the last line read
  const std::string& path() const { return path_; }

 private:
  bool fill();
  std::string path_;
  std::size_t max_line_;
  int fd_ = -1;
  std::string buffer_;
  std::size_t begin_ = 0;
  bool eof_ = false;
  int line_number_ = 0;
};

// "32 MiB": a byte count for messages.
std::string byteSize(std::size_t bytes);

// Back-projects pixel (u, v) with depth z (metres) into the camera frame.
inline Eigen::Vector3d backProject(const Intrinsics& k, double u, double v, double z) {
  return {(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z};
}

}  // namespace segcat
