// ROS 1 bags (docs/input-formats.md "ROS bags"): sensor_msgs/Image colour and depth topics paired
// by stamp as the TUM folders, intrinsics from sensor_msgs/CameraInfo, poses from a PoseStamped or
// tf topic. The bag itself is read by rosbag_storage behind rosbag_file.hpp.
#include "io/detail.hpp"

#if SEGCAT_WITH_ROSBAG
#include "io/rosbag_file.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#endif

namespace segcat::io {

#if SEGCAT_WITH_ROSBAG
namespace {

constexpr double kBagDepthUnitsPerMetre = 1000.0;  // 16UC1 depth: millimetres (REP 118)

// Topic names compare without a leading '/' for tf frame ids ("/world" = "world").
std::string frameId(const std::string& id) {
  return !id.empty() && id[0] == '/' ? id.substr(1) : id;
}

// "/a (sensor_msgs/Image), /b (...)": what the bag has, for a missing-topic error.
std::string topicList(const bag::BagFile& file) {
  std::string text;
  std::size_t shown = 0;
  const std::vector<bag::TopicSummary> topics = file.topics();
  for (const bag::TopicSummary& t : topics) {
    if (shown++ == 12) {
      text += ", ... (" + std::to_string(topics.size()) + " topics)";
      break;
    }
    text += (text.empty() ? "" : ", ") + t.topic + " (" + t.datatype + ")";
  }
  return text.empty() ? "no topics" : text;
}

// World-from-camera samples of the pose topic, sorted by time.
std::vector<StampedPose> readPoses(const bag::BagFile& file, const std::string& path,
                                   const SourceOptions& options) {
  const std::string& topic = options.pose_topic;
  const std::optional<std::string> type = file.datatype(topic);
  if (!type) {
    throw Error(path, "no pose topic " + topic + " (--pose-topic); the bag has " + topicList(file));
  }
  const bool tf = *type != "geometry_msgs/PoseStamped";
  std::string parent, child;
  if (!options.pose_frames.empty()) {
    const std::size_t comma = options.pose_frames.find(',');
    parent = frameId(options.pose_frames.substr(0, comma));
    child = comma == std::string::npos ? "" : frameId(options.pose_frames.substr(comma + 1));
    if (parent.empty() || child.empty() || child.find(',') != std::string::npos) {
      throw Error("--pose-frames", "expected PARENT,CHILD, got '" + options.pose_frames + "'");
    }
  } else if (tf) {
    throw Error(path, "pose topic " + topic + " is " + *type +
                          ": --pose-frames PARENT,CHILD names the transform to use");
  }
  std::vector<bag::PoseMessage> messages;
  try {
    messages = file.poses(topic);
  } catch (const bag::BagError& e) {
    throw Error(path, e.what());
  }
  std::vector<StampedPose> trajectory;
  for (const bag::PoseMessage& m : messages) {
    bool inverse = false;
    if (tf) {
      const std::string p = frameId(m.parent), c = frameId(m.child);
      if (p == child && c == parent) {
        inverse = true;
      } else if (p != parent || c != child) {
        continue;
      }
    } else if (!parent.empty() && frameId(m.parent) != parent) {
      continue;
    }
    const Eigen::Vector3d t(m.position[0], m.position[1], m.position[2]);
    Eigen::Quaterniond q(m.rotation[3], m.rotation[0], m.rotation[1], m.rotation[2]);
    const bool finite = std::isfinite(m.stamp) && q.coeffs().allFinite();
    if (!finite || !isPlausiblePosition(t) || q.norm() < 1e-6) {
      throw Error(path, "topic " + topic + ": pose at " + std::to_string(m.stamp) +
                            " s is not finite, beyond 1e6 m, or has a zero quaternion");
    }
    q.normalize();
    StampedPose s;
    s.timestamp = m.stamp;
    s.world_from_camera = Eigen::Isometry3d::Identity();
    s.world_from_camera.linear() = q.toRotationMatrix();
    s.world_from_camera.translation() = t;
    if (inverse) s.world_from_camera = s.world_from_camera.inverse();
    trajectory.push_back(s);
  }
  if (trajectory.empty()) {
    throw Error(path, "pose topic " + topic + " has no " +
                          (tf || !parent.empty() ? "transform " + parent + " -> " + child
                                                 : std::string("poses")));
  }
  std::stable_sort(
      trajectory.begin(), trajectory.end(),
      [](const StampedPose& a, const StampedPose& b) { return a.timestamp < b.timestamp; });
  return trajectory;
}

// The CameraInfo's K as intrinsics at its resolution; nullopt when the topic is missing or K is
// all zero (an uncalibrated camera).
std::optional<IntrinsicsSpec> cameraInfoIntrinsics(const bag::BagFile& file,
                                                   const std::string& path,
                                                   const std::string& topic) {
  std::optional<bag::CameraInfoMessage> info;
  try {
    info = file.firstCameraInfo(topic);
  } catch (const bag::BagError& e) {
    throw Error(path, e.what());
  }
  if (!info || (info->k[0] == 0 && info->k[4] == 0)) return std::nullopt;
  IntrinsicsSpec k;
  k.fx = info->k[0];
  k.fy = info->k[4];
  k.cx = info->k[2];
  k.cy = info->k[5];
  k.width = static_cast<int>(std::min<std::uint32_t>(info->width, 1u << 30));
  k.height = static_cast<int>(std::min<std::uint32_t>(info->height, 1u << 30));
  if (k.width == 0 || k.height == 0) k.width = k.height = 0;
  return checkedIntrinsics(k, path + " " + topic);
}

// Checks an image's size fields against its data; the bytes per pixel of its encoding.
void checkImage(const bag::ImageMessage& m, int bytes_per_pixel, const std::string& path,
                const std::string& topic) {
  const std::string where = "topic " + topic + ": " + m.encoding + " image ";
  if (m.width == 0 || m.height == 0 || static_cast<double>(m.width) * m.height > kMaxImagePixels) {
    throw Error(path, where + std::to_string(m.width) + "x" + std::to_string(m.height) +
                          " (at most " + std::to_string(static_cast<int>(kMaxImagePixels / 1e6)) +
                          " million pixels are read)");
  }
  if (static_cast<std::uint64_t>(m.step) < static_cast<std::uint64_t>(m.width) * bytes_per_pixel) {
    throw Error(path, where + "step " + std::to_string(m.step) + " is less than width " +
                          std::to_string(m.width) + " x " + std::to_string(bytes_per_pixel) +
                          " bytes");
  }
  if (m.data.size() != static_cast<std::uint64_t>(m.step) * m.height) {
    throw Error(path, where + "holds " + std::to_string(m.data.size()) + " bytes, not step " +
                          std::to_string(m.step) + " x height " + std::to_string(m.height));
  }
}

// A cv::Mat over the message's pixels (no copy).
cv::Mat wrap(const bag::ImageMessage& m, int type) {
  return cv::Mat(static_cast<int>(m.height), static_cast<int>(m.width), type,
                 const_cast<std::uint8_t*>(m.data.data()), m.step);
}

class BagSource final : public FrameSource {
 public:
  BagSource(const fs::path& path, const SourceOptions& options)
      : path_(path.string()),
        color_topic_(options.color_topic),
        depth_topic_(options.depth_topic),
        decoding_(depthDecoding(options, kBagDepthUnitsPerMetre)) {
    requireRegularFile(path_, "ROS bag");
    try {
      file_ = std::make_unique<bag::BagFile>(path_);
    } catch (const bag::BagError& e) {
      throw Error(path_, e.what());
    }
    const std::vector<double> color = imageStamps(color_topic_, "--color-topic");
    const std::vector<double> depth = imageStamps(depth_topic_, "--depth-topic");
    for (const auto& [i, j] : associateByTime(color, depth)) pairs_.push_back({i, j, color[i]});
    if (pairs_.empty()) {
      throw Error(path_, "no " + color_topic_ + " and " + depth_topic_ +
                             " stamps within 0.02 s of each other");
    }
    std::optional<IntrinsicsSpec> k =
        chooseIntrinsics(options, {}, cameraInfoIntrinsics(*file_, path_, options.info_topic));
    if (!k) {
      warnings_.add(path_ + ": no intrinsics (no " + options.info_topic +
                    " CameraInfo with a K matrix); using the PrimeSense default fx=fy=525 "
                    "cx=319.5 cy=239.5 (pass --info-topic, --intrinsics or --intrinsics-file)");
      k = primeSenseDefault();
    }
    intrinsics_ = *k;
    if (!options.pose_topic.empty()) trajectory_ = readPoses(*file_, path_, options);
  }

