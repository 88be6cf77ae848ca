// ROS 1 bags through rosbag_storage (C++17: see rosbag_file.hpp). Messages are decoded by
// serializers of our own that read the wire format of sensor_msgs/Image, sensor_msgs/CameraInfo,
// geometry_msgs/PoseStamped and tf2_msgs/TFMessage (rosbag_storage hands them the message's bytes):
// unlike the generated ones they check every array length against the bytes left before
// allocating, so a corrupt length cannot allocate gigabytes, and an image's header can be read
// without copying its pixels.
#if SEGCAT_WITH_ROSBAG  // built without rosbag_storage: rosbag.cpp says so when a bag is opened
#include "io/rosbag_file.hpp"

#include <console_bridge/console.h>
#include <ros/serialization.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <map>

namespace segcat::io::bag {
namespace {

// Message types whose md5 is not compared by rosbag ("*"): the connection's datatype is checked
// instead (BagFile::Impl::messages), as a bag written by any tool names it.
struct ImageHeaderWire {  // sensor_msgs/Image up to its encoding, no pixels
  double stamp = 0.0;
};
struct ImageWire {
  ImageMessage message;
};
struct CameraInfoWire {
  CameraInfoMessage message;
};
struct PoseStampedWire {
  PoseMessage message;
};
struct TfWire {
  std::vector<PoseMessage> transforms;
};

}  // namespace
}  // namespace segcat::io::bag

namespace ros::message_traits {
#define SEGCAT_WILDCARD_MESSAGE(T)                         \
  template <>                                              \
  struct MD5Sum<T> {                                       \
    static const char* value() { return "*"; }             \
    static const char* value(const T&) { return value(); } \
  };                                                       \
  template <>                                              \
  struct DataType<T> {                                     \
    static const char* value() { return "*"; }             \
    static const char* value(const T&) { return value(); } \
  };                                                       \
  template <>                                              \
  struct Definition<T> {                                   \
    static const char* value() { return ""; }              \
    static const char* value(const T&) { return value(); } \
  };
SEGCAT_WILDCARD_MESSAGE(segcat::io::bag::ImageHeaderWire)
SEGCAT_WILDCARD_MESSAGE(segcat::io::bag::ImageWire)
SEGCAT_WILDCARD_MESSAGE(segcat::io::bag::CameraInfoWire)
SEGCAT_WILDCARD_MESSAGE(segcat::io::bag::PoseStampedWire)
SEGCAT_WILDCARD_MESSAGE(segcat::io::bag::TfWire)
#undef SEGCAT_WILDCARD_MESSAGE
}  // namespace ros::message_traits

namespace segcat::io::bag {
namespace {

using ros::serialization::IStream;

// A length-prefixed array of `element_bytes`-byte elements: its length, checked against the
// bytes left in the message before anything is allocated.
std::uint32_t arrayLength(IStream& s, std::size_t element_bytes, const char* what) {
  std::uint32_t n = 0;
  s.next(n);
  if (static_cast<std::uint64_t>(n) * element_bytes > s.getLength()) {
    throw BagError(std::string(what) + " declares " + std::to_string(n) +
                   " elements, more than the message holds");
  }
  return n;
}

std::string readString(IStream& s, const char* what) {
  const std::uint32_t n = arrayLength(s, 1, what);
  const auto* bytes = reinterpret_cast<const char*>(s.advance(n));
  return std::string(bytes, n);
}

// std_msgs/Header: seq, stamp (sec, nsec), frame_id.
double readHeader(IStream& s, std::string* frame_id) {
  std::uint32_t seq = 0, sec = 0, nsec = 0;
  s.next(seq);
  s.next(sec);
  s.next(nsec);
  std::string id = readString(s, "header.frame_id");
  if (frame_id) *frame_id = std::move(id);
  return static_cast<double>(sec) + static_cast<double>(nsec) * 1e-9;
}

// geometry_msgs/Point (or Vector3) and Quaternion: 7 float64.
void readPose(IStream& s, PoseMessage& p) {
  for (double& v : p.position) s.next(v);
  for (double& v : p.rotation) s.next(v);
}

}  // namespace
}  // namespace segcat::io::bag

