// ROS 1 bags (docs/input-formats.md "ROS bags"): sensor_msgs/Image colour and depth topics paired
// by stamp as the TUM folders, intrinsics from sensor_msgs/CameraInfo, poses from a PoseStamped
// topic or a chain of tf transforms (with /tf_static). The bag itself is read by rosbag_storage
// behind rosbag_file.hpp.
#include "io/detail.hpp"

#if SEGCAT_WITH_ROSBAG
#include "io/rosbag_file.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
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

// One pose message as parent-from-child (checked: finite, within 1e6 m, non-zero quaternion).
StampedPose checkedPose(const bag::PoseMessage& m, const std::string& path,
                        const std::string& topic) {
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
  return s;
}

void sortByTime(std::vector<StampedPose>& samples) {
  std::stable_sort(samples.begin(), samples.end(), [](const StampedPose& a, const StampedPose& b) {
    return a.timestamp < b.timestamp;
  });
}

std::vector<bag::PoseMessage> poseMessages(const bag::BagFile& file, const std::string& path,
                                           const std::string& topic) {
  try {
    return file.poses(topic);
  } catch (const bag::BagError& e) {
    throw Error(path, e.what());
  }
}

// The tf tree of a tf topic plus the bag's /tf_static: each frame's parent and the transforms
// parent-from-frame over time (tf's rule: a frame has one parent).
class TfTree {
  static constexpr const char* kStaticTopic = "/tf_static";

 private:
  struct Edge {
    std::string parent;
    std::vector<StampedPose> samples;  // parent-from-frame, sorted by time
    bool is_static = false;            // from /tf_static: holds at every time

    std::optional<Eigen::Isometry3d> at(double t) const {
      if (is_static) return samples.back().world_from_camera;
      return poseAt(samples, t);
    }
  };

 public:
  TfTree(const bag::BagFile& file, const std::string& path, const std::string& topic)
      : path_(path) {
    add(poseMessages(file, path, topic), topic, false);
    if (topic != kStaticTopic && file.datatype(kStaticTopic)) {
      add(poseMessages(file, path, kStaticTopic), kStaticTopic, true);
    }
    for (auto& [frame, e] : edges_) sortByTime(e.samples);
  }

  // world_from_camera at `t` for the chain parent → … → child (up from `child` to the frames'
  // common ancestor, then down to `parent`); nullopt when an edge has no transform near `t`.
  class Chain {
   public:
    std::optional<Eigen::Isometry3d> at(double t) const {
      Eigen::Isometry3d ancestor_from_child = Eigen::Isometry3d::Identity();
      for (const Edge* e : up_from_child_) {
        const std::optional<Eigen::Isometry3d> p = e->at(t);
        if (!p) return std::nullopt;
        ancestor_from_child = *p * ancestor_from_child;
      }
      Eigen::Isometry3d ancestor_from_parent = Eigen::Isometry3d::Identity();
      for (const Edge* e : up_from_parent_) {
        const std::optional<Eigen::Isometry3d> p = e->at(t);
        if (!p) return std::nullopt;
        ancestor_from_parent = *p * ancestor_from_parent;
      }
      return ancestor_from_parent.inverse() * ancestor_from_child;
    }

   private:
    friend class TfTree;
    std::vector<const Edge*> up_from_child_, up_from_parent_;
  };

  Chain chain(const std::string& parent, const std::string& child, const std::string& topic) const {
    const std::vector<std::string> above_child = ancestors(child);
    const std::vector<std::string> above_parent = ancestors(parent);
    for (std::size_t i = 0; i < above_child.size(); ++i) {
      const auto common = std::find(above_parent.begin(), above_parent.end(), above_child[i]);
      if (common == above_parent.end()) continue;
      Chain c;
      for (std::size_t k = 0; k < i; ++k) c.up_from_child_.push_back(&edges_.at(above_child[k]));
      for (auto k = above_parent.begin(); k != common; ++k) {
        c.up_from_parent_.push_back(&edges_.at(*k));
      }
      return c;
    }
    std::string frames;
    for (const auto& [frame, edge] : edges_) {
      if (frames.size() > 200) {
        frames += ", ...";
        break;
      }
      frames += (frames.empty() ? "" : ", ") + edge.parent + " -> " + frame;
    }
    throw Error(path_, "pose topic " + topic +
                           (static_present_ ? " and " + std::string(kStaticTopic) + " have"
                                            : std::string(" has")) +
                           " no chain of transforms " + parent + " -> " + child +
                           " (transforms: " + (frames.empty() ? "none" : frames) + ")");
  }

 private:
  void add(const std::vector<bag::PoseMessage>& messages, const std::string& topic,
           bool is_static) {
    static_present_ = static_present_ || is_static;
    for (const bag::PoseMessage& m : messages) {
      const std::string parent = frameId(m.parent), child = frameId(m.child);
      if (parent.empty() || child.empty() || parent == child) continue;
      Edge& e = edges_[child];
      if (e.samples.empty()) {
        e.parent = parent;
        e.is_static = is_static;
      } else if (e.parent != parent) {
        throw Error(path_, "topic " + topic + ": frame " + child + " has two parents, " + e.parent +
                               " and " + parent + " (a tf frame has one)");
      }
      e.samples.push_back(checkedPose(m, path_, topic));
    }
  }

  // `frame`, its parent, its parent's parent, ... up to a root (a cycle ends the walk).
  std::vector<std::string> ancestors(const std::string& frame) const {
    std::vector<std::string> up{frame};
    for (auto e = edges_.find(frame); e != edges_.end() && up.size() <= edges_.size();
         e = edges_.find(e->second.parent)) {
      if (std::find(up.begin(), up.end(), e->second.parent) != up.end()) break;
      up.push_back(e->second.parent);
    }
    return up;
  }

  std::string path_;
  std::map<std::string, Edge> edges_;  // by child frame
  bool static_present_ = false;
};

// World-from-camera at each of `stamps` (nullopt where the topic has no pose near that time).
std::vector<std::optional<Eigen::Isometry3d>> readPoses(const bag::BagFile& file,
                                                        const std::string& path,
                                                        const SourceOptions& options,
                                                        const std::vector<double>& stamps) {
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
  std::vector<std::optional<Eigen::Isometry3d>> poses;
  poses.reserve(stamps.size());
  if (tf) {
    const TfTree tree(file, path, topic);
    const TfTree::Chain chain = tree.chain(parent, child, topic);
    for (double t : stamps) poses.push_back(chain.at(t));
    return poses;
  }
  std::vector<StampedPose> trajectory;
  for (const bag::PoseMessage& m : poseMessages(file, path, topic)) {
    if (parent.empty() || frameId(m.parent) == parent) {
      trajectory.push_back(checkedPose(m, path, topic));
    }
  }
  if (trajectory.empty()) {
    throw Error(path, "pose topic " + topic + " has no " +
                          (parent.empty() ? std::string("poses") : "poses in frame " + parent));
  }
  sortByTime(trajectory);
  for (double t : stamps) poses.push_back(poseAt(trajectory, t));
  return poses;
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
    if (!options.pose_topic.empty()) {
      std::vector<double> stamps;
      for (const Pair& p : pairs_) stamps.push_back(p.timestamp);
      poses_ = readPoses(*file_, path_, options, stamps);
    }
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
    frame.world_from_camera = poses_.empty() ? std::nullopt : poses_[position_];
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
  std::vector<std::optional<Eigen::Isometry3d>> poses_;  // per pair; empty without --pose-topic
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