  bool next(RgbdFrame& frame) override {
    if (position_ >= pairs_.size()) return false;
    const Pair& p = pairs_[position_];
    readColor(p.color, frame.color);
    readDepth(p.depth, frame.depth);
    if (frame.color.size() != frame.depth.size()) {
      throw Error(path_, "topic " + depth_topic_ + ": depth " + std::to_string(frame.depth.cols) +
                             "x" + std::to_string(frame.depth.rows) + " does not match colour " +
                             std::to_string(frame.color.cols) + "x" +
                             std::to_string(frame.color.rows) + " (" + color_topic_ + ")");
    }
    frame.intrinsics = intrinsics_.forImage(frame.color.cols, frame.color.rows);
    frame.timestamp = p.timestamp;
    frame.world_from_camera = trajectory_.empty() ? std::nullopt : poseAt(trajectory_, p.timestamp);
    char name[32];
    std::snprintf(name, sizeof name, "%.6f", p.timestamp);  // as TUM's rgb/ file names
    frame.name = name;
    frame.index = static_cast<int>(position_);
    ++position_;
    return true;
  }

  bool skip() override {
    if (position_ >= pairs_.size()) return false;
    ++position_;
    return true;
  }

  std::optional<std::size_t> size() const override { return pairs_.size(); }
  std::string name() const override { return path_; }
  std::string format() const override { return "rosbag"; }
  std::vector<std::string> warnings() const override { return warnings_.all(); }
  std::string intrinsicsOrigin() const override { return intrinsics_.origin; }

