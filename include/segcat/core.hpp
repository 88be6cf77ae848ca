// Core types shared by every stage (SPEC §2): camera intrinsics, one RGB-D frame, and the error
// type.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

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

// One registered RGB-D frame in segcat's single convention; every reader converts into this.
struct RgbdFrame {
  cv::Mat color;  // CV_8UC3, BGR
  cv::Mat depth;  // CV_32F, metres, 0 = no reading (never NaN)
  Intrinsics intrinsics;
  double timestamp = 0.0;                              // seconds
  std::optional<Eigen::Isometry3d> world_from_camera;  // metres, when the source has poses
  std::string name;                                    // e.g. the colour file's stem
  int index = 0;                                       // position in the source stream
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

// Back-projects pixel (u, v) with depth z (metres) into the camera frame.
inline Eigen::Vector3d backProject(const Intrinsics& k, double u, double v, double z) {
  return {(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z};
}

}  // namespace segcat