namespace ros::serialization {
using segcat::io::bag::arrayLength;
using segcat::io::bag::readHeader;
using segcat::io::bag::readPose;
using segcat::io::bag::readString;

template <>
struct Serializer<segcat::io::bag::ImageHeaderWire> {
  template <typename Stream>
  static void read(Stream& s, segcat::io::bag::ImageHeaderWire& m) {
    m.stamp = readHeader(s, nullptr);
  }
};

template <>
struct Serializer<segcat::io::bag::ImageWire> {
  template <typename Stream>
  static void read(Stream& s, segcat::io::bag::ImageWire& w) {
    segcat::io::bag::ImageMessage& m = w.message;
    m.stamp = readHeader(s, nullptr);
    s.next(m.height);
    s.next(m.width);
    m.encoding = readString(s, "encoding");
    std::uint8_t big_endian = 0;
    s.next(big_endian);
    m.big_endian = big_endian != 0;
    s.next(m.step);
    const std::uint32_t n = arrayLength(s, 1, "data");
    const std::uint8_t* bytes = s.advance(n);
    m.data.assign(bytes, bytes + n);
  }
};

template <>
struct Serializer<segcat::io::bag::CameraInfoWire> {
  template <typename Stream>
  static void read(Stream& s, segcat::io::bag::CameraInfoWire& w) {
    readHeader(s, nullptr);
    s.next(w.message.height);
    s.next(w.message.width);
    readString(s, "distortion_model");
    const std::uint32_t d = arrayLength(s, 8, "D");
    s.advance(d * 8);
    for (double& v : w.message.k) s.next(v);
  }
};

template <>
struct Serializer<segcat::io::bag::PoseStampedWire> {
  template <typename Stream>
  static void read(Stream& s, segcat::io::bag::PoseStampedWire& w) {
    w.message.stamp = readHeader(s, &w.message.parent);
    readPose(s, w.message);
  }
};

template <>
struct Serializer<segcat::io::bag::TfWire> {
  template <typename Stream>
  static void read(Stream& s, segcat::io::bag::TfWire& w) {
    // geometry_msgs/TransformStamped: header (>= 16 bytes), child_frame_id (>= 4), 7 float64.
    const std::uint32_t n = arrayLength(s, 16 + 4 + 56, "transforms");
    w.transforms.resize(n);
    for (segcat::io::bag::PoseMessage& p : w.transforms) {
      p.stamp = readHeader(s, &p.parent);
      p.child = readString(s, "child_frame_id");
      readPose(s, p);
    }
  }
};
}  // namespace ros::serialization

namespace segcat::io::bag {

struct BagFile::Impl {
  rosbag::Bag bag;
  std::map<std::string, std::vector<rosbag::MessageInstance>> images;  // indexed image topics

  // Every message of `topic`, in time order; BagError unless its type is `datatype`.
  std::vector<rosbag::MessageInstance> messages(const std::string& topic,
                                                std::initializer_list<const char*> datatypes) {
    rosbag::View view(bag, rosbag::TopicQuery(topic));
    std::vector<rosbag::MessageInstance> out;
    for (const rosbag::MessageInstance& m : view) {
      bool known = false;
      for (const char* t : datatypes) known = known || m.getDataType() == t;
      if (!known) {
        std::string expected;
        for (const char* t : datatypes)
          expected += (expected.empty() ? "" : " or ") + std::string(t);
        throw BagError("topic " + topic + " has type " + m.getDataType() + " (expected " +
                       expected + ")");
      }
      out.push_back(m);
    }
    return out;
  }
};

namespace {

// Runs `f`, turning rosbag's and ROS serialization's exceptions into BagError with `what`.
template <class F>
auto guarded(const std::string& what, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const BagError& e) {
    throw BagError(what.empty() ? std::string(e.what()) : what + ": " + e.what());
  } catch (const rosbag::BagUnindexedException&) {
    throw BagError(
        "bag is not indexed (truncated or still being recorded; `rosbag reindex` "
        "repairs it)");
  } catch (const std::exception& e) {
    throw BagError((what.empty() ? std::string() : what + ": ") + e.what());
  }
}

double stampOr(double header_stamp, const rosbag::MessageInstance& m) {
  return header_stamp != 0.0 ? header_stamp : m.getTime().toSec();
}

}  // namespace

