#include "segcat/motion.hpp"

#include <opencv2/imgproc.hpp>
#include <opencv2/rgbd.hpp>

#include <cmath>
#include <numbers>

namespace segcat {

namespace json_detail {
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(MotionParams, source, odometry, odometry_width,
                                                odometry_iterations, odometry_min_depth,
                                                odometry_max_depth, odometry_max_depth_diff,
                                                odometry_points_part, odometry_max_translation,
                                                odometry_max_rotation)
}  // namespace json_detail

void to_json(nlohmann::json& j, const MotionParams& p) {
  json_detail::to_json(j, p);
}
void from_json(const nlohmann::json& j, MotionParams& p) {
  json_detail::from_json(j, p);
}

const char* motionSourceName(MotionSource source) {
  switch (source) {
    case MotionSource::pose:
      return "pose";
    case MotionSource::odometry:
      return "odometry";
    case MotionSource::failed:
      return "failed";
    case MotionSource::none:
      break;
  }
  return "none";
}

nlohmann::json motionToJson(const FrameMotion& motion) {
  nlohmann::json j = {{"source", motionSourceName(motion.source)}};
  if (motion.current_from_previous) {
    const Eigen::Matrix4d m = motion.current_from_previous->matrix();
    nlohmann::json values = nlohmann::json::array();
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) values.push_back(std::round(m(r, c) * 1e7) / 1e7);
    }
    j["current_from_previous"] = std::move(values);
  } else {
    j["current_from_previous"] = nullptr;
  }
  return j;
}

void MotionTally::add(const FrameMotion& motion) {
  switch (motion.source) {
    case MotionSource::pose:
      ++pose;
      break;
    case MotionSource::odometry:
      ++odometry;
      break;
    case MotionSource::failed:
      ++failed;
      break;
    case MotionSource::none:
      ++none;
      break;
  }
}

nlohmann::json MotionTally::json(const MotionParams& params) const {
  return {{"source", params.source},
          {"odometry", params.odometry},
          {"frames",
           {{"pose", pose}, {"odometry", odometry}, {"none", none}, {"odometry_failed", failed}}}};
}

namespace {

void checkParams(const MotionParams& p) {
  if (p.source != "auto" && p.source != "pose" && p.source != "odometry" && p.source != "none") {
    throw Error("motion", "source must be auto, pose, odometry or none, got '" + p.source + "'");
  }
  if (p.odometry != "icp" && p.odometry != "rgbd" && p.odometry != "fast_icp") {
    throw Error("motion", "odometry must be icp, rgbd or fast_icp, got '" + p.odometry + "'");
  }
  if (p.odometry_width < 16) throw Error("motion", "odometry_width must be at least 16 px");
  if (p.odometry_iterations.empty()) {
    throw Error("motion", "odometry_iterations needs at least one pyramid level");
  }
}

}  // namespace

// The OpenCV odometry and the two frames it compares (previous, current), swapped each frame so
// that the previous frame's pyramids are built once.
struct MotionEstimator::Odometry {
  cv::Ptr<cv::rgbd::Odometry> odometry;
  cv::Ptr<cv::rgbd::OdometryFrame> previous, current;
  cv::Mat gray, depth, rt;  // downscaling scratch and the result
  Intrinsics intrinsics;    // of the downscaled frame the odometry was made for
  bool has_previous = false;

  void make(const MotionParams& p, const Intrinsics& k) {
    intrinsics = k;
    const cv::Mat camera =
        (cv::Mat_<float>(3, 3) << static_cast<float>(k.fx), 0, static_cast<float>(k.cx), 0,
         static_cast<float>(k.fy), static_cast<float>(k.cy), 0, 0, 1);
    const auto min_z = static_cast<float>(p.odometry_min_depth);
    const auto max_z = static_cast<float>(p.odometry_max_depth);
    const auto diff = static_cast<float>(p.odometry_max_depth_diff);
    const auto part = static_cast<float>(p.odometry_points_part);
    if (p.odometry == "rgbd") {
      auto o = cv::rgbd::RgbdOdometry::create(camera, min_z, max_z, diff, p.odometry_iterations, {},
                                              part);
      o->setMaxTranslation(p.odometry_max_translation);
      o->setMaxRotation(p.odometry_max_rotation);
      odometry = o;
    } else if (p.odometry == "fast_icp") {
      odometry =
          cv::rgbd::FastICPOdometry::create(camera, diff, static_cast<float>(30. * CV_PI / 180.),
                                            0.04f, 4.5f, 7, p.odometry_iterations);
    } else {
      auto o =
          cv::rgbd::ICPOdometry::create(camera, min_z, max_z, diff, part, p.odometry_iterations);
      o->setMaxTranslation(p.odometry_max_translation);
      o->setMaxRotation(p.odometry_max_rotation);
      odometry = o;
    }
    previous = cv::rgbd::OdometryFrame::create();
    current = cv::rgbd::OdometryFrame::create();
    has_previous = false;
  }
};

