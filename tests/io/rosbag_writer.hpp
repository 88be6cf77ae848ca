// Writes small ROS 1 bags for the tests with rosbag_storage's own writer (rosbag::Bag::write) and
// the generated sensor_msgs/geometry_msgs/tf2_msgs/std_msgs types. Like src/io/rosbag_file.cpp it
// is C++17 behind a plain interface (ROS 1's message headers do not compile as C++20).
#pragma once

#include "io/rosbag_file.hpp"

#include <memory>
#include <string>
#include <vector>

namespace segcat::test::bag {

using io::bag::CameraInfoMessage;
using io::bag::ImageMessage;
using io::bag::PoseMessage;

class BagWriter {
 public:
  enum class Compression { kNone, kLz4, kBz2 };
  explicit BagWriter(const std::string& path, Compression compression = Compression::kNone);
  ~BagWriter();
  BagWriter(const BagWriter&) = delete;
  BagWriter& operator=(const BagWriter&) = delete;

  // Every message is recorded at its stamp (at least 1 ns: rosbag refuses time 0); a zero stamp
  // is written into the header as zero.
  void image(const std::string& topic, const ImageMessage& m);
  void cameraInfo(const std::string& topic, double stamp, const CameraInfoMessage& m);
  void pose(const std::string& topic, const PoseMessage& m);  // geometry_msgs/PoseStamped
  void tf(const std::string& topic, double stamp, const std::vector<PoseMessage>& transforms);
  void text(const std::string& topic, double stamp, const std::string& data);  // std_msgs/String
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace segcat::test::bag
