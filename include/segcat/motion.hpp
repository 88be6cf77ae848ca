// Camera motion between consecutive frames for the motion-compensated tracker (SPEC §5,
// docs/tracking.md): from the input's poses, estimated by OpenCV's rgbd odometry, or none.
#pragma once

#include "segcat/core.hpp"

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace segcat {

struct MotionParams {
  // Where the motion comes from: "auto" (the frames' poses when this and the previous frame have
  // one, else odometry), "pose" (poses required: a frame without one is an Error), "odometry"
  // (estimated from the RGB-D frames), "none" (image-space particles, thesis 5.1.1).
  std::string source = "auto";
  // OpenCV rgbd odometry class: "icp" (cv::rgbd::ICPOdometry), "rgbd" (RgbdOdometry, photometric),
  // "fast_icp" (FastICPOdometry). ICP: SPEC §5 and docs/tracking.md measurements.
  std::string odometry = "icp";
  int odometry_width = 160;  // px: frames are downscaled (depth nearest) to this width for odometry
  std::vector<int> odometry_iterations = {7, 7,
                                          7};  // ICP iterations per pyramid level, finest first
  double odometry_min_depth = 0.3;             // m: nearer depth is ignored (Kinect minimum range)
  double odometry_max_depth = 5.0;             // m: farther depth is ignored (Kinect noise ~z²)
  double odometry_max_depth_diff = 0.07;       // m: ICP correspondences further apart are rejected
  double odometry_points_part = 0.5;           // share of the (downscaled) pixels ICP samples
  // Larger estimates are absurd for a hand-held camera between frames and count as failed
  // (OpenCV's own check; TUM keyframes 0.67 s apart move up to ~0.2 m and ~10°).
  double odometry_max_translation = 0.3;  // m per frame
  double odometry_max_rotation = 20.0;    // degrees per frame
};
void to_json(nlohmann::json& j, const MotionParams& p);
void from_json(const nlohmann::json& j, MotionParams& p);

// Where one frame's motion came from ("failed": odometry did not converge or gave an absurd
// result; the frame is tracked without motion).
enum class MotionSource { none, pose, odometry, failed };
const char* motionSourceName(MotionSource source);

// The camera motion from the previous frame into this one: points of the previous camera frame
// map to this camera frame by current_from_previous (set for pose and odometry only).
struct FrameMotion {
  MotionSource source = MotionSource::none;
  std::optional<Eigen::Isometry3d> current_from_previous;
};

// frames.jsonl's "motion": {"source", "current_from_previous": 16 numbers row-major or null}.
nlohmann::json motionToJson(const FrameMotion& motion);

// How many frames took their motion from each source (summary.json's "motion").
struct MotionTally {
  std::int64_t pose = 0, odometry = 0, none = 0, failed = 0;
  void add(const FrameMotion& motion);
  nlohmann::json json(const MotionParams& params) const;  // {"source", "frames": {...}}
};

// Per-frame motion between consecutive frames of one stream, by MotionParams::source. Buffers are
// reused between frames (OpenCV's odometry allocates its pyramids internally: docs/tracking.md).
class MotionEstimator {
 public:
  explicit MotionEstimator(MotionParams params = {});
  ~MotionEstimator();
  MotionEstimator(MotionEstimator&&) noexcept;
  MotionEstimator& operator=(MotionEstimator&&) noexcept;
  const MotionParams& params() const { return params_; }
  bool enabled() const { return params_.source != "none"; }

  // The motion from the previous frame given to estimate() into this one; the first frame (and
  // the first after reset()) has none. Throws Error(frame.name, ...) with source "pose" on a frame
  // without a pose.
  FrameMotion estimate(const RgbdFrame& frame);
  void reset();

  // Frames whose odometry failed since construction.
  std::int64_t failures() const { return failures_; }
  std::int64_t odometryFrames() const { return odometry_frames_; }  // odometry attempted

 private:
  struct Odometry;
  void prepare(const RgbdFrame& frame);  // this frame's downscaled input for odometry
  MotionParams params_;
  std::unique_ptr<Odometry> odometry_;
  std::optional<Eigen::Isometry3d> previous_pose_;
  bool has_previous_ = false;
  Intrinsics previous_intrinsics_;
  std::int64_t failures_ = 0, odometry_frames_ = 0;
};

// One odometry estimate between two frames (tests, benchmarks): current_from_previous, nullopt
// when it failed.
std::optional<Eigen::Isometry3d> estimateOdometry(const RgbdFrame& previous,
                                                  const RgbdFrame& current,
                                                  const MotionParams& params = {});

}  // namespace segcat