BagFile::BagFile(const std::string& path) : impl_(std::make_unique<Impl>()) {
  // rosbag_storage logs through console_bridge; our errors say everything in one line.
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE);
  guarded("not a readable ROS 1 bag", [&] { impl_->bag.open(path, rosbag::bagmode::Read); });
}

BagFile::~BagFile() = default;

std::vector<TopicSummary> BagFile::topics() const {
  return guarded("", [&] {
    rosbag::View view(impl_->bag);
    std::map<std::string, TopicSummary> by_topic;
    for (const rosbag::ConnectionInfo* c : view.getConnections()) {
      TopicSummary& t = by_topic[c->topic];
      t.topic = c->topic;
      t.datatype = c->datatype;
    }
    for (auto& [topic, summary] : by_topic) {
      summary.messages = rosbag::View(impl_->bag, rosbag::TopicQuery(topic)).size();
    }
    std::vector<TopicSummary> out;
    for (auto& [topic, summary] : by_topic) out.push_back(summary);
    return out;
  });
}

std::optional<std::string> BagFile::datatype(const std::string& topic) const {
  return guarded("", [&]() -> std::optional<std::string> {
    rosbag::View view(impl_->bag, rosbag::TopicQuery(topic));
    for (const rosbag::ConnectionInfo* c : view.getConnections()) return c->datatype;
    return std::nullopt;
  });
}

std::vector<double> BagFile::imageStamps(const std::string& topic) {
  return guarded("topic " + topic, [&] {
    std::vector<rosbag::MessageInstance> list = impl_->messages(topic, {"sensor_msgs/Image"});
    std::vector<double> stamps;
    stamps.reserve(list.size());
    for (const rosbag::MessageInstance& m : list) {
      stamps.push_back(stampOr(m.instantiate<ImageHeaderWire>()->stamp, m));
    }
    impl_->images[topic] = std::move(list);
    return stamps;
  });
}

ImageMessage BagFile::readImage(const std::string& topic, std::size_t i) const {
  return guarded("topic " + topic + " message " + std::to_string(i), [&] {
    const rosbag::MessageInstance& m = impl_->images.at(topic).at(i);
    ImageMessage image = std::move(m.instantiate<ImageWire>()->message);
    image.stamp = stampOr(image.stamp, m);
    return image;
  });
}

std::optional<CameraInfoMessage> BagFile::firstCameraInfo(const std::string& topic) const {
  return guarded("topic " + topic, [&]() -> std::optional<CameraInfoMessage> {
    rosbag::View view(impl_->bag, rosbag::TopicQuery(topic));
    for (const rosbag::MessageInstance& m : view) {
      if (m.getDataType() != "sensor_msgs/CameraInfo") {
        throw BagError("has type " + m.getDataType() + " (expected sensor_msgs/CameraInfo)");
      }
      return m.instantiate<CameraInfoWire>()->message;
    }
    return std::nullopt;
  });
}

std::vector<PoseMessage> BagFile::poses(const std::string& topic) const {
  return guarded("topic " + topic, [&] {
    std::vector<PoseMessage> out;
    rosbag::View view(impl_->bag, rosbag::TopicQuery(topic));
    for (const rosbag::MessageInstance& m : view) {
      if (m.getDataType() == "geometry_msgs/PoseStamped") {
        PoseMessage p = m.instantiate<PoseStampedWire>()->message;
        p.stamp = stampOr(p.stamp, m);
        out.push_back(std::move(p));
      } else if (m.getDataType() == "tf2_msgs/TFMessage" || m.getDataType() == "tf/tfMessage") {
        const boost::shared_ptr<TfWire> tf = m.instantiate<TfWire>();  // alive for the loop
        for (PoseMessage& p : tf->transforms) out.push_back(std::move(p));
      } else {
        throw BagError("has type " + m.getDataType() +
                       " (expected geometry_msgs/PoseStamped or tf2_msgs/TFMessage)");
      }
    }
    return out;
  });
}

}  // namespace segcat::io::bag
#endif  // SEGCAT_WITH_ROSBAG
