// rosbag_writer.hpp through rosbag::Bag::write (C++17).
#if SEGCAT_WITH_ROSBAG
#include "io/rosbag_writer.hpp"

#include <geometry_msgs/PoseStamped.h>
#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/String.h>
#include <tf2_msgs/TFMessage.h>

#include <algorithm>

namespace segcat::test::bag {
namespace {

ros::Time rosTime(double seconds) {
  return seconds > 0 ? ros::Time(seconds) : ros::Time();
}
ros::Time recordTime(double seconds) {
  return std::max(rosTime(seconds), ros::TIME_MIN);
}

void fill(geometry_msgs::Pose& pose, const PoseMessage& m) {
  pose.position.x = m.position[0];
  pose.position.y = m.position[1];
  pose.position.z = m.position[2];
  pose.orientation.x = m.rotation[0];
  pose.orientation.y = m.rotation[1];
  pose.orientation.z = m.rotation[2];
  pose.orientation.w = m.rotation[3];
}

}  // namespace

struct BagWriter::Impl {
  rosbag::Bag bag;
};

BagWriter::BagWriter(const std::string& path, Compression compression)
    : impl_(std::make_unique<Impl>()) {
  impl_->bag.open(path, rosbag::bagmode::Write);
  impl_->bag.setCompression(compression == Compression::kLz4   ? rosbag::compression::LZ4
                            : compression == Compression::kBz2 ? rosbag::compression::BZ2
                                                               : rosbag::compression::Uncompressed);
}

BagWriter::~BagWriter() = default;

void BagWriter::image(const std::string& topic, const ImageMessage& m) {
  sensor_msgs::Image msg;
  msg.header.stamp = rosTime(m.stamp);
  msg.header.frame_id = "camera_rgb_optical_frame";
  msg.width = m.width;
  msg.height = m.height;
  msg.encoding = m.encoding;
  msg.is_bigendian = m.big_endian ? 1 : 0;
  msg.step = m.step;
  msg.data = m.data;
  impl_->bag.write(topic, recordTime(m.stamp), msg);
}

void BagWriter::cameraInfo(const std::string& topic, double stamp, const CameraInfoMessage& m) {
  sensor_msgs::CameraInfo msg;
  msg.header.stamp = rosTime(stamp);
  msg.width = m.width;
  msg.height = m.height;
  msg.distortion_model = "plumb_bob";
  msg.D = {0.1, -0.2, 0.0, 0.0, 0.05};
  std::copy(m.k.begin(), m.k.end(), msg.K.begin());
  impl_->bag.write(topic, recordTime(stamp), msg);
}

void BagWriter::pose(const std::string& topic, const PoseMessage& m) {
  geometry_msgs::PoseStamped msg;
  msg.header.stamp = rosTime(m.stamp);
  msg.header.frame_id = m.parent;
  fill(msg.pose, m);
  impl_->bag.write(topic, recordTime(m.stamp), msg);
}

void BagWriter::tf(const std::string& topic, double stamp,
                   const std::vector<PoseMessage>& transforms) {
  tf2_msgs::TFMessage msg;
  for (const PoseMessage& m : transforms) {
    geometry_msgs::TransformStamped t;
    t.header.stamp = rosTime(m.stamp);
    t.header.frame_id = m.parent;
    t.child_frame_id = m.child;
    t.transform.translation.x = m.position[0];
    t.transform.translation.y = m.position[1];
    t.transform.translation.z = m.position[2];
    t.transform.rotation.x = m.rotation[0];
    t.transform.rotation.y = m.rotation[1];
    t.transform.rotation.z = m.rotation[2];
    t.transform.rotation.w = m.rotation[3];
    msg.transforms.push_back(t);
  }
  impl_->bag.write(topic, recordTime(stamp), msg);
}

void BagWriter::text(const std::string& topic, double stamp, const std::string& data) {
  std_msgs::String msg;
  msg.data = data;
  impl_->bag.write(topic, recordTime(stamp), msg);
}

void BagWriter::close() {
  impl_->bag.close();
}

}  // namespace segcat::test::bag
#endif  // SEGCAT_WITH_ROSBAG