MotionEstimator::MotionEstimator(MotionParams params)
    : params_(std::move(params)), odometry_(std::make_unique<Odometry>()) {
  checkParams(params_);
}
MotionEstimator::~MotionEstimator() = default;
MotionEstimator::MotionEstimator(MotionEstimator&&) noexcept = default;
MotionEstimator& MotionEstimator::operator=(MotionEstimator&&) noexcept = default;

void MotionEstimator::reset() {
  has_previous_ = false;
  previous_pose_.reset();
  odometry_->has_previous = false;
}

void MotionEstimator::prepare(const RgbdFrame& frame) {
  Odometry& o = *odometry_;
  const int width = std::min(params_.odometry_width, frame.depth.cols);
  const int height = static_cast<int>(
      std::lround(static_cast<double>(frame.depth.rows) * width / frame.depth.cols));
  const Intrinsics k = frame.intrinsics.scaled(width, height);
  if (!o.odometry || !(k == o.intrinsics)) o.make(params_, k);
  std::swap(o.previous, o.current);
  cv::rgbd::OdometryFrame& f = *o.current;
  f.releasePyramids();
  if (params_.odometry == "rgbd") {
    cv::cvtColor(frame.color, o.gray, cv::COLOR_BGR2GRAY);
    cv::resize(o.gray, f.image, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  } else {
    f.image.release();
  }
  cv::resize(frame.depth, f.depth, cv::Size(width, height), 0, 0, cv::INTER_NEAREST);
  f.mask.release();
  f.normals.release();
  o.odometry->prepareFrameCache(o.current, cv::rgbd::OdometryFrame::CACHE_ALL);
}

FrameMotion MotionEstimator::estimate(const RgbdFrame& frame) {
  FrameMotion motion;
  if (params_.source == "none") return motion;
  const bool had_previous = has_previous_ && frame.intrinsics == previous_intrinsics_;
  const std::optional<Eigen::Isometry3d> previous_pose = previous_pose_;
  has_previous_ = true;
  previous_intrinsics_ = frame.intrinsics;
  previous_pose_ = frame.world_from_camera;
  if (params_.source == "pose" && !frame.world_from_camera) {
    throw Error(frame.name.empty() ? "frame " + std::to_string(frame.index) : frame.name,
                "no camera pose for --motion pose (use --motion odometry or none)");
  }
  const bool use_pose = params_.source == "pose" ||
                        (params_.source == "auto" && frame.world_from_camera && previous_pose);
  if (use_pose) {
    odometry_->has_previous = false;
    if (!had_previous || !previous_pose) return motion;
    motion.source = MotionSource::pose;
    motion.current_from_previous = frame.world_from_camera->inverse() * *previous_pose;
    return motion;
  }
  // Odometry: this frame against the previous one.
  const bool odometry_previous = odometry_->has_previous && had_previous;
  prepare(frame);
  odometry_->has_previous = true;
  if (!odometry_previous) return motion;
  ++odometry_frames_;
  Odometry& o = *odometry_;
  bool ok = false;
  try {
    ok = o.odometry->compute(o.previous, o.current, o.rt);
  } catch (const cv::Exception&) {
    ok = false;
  }
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  if (ok && o.rt.rows == 4 && o.rt.cols == 4 && o.rt.type() == CV_64F) {
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) t.matrix()(r, c) = o.rt.at<double>(r, c);
    }
    const double angle = Eigen::AngleAxisd(t.rotation()).angle() * 180.0 / std::numbers::pi;
    ok = t.matrix().allFinite() && t.translation().norm() <= params_.odometry_max_translation &&
         angle <= params_.odometry_max_rotation;
  } else {
    ok = false;
  }
  if (!ok) {
    ++failures_;
    motion.source = MotionSource::failed;
    return motion;
  }
  motion.source = MotionSource::odometry;
  motion.current_from_previous = t;
  return motion;
}

std::optional<Eigen::Isometry3d> estimateOdometry(const RgbdFrame& previous,
                                                  const RgbdFrame& current,
                                                  const MotionParams& params) {
  MotionParams p = params;
  p.source = "odometry";
  MotionEstimator estimator(p);
  estimator.estimate(previous);
  const FrameMotion m = estimator.estimate(current);
  return m.current_from_previous;
}

}  // namespace segcat
