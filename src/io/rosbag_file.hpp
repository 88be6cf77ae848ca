// A ROS 1 bag read through Debian's rosbag_storage (private to segcat_io). ROS 1's message headers
// do not compile as C++20 (they use std::allocator<void>::rebind), so rosbag_file.cpp is the one
// C++17 file of segcat_io and this interface uses plain standard types only, no segcat or ROS ones.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace segcat::io::bag {

// What went wrong, without the bag's path (the caller adds it): "topic /x: ...".
class BagError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One sensor_msgs/Image.
struct ImageMessage {
  double stamp = 0.0;    // s: header.stamp, or the bag's record time when the header's is zero
  std::string encoding;  // rgb8, bgr8, mono8, 16UC1, 32FC1, ...
  std::uint32_t width = 0, height = 0;
  std::uint32_t step = 0;  // bytes per row
  bool big_endian = false;
  std::vector<std::uint8_t> data;  // step * height bytes, as stored (checked by the caller)
};

// The part of a sensor_msgs/CameraInfo segcat uses.
struct CameraInfoMessage {
  std::uint32_t width = 0, height = 0;  // resolution K is given at
  std::array<double, 9> k{};            // row-major 3x3 camera matrix: fx 0 cx / 0 fy cy / 0 0 1
};

// One pose sample: a geometry_msgs/PoseStamped, or one transform of a tf2_msgs/TFMessage.
struct PoseMessage {
  double stamp = 0.0;                // s
  std::string parent;                // header.frame_id
  std::string child;                 // child_frame_id (empty for PoseStamped)
  std::array<double, 3> position{};  // m, in the parent frame
  std::array<double, 4> rotation{};  // quaternion x, y, z, w (parent from child)
};

// A topic of the bag: its message type and count.
struct TopicSummary {
  std::string topic;
  std::string datatype;  // e.g. sensor_msgs/Image
  std::size_t messages = 0;
};

class BagFile {
 public:
  // Opens and indexes the bag; BagError when it is not a readable, indexed ROS 1 bag.
  explicit BagFile(const std::string& path);
  ~BagFile();
  BagFile(const BagFile&) = delete;
  BagFile& operator=(const BagFile&) = delete;

  std::vector<TopicSummary> topics() const;
  // The type of `topic`; nullopt when the bag has no such topic.
  std::optional<std::string> datatype(const std::string& topic) const;

  // Indexes the sensor_msgs/Image messages of `topic` (in bag time order) and returns their stamps;
  // reads only each message's header. BagError when the topic is missing or of another type.
  std::vector<double> imageStamps(const std::string& topic);
  // The i-th message of an indexed image topic.
  ImageMessage readImage(const std::string& topic, std::size_t i) const;

  // The first sensor_msgs/CameraInfo of `topic`; nullopt when the topic is missing or empty.
  std::optional<CameraInfoMessage> firstCameraInfo(const std::string& topic) const;

  // Every pose of a geometry_msgs/PoseStamped or tf2_msgs/TFMessage topic, in bag order.
  std::vector<PoseMessage> poses(const std::string& topic) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace segcat::io::bag