 private:
  struct Pair {
    std::size_t color, depth;  // message indices on the two topics
    double timestamp;          // s, the colour stamp
  };

  std::vector<double> imageStamps(const std::string& topic, const char* flag) {
    if (!file_->datatype(topic)) {
      throw Error(path_, "no topic " + topic + " (" + flag + "); the bag has " + topicList(*file_));
    }
    std::vector<double> stamps;
    try {
      stamps = file_->imageStamps(topic);
    } catch (const bag::BagError& e) {
      throw Error(path_, e.what());
    }
    if (stamps.empty()) throw Error(path_, "topic " + topic + " has no messages");
    return stamps;
  }

  bag::ImageMessage read(const std::string& topic, std::size_t i) const {
    try {
      return file_->readImage(topic, i);
    } catch (const bag::BagError& e) {
      throw Error(path_, e.what());
    }
  }

  void readColor(std::size_t i, cv::Mat& color) {
    const bag::ImageMessage m = read(color_topic_, i);
    if (m.encoding == "bgr8" || m.encoding == "rgb8") {
      checkImage(m, 3, path_, color_topic_);
      if (m.encoding == "bgr8") {
        wrap(m, CV_8UC3).copyTo(color);
      } else {
        cv::cvtColor(wrap(m, CV_8UC3), color, cv::COLOR_RGB2BGR);
      }
    } else if (m.encoding == "mono8") {
      checkImage(m, 1, path_, color_topic_);
      cv::cvtColor(wrap(m, CV_8UC1), color, cv::COLOR_GRAY2BGR);
    } else {
      throw Error(path_, "topic " + color_topic_ + ": colour encoding '" + m.encoding +
                             "' is not supported (expected rgb8, bgr8 or mono8)");
    }
  }

  void readDepth(std::size_t i, cv::Mat& depth) {
    const bag::ImageMessage m = read(depth_topic_, i);
    const bool u16 = m.encoding == "16UC1";
    if (!u16 && m.encoding != "32FC1") {
      throw Error(path_, "topic " + depth_topic_ + ": depth encoding '" + m.encoding +
                             "' is not supported (expected 16UC1 or 32FC1)");
    }
    if (m.big_endian) {
      throw Error(path_, "topic " + depth_topic_ + ": big-endian " + m.encoding +
                             " depth is not supported");
    }
    checkImage(m, u16 ? 2 : 4, path_, depth_topic_);
    decoder_.convertDepth(wrap(m, u16 ? CV_16UC1 : CV_32FC1), decoding_, depth,
                          path_ + " " + depth_topic_);
  }

  std::string path_;
  std::string color_topic_, depth_topic_;
  DepthDecoding decoding_;
  std::unique_ptr<bag::BagFile> file_;
  std::vector<Pair> pairs_;
  IntrinsicsSpec intrinsics_;
  std::vector<StampedPose> trajectory_;
  Warnings warnings_;
  ImageDecoder decoder_;
  std::size_t position_ = 0;
};

}  // namespace

std::unique_ptr<FrameSource> openRosbag(const fs::path& file, const SourceOptions& options) {
  return std::make_unique<BagSource>(file, options);
}

#else

std::unique_ptr<FrameSource> openRosbag(const fs::path& file, const SourceOptions&) {
  throw Error(file.string(),
              "ROS bag input needs segcat built with rosbag_storage (SEGCAT_WITH_ROSBAG; "
              "scripts/install-deps.sh installs it)");
}

#endif

}  // namespace segcat::io
