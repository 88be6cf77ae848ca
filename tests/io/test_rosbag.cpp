// ROS 1 bags (src/io/rosbag.cpp): small bags written here with rosbag_storage's writer are read
// back exactly — pixels of every encoding, depth conversion, CameraInfo intrinsics, pairing by
// stamp, poses from PoseStamped and tf — and bad bags are one-line errors naming the bag and topic.
#include "io/detail.hpp"
#include "io_test_helpers.hpp"
#include "test_support.hpp"

#if SEGCAT_WITH_ROSBAG
#include "io/rosbag_writer.hpp"
#endif

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

namespace segcat {
namespace {

namespace fs = std::filesystem;

#if SEGCAT_WITH_ROSBAG

using test::readAll;
using test::bag::BagWriter;
using test::bag::CameraInfoMessage;
using test::bag::ImageMessage;
using test::bag::PoseMessage;

const std::string kColor = "/camera/rgb/image_color";
const std::string kDepth = "/camera/depth/image";
const std::string kInfo = "/camera/rgb/camera_info";

constexpr int kW = 4, kH = 3;

// The header of a kW × kH image message without padding; its pixels are the caller's.
ImageMessage imageHeader(double stamp, const char* encoding, int bytes_per_pixel) {
  ImageMessage m;
  m.stamp = stamp;
  m.encoding = encoding;
  m.width = kW;
  m.height = kH;
  m.step = kW * bytes_per_pixel;
  return m;
}

// rgb8 pixel (r, c) of frame `f`: R = 10f + c, G = 100 + r, B = 200 + c + r.
ImageMessage rgb8(double stamp, int f) {
  ImageMessage m = imageHeader(stamp, "rgb8", 3);
  for (int r = 0; r < kH; ++r) {
    for (int c = 0; c < kW; ++c) {
      m.data.push_back(static_cast<std::uint8_t>(10 * f + c));
      m.data.push_back(static_cast<std::uint8_t>(100 + r));
      m.data.push_back(static_cast<std::uint8_t>(200 + c + r));
    }
  }
  return m;
}

// 16UC1 depth: every pixel `mm`, except pixel (0, 0) = 0 and (0, 1) = 65535 (no reading).
ImageMessage depth16(double stamp, std::uint16_t mm) {
  ImageMessage m = imageHeader(stamp, "16UC1", 2);
  for (int i = 0; i < kW * kH; ++i) {
    const std::uint16_t v = i == 0 ? 0 : i == 1 ? 65535 : mm;
    m.data.push_back(static_cast<std::uint8_t>(v & 0xFF));
    m.data.push_back(static_cast<std::uint8_t>(v >> 8));
  }
  return m;
}

// 32FC1 depth from row-major metres.
ImageMessage depth32(double stamp, const std::vector<float>& metres) {
  ImageMessage m = imageHeader(stamp, "32FC1", 4);
  m.data.resize(metres.size() * 4);
  std::memcpy(m.data.data(), metres.data(), m.data.size());
  return m;
}

CameraInfoMessage info(double fx, double fy, double cx, double cy) {
  CameraInfoMessage k;
  k.width = kW;
  k.height = kH;
  k.k = {fx, 0, cx, 0, fy, cy, 0, 0, 1};
  return k;
}

PoseMessage pose(double stamp, double x, const std::string& parent = "world",
                 const std::string& child = "") {
  PoseMessage p;
  p.stamp = stamp;
  p.parent = parent;
  p.child = child;
  p.position = {x, 2.0, 3.0};
  p.rotation = {0.0, 0.0, std::sin(0.25), std::cos(0.25)};  // 0.5 rad about z
  return p;
}

// Two frames at 1.0 and 1.1 s, rgb8 + 16UC1 (1500 mm, 2500 mm), CameraInfo 500/510/1.5/1.
void writeSimpleBagMessages(BagWriter& w) {
  w.cameraInfo(kInfo, 1.0, info(500, 510, 1.5, 1.0));
  w.image(kColor, rgb8(1.0, 0));
  w.image(kDepth, depth16(1.004, 1500));
  w.image(kColor, rgb8(1.1, 1));
  w.image(kDepth, depth16(1.098, 2500));
}

void writeSimpleBag(const fs::path& file,
                    BagWriter::Compression compression = BagWriter::Compression::kNone) {
  BagWriter w(file.string(), compression);
  writeSimpleBagMessages(w);
  w.close();
}

void expectSimpleFrames(const std::vector<RgbdFrame>& frames) {
  ASSERT_EQ(frames.size(), 2u);
  for (int f = 0; f < 2; ++f) {
    const RgbdFrame& frame = frames[static_cast<std::size_t>(f)];
    ASSERT_EQ(frame.color.type(), CV_8UC3);
    ASSERT_EQ(frame.depth.type(), CV_32F);
    ASSERT_EQ(frame.color.size(), cv::Size(kW, kH));
    for (int r = 0; r < kH; ++r) {
      for (int c = 0; c < kW; ++c) {
        const cv::Vec3b bgr = frame.color.at<cv::Vec3b>(r, c);
        EXPECT_EQ(bgr[2], 10 * f + c);
        EXPECT_EQ(bgr[1], 100 + r);
        EXPECT_EQ(bgr[0], 200 + c + r);
        const float expected = r == 0 && c < 2 ? 0.f : (f == 0 ? 1.5f : 2.5f);
        EXPECT_EQ(frame.depth.at<float>(r, c), expected) << r << "," << c;
      }
    }
    EXPECT_DOUBLE_EQ(frame.intrinsics.fx, 500);
    EXPECT_DOUBLE_EQ(frame.intrinsics.fy, 510);
    EXPECT_DOUBLE_EQ(frame.intrinsics.cx, 1.5);
    EXPECT_DOUBLE_EQ(frame.intrinsics.cy, 1.0);
    EXPECT_EQ(frame.index, f);
    EXPECT_FALSE(frame.world_from_camera.has_value());
  }
  EXPECT_NEAR(frames[0].timestamp, 1.0, 1e-9);
  EXPECT_NEAR(frames[1].timestamp, 1.1, 1e-9);
  EXPECT_EQ(frames[0].name, "1.000000");
  EXPECT_EQ(frames[1].name, "1.100000");
}

TEST(Rosbag, Rgb8And16UC1MillimetresAndCameraInfoAreReadExactly) {
  const test::TempDir tmp;
  const fs::path file = tmp / "simple.bag";
  writeSimpleBag(file);
  const auto source = openSource(file.string(), {});
  EXPECT_EQ(source->format(), "rosbag");
  EXPECT_EQ(source->name(), file.string());
  EXPECT_EQ(source->size(), 2u);
  EXPECT_EQ(source->intrinsicsOrigin(), file.string() + " " + kInfo);
  EXPECT_TRUE(source->warnings().empty());
  expectSimpleFrames(readAll(*source));
}

TEST(Rosbag, Lz4AndBz2CompressedBagsReadTheSame) {
  const test::TempDir tmp;
  for (const auto c : {BagWriter::Compression::kLz4, BagWriter::Compression::kBz2}) {
    const fs::path file = tmp / (c == BagWriter::Compression::kLz4 ? "lz4.bag" : "bz2.bag");
    writeSimpleBag(file, c);
    const auto source = openSource(file.string(), {});
    expectSimpleFrames(readAll(*source));
  }
}

TEST(Rosbag, Bgr8Mono8And32FC1WithNanAreConverted) {
  const test::TempDir tmp;
  const fs::path file = tmp / "enc.bag";
  {
    BagWriter w(file.string());
    ImageMessage bgr = rgb8(2.0, 0);
    bgr.encoding = "bgr8";  // the same bytes now mean B, G, R
    w.image("/c", bgr);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float inf = std::numeric_limits<float>::infinity();
    w.image("/d", depth32(2.0, {nan, inf, -1.f, 0.f, 0.5f, 1.25f, 3.f, 4.f, 5.f, 6.f, 7.f, 8.f}));
    ImageMessage mono;
    mono.stamp = 3.0;
    mono.encoding = "mono8";
    mono.width = kW;
    mono.height = kH;
    mono.step = kW + 2;  // padded rows
    for (int i = 0; i < static_cast<int>(mono.step) * kH; ++i) {
      mono.data.push_back(static_cast<std::uint8_t>(i));
    }
    w.image("/c", mono);
    w.image("/d", depth32(3.0, std::vector<float>(kW * kH, 0.75f)));
    w.close();
  }
  SourceOptions o;
  o.color_topic = "/c";
  o.depth_topic = "/d";
  o.intrinsics = std::array<double, 4>{100, 100, 2, 1.5};
  const auto source = openSource(file.string(), o);
  EXPECT_EQ(source->intrinsicsOrigin(), "--intrinsics");
  const std::vector<RgbdFrame> frames = readAll(*source);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].color.at<cv::Vec3b>(2, 3), cv::Vec3b(3, 102, 205));
  const float expected[] = {0, 0, 0, 0, 0.5f, 1.25f, 3, 4, 5, 6, 7, 8};
  for (int i = 0; i < kW * kH; ++i) {
    EXPECT_EQ(frames[0].depth.at<float>(i / kW, i % kW), expected[i]) << i;
  }
  EXPECT_DOUBLE_EQ(frames[0].intrinsics.fx, 100);
  for (int r = 0; r < kH; ++r) {
    for (int c = 0; c < kW; ++c) {
      const auto v = static_cast<std::uint8_t>(r * (kW + 2) + c);
      EXPECT_EQ(frames[1].color.at<cv::Vec3b>(r, c), cv::Vec3b(v, v, v));
      EXPECT_EQ(frames[1].depth.at<float>(r, c), 0.75f);
    }
  }
}

TEST(Rosbag, DepthScaleAndIntrinsicsFileOverrideTheBag) {
  const test::TempDir tmp;
  const fs::path file = tmp / "simple.bag";
  writeSimpleBag(file);
  test::writeText(tmp / "k.txt", "300 301 2 1.5\n");
  SourceOptions o;
  o.depth_scale = 5000;
  o.intrinsics_file = (tmp / "k.txt").string();
  const std::vector<RgbdFrame> frames = readAll(*openSource(file.string(), o));
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].depth.at<float>(1, 1), 1500.f / 5000.f);
  EXPECT_DOUBLE_EQ(frames[1].intrinsics.fx, 300);
  EXPECT_DOUBLE_EQ(frames[1].intrinsics.cy, 1.5);
}

TEST(Rosbag, CameraInfoAtAnotherResolutionIsScaledAndMissingInfoWarns) {
  const test::TempDir tmp;
  const fs::path file = tmp / "info.bag";
  {
    BagWriter w(file.string());
    CameraInfoMessage k = info(1000, 1000, 3, 2);
    k.width = 2 * kW;
    k.height = 2 * kH;
    w.cameraInfo("/info2x", 1.0, k);
    w.image(kColor, rgb8(1.0, 0));
    w.image(kDepth, depth16(1.0, 1000));
    w.close();
  }
  SourceOptions o;
  o.info_topic = "/info2x";
  const std::vector<RgbdFrame> scaled = readAll(*openSource(file.string(), o));
  ASSERT_EQ(scaled.size(), 1u);
  EXPECT_DOUBLE_EQ(scaled[0].intrinsics.fx, 500);
  const auto source = openSource(file.string(), {});  // no /camera/rgb/camera_info
  ASSERT_EQ(source->warnings().size(), 1u);
  EXPECT_NE(source->warnings()[0].find(kInfo), std::string::npos) << source->warnings()[0];
  EXPECT_EQ(source->intrinsicsOrigin(), "PrimeSense default");
}

TEST(Rosbag, ColourAndDepthPairByNearestStampWithinTwentyMilliseconds) {
  const test::TempDir tmp;
  const fs::path file = tmp / "pairs.bag";
  {
    BagWriter w(file.string());
    // Colour 1.0, 1.1, 1.2, 1.3; depth 0.985 (15 ms), 1.13 (30 ms from 1.1: unpaired), 1.193
    // and 1.204 (7 and 4 ms from 1.2: the nearer wins), none near 1.3. Depth mm = 1000 + 100 j.
    const double depth_times[] = {0.985, 1.13, 1.193, 1.204};
    for (int j = 0; j < 4; ++j) {
      w.image(kDepth, depth16(depth_times[j], static_cast<std::uint16_t>(1000 + 100 * j)));
    }
    for (int f = 0; f < 4; ++f) w.image(kColor, rgb8(1.0 + 0.1 * f, f));
    w.close();
  }
  const std::vector<RgbdFrame> frames = readAll(*openSource(file.string(), {}));
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_NEAR(frames[0].timestamp, 1.0, 1e-9);
  EXPECT_EQ(frames[0].depth.at<float>(2, 2), 1.0f);
  EXPECT_EQ(frames[0].color.at<cv::Vec3b>(0, 0)[2], 0);
  EXPECT_NEAR(frames[1].timestamp, 1.2, 1e-9);
  EXPECT_EQ(frames[1].depth.at<float>(2, 2), 1.3f);  // 1.204
  EXPECT_EQ(frames[1].color.at<cv::Vec3b>(0, 0)[2], 20);
  EXPECT_EQ(frames[0].index, 0);
  EXPECT_EQ(frames[1].index, 1);
}

TEST(Rosbag, StartStepCountSkipWithoutDecoding) {
  const test::TempDir tmp;
  const fs::path file = tmp / "skip.bag";
  {
    BagWriter w(file.string());
    for (int f = 0; f < 5; ++f) {
      ImageMessage c = rgb8(1.0 + f, f);
      if (f % 2 == 1) c.encoding = "yuv422";  // undecodable: read only if not skipped
      w.image(kColor, c);
      w.image(kDepth, depth16(1.0 + f, static_cast<std::uint16_t>(1000 + f)));
    }
    w.close();
  }
  SourceOptions o;
  o.step = 2;
  const auto source = openSource(file.string(), o);
  EXPECT_EQ(source->size(), 3u);
  const std::vector<RgbdFrame> frames = readAll(*source);
  ASSERT_EQ(frames.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(frames[static_cast<std::size_t>(k)].index, 2 * k);
    EXPECT_EQ(frames[static_cast<std::size_t>(k)].color.at<cv::Vec3b>(0, 0)[2], 20 * k);
  }
  o.step = 1;
  o.start = 1;
  o.count = 1;
  try {
    readAll(*openSource(file.string(), o));
    FAIL() << "yuv422 colour was read";
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), file.string());
    EXPECT_NE(std::string(e.what()).find("topic " + kColor + ": colour encoding 'yuv422'"),
              std::string::npos)
        << e.what();
  }
}

Eigen::Isometry3d expectedPose(double x) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(x, 2, 3);
  return t;
}

TEST(Rosbag, PosesFromPoseStampedAreInterpolatedToFrameTimes) {
  const test::TempDir tmp;
  const fs::path file = tmp / "poses.bag";
  {
    BagWriter w(file.string());
    w.pose("/pose", pose(0.95, 1.0));
    w.pose("/pose", pose(1.05, 2.0));
    w.pose("/pose", pose(1.1, 3.0));
    writeSimpleBagMessages(w);
    w.close();
  }
  SourceOptions o;
  o.pose_topic = "/pose";
  const std::vector<RgbdFrame> frames = readAll(*openSource(file.string(), o));
  ASSERT_EQ(frames.size(), 2u);
  ASSERT_TRUE(frames[0].world_from_camera && frames[1].world_from_camera);
  EXPECT_TRUE(frames[0].world_from_camera->isApprox(expectedPose(1.5), 1e-9));
  EXPECT_TRUE(frames[1].world_from_camera->isApprox(expectedPose(3.0), 1e-9));
}

TEST(Rosbag, PosesFromTfTakeTheNamedTransformOrItsInverse) {
  const test::TempDir tmp;
  const fs::path file = tmp / "tf.bag";
  {
    BagWriter w(file.string());
    for (double t : {1.0, 1.1}) {
      PoseMessage other = pose(t, 9.0, "/kinect", "openni_rgb_optical_frame");
      w.tf("/tf", t, {other, pose(t, 10 * t, "/world", "kinect")});
    }
    writeSimpleBagMessages(w);
    w.close();
  }
  SourceOptions o;
  o.pose_topic = "/tf";
  try {
    openSource(file.string(), o);
    FAIL() << "tf without --pose-frames was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), file.string());
    EXPECT_NE(std::string(e.what()).find("--pose-frames"), std::string::npos) << e.what();
  }
  o.pose_frames = "world,/kinect";
  std::vector<RgbdFrame> frames = readAll(*openSource(file.string(), o));
  ASSERT_EQ(frames.size(), 2u);
  ASSERT_TRUE(frames[1].world_from_camera.has_value());
  EXPECT_TRUE(frames[0].world_from_camera->isApprox(expectedPose(10.0), 1e-9));
  EXPECT_TRUE(frames[1].world_from_camera->isApprox(expectedPose(11.0), 1e-9));
  o.pose_frames = "kinect,world";  // the inverse of the recorded transform
  frames = readAll(*openSource(file.string(), o));
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_TRUE(frames[1].world_from_camera->isApprox(expectedPose(11.0).inverse(), 1e-9));
  o.pose_frames = "world,camera";
  try {
    openSource(file.string(), o);
    FAIL() << "a missing transform was accepted";
  } catch (const Error& e) {
    EXPECT_NE(
        std::string(e.what()).find("pose topic /tf has no chain of transforms world -> camera"),
        std::string::npos)
        << e.what();
  }
}

// A TUM-like tree: world -> kinect (motion capture, 10 Hz here), kinect -> openni_camera (on /tf
// once), openni_camera -> openni_rgb_optical_frame and -> openni_depth_frame (/tf_static).
TEST(Rosbag, TfChainsAreComposedWithTfStaticAtEachFrameTime) {
  const test::TempDir tmp;
  const fs::path file = tmp / "chain.bag";
  PoseMessage kinect_camera = pose(1.0, 0.0, "kinect", "/openni_camera");
  kinect_camera.position = {0.0, 0.1, 0.0};
  kinect_camera.rotation = {0.0, std::sin(0.1), 0.0, std::cos(0.1)};  // 0.2 rad about y
  PoseMessage optical = pose(0.0, 0.0, "openni_camera", "openni_rgb_optical_frame");
  optical.position = {0.0, -0.02, 0.0};
  optical.rotation = {-0.5, 0.5, -0.5, 0.5};  // x right, y down, z forward (REP 103)
  PoseMessage depth_frame = pose(0.0, 0.0, "openni_camera", "openni_depth_frame");
  depth_frame.position = {0.0, -0.045, 0.0};
  depth_frame.rotation = {0.0, 0.0, 0.0, 1.0};
  {
    BagWriter w(file.string());
    w.tf("/tf_static", 0.5, {optical, depth_frame});
    for (double t : {0.95, 1.05, 1.15}) w.tf("/tf", t, {pose(t, 10 * t, "/world", "kinect")});
    w.tf("/tf", 1.0, {kinect_camera});
    writeSimpleBagMessages(w);
    w.close();
  }
  const auto transform = [](const PoseMessage& m) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = Eigen::Quaterniond(m.rotation[3], m.rotation[0], m.rotation[1], m.rotation[2])
                     .toRotationMatrix();
    t.translation() = Eigen::Vector3d(m.position[0], m.position[1], m.position[2]);
    return t;
  };
  SourceOptions o;
  o.pose_topic = "/tf";
  o.pose_frames = "/world,openni_rgb_optical_frame";
  std::vector<RgbdFrame> frames = readAll(*openSource(file.string(), o));
  ASSERT_EQ(frames.size(), 2u);
  ASSERT_TRUE(frames[0].world_from_camera.has_value());
  // world -> kinect interpolated at 1.0 s (x = 10); the others as recorded.
  EXPECT_TRUE(frames[0].world_from_camera->isApprox(
      expectedPose(10.0) * transform(kinect_camera) * transform(optical), 1e-9));
  // kinect -> openni_camera was sent once, at 1.0 s: at 1.1 s (0.1 s later, more than the 0.02 s
  // a lone sample is used for) the chain is broken and the frame has no pose.
  EXPECT_FALSE(frames[1].world_from_camera.has_value());

  // Across the tree: up from the depth frame to openni_camera, down to the optical frame.
  o.pose_frames = "openni_rgb_optical_frame,openni_depth_frame";
  frames = readAll(*openSource(file.string(), o));
  ASSERT_TRUE(frames[1].world_from_camera.has_value());
  EXPECT_TRUE(frames[1].world_from_camera->isApprox(
      transform(optical).inverse() * transform(depth_frame), 1e-9));

  // Frames of two trees, and a frame with two parents, are one-line errors.
  o.pose_frames = "world,elsewhere";
  const std::string unknown = [&] {
    try {
      openSource(file.string(), o);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  }();
  EXPECT_NE(unknown.find("pose topic /tf and /tf_static have no chain of transforms world -> "
                         "elsewhere (transforms: world -> kinect, kinect -> openni_camera, "
                         "openni_camera -> openni_depth_frame, openni_camera -> "
                         "openni_rgb_optical_frame)"),
            std::string::npos)
      << unknown;
  const fs::path twice = tmp / "two_parents.bag";
  {
    BagWriter w(twice.string());
    w.tf("/tf", 1.0, {pose(1.0, 1.0, "world", "kinect"), pose(1.0, 1.0, "map", "kinect")});
    writeSimpleBagMessages(w);
    w.close();
  }
  o.pose_frames = "world,kinect";
  try {
    openSource(twice.string(), o);
    FAIL() << "a frame with two parents was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), twice.string());
    EXPECT_NE(std::string(e.what()).find("frame kinect has two parents, world and map"),
              std::string::npos)
        << e.what();
  }
}

// The Error of opening (and reading every frame of) `file` with `o`.
std::string bagError(const fs::path& file, const SourceOptions& o = {}) {
  try {
    readAll(*openSource(file.string(), o));
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), file.string()) << e.what();
    return e.what();
  }
  ADD_FAILURE() << file << " was read without an error";
  return {};
}

void expectContains(const std::string& text, const std::string& part) {
  EXPECT_NE(text.find(part), std::string::npos) << "'" << part << "' not in: " << text;
}

TEST(RosbagBadInput, NotABagEmptyAndTruncatedBagsAreOneLineErrors) {
  const test::TempDir tmp;
  test::writeText(tmp / "text.bag", "#ROSBAG V2.0 is not what this says\nhello\n");
  expectContains(bagError(tmp / "text.bag"), "not a readable ROS 1 bag");
  test::writeText(tmp / "empty.bag", "");
  expectContains(bagError(tmp / "empty.bag"), "not a readable ROS 1 bag");
  fs::create_directories(tmp / "dir.bag");
  SourceOptions forced;
  forced.format = "rosbag";
  expectContains(bagError(tmp / "dir.bag", forced), "");
  writeSimpleBag(tmp / "whole.bag");
  const std::string bytes = test::readFile(tmp / "whole.bag");
  for (const double keep : {0.02, 0.3, 0.6, 0.9, 0.99}) {
    const fs::path cut = tmp / ("cut" + std::to_string(static_cast<int>(keep * 100)) + ".bag");
    std::ofstream(cut, std::ios::binary)
        .write(bytes.data(), static_cast<std::streamsize>(bytes.size() * keep));
    const std::string e = bagError(cut);
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
    EXPECT_FALSE(e.empty()) << keep;
  }
}

TEST(RosbagBadInput, MissingTopicsAndWrongTypesNameTheTopic) {
  const test::TempDir tmp;
  writeSimpleBag(tmp / "simple.bag");
  SourceOptions o;
  o.color_topic = "/nope";
  std::string e = bagError(tmp / "simple.bag", o);
  expectContains(e, "no topic /nope (--color-topic); the bag has ");
  expectContains(e, kColor + " (sensor_msgs/Image)");
  o = {};
  o.depth_topic = kInfo;
  expectContains(
      bagError(tmp / "simple.bag", o),
      "topic " + kInfo + " has type sensor_msgs/CameraInfo (expected sensor_msgs/Image)");
  o = {};
  o.info_topic = kColor;
  expectContains(
      bagError(tmp / "simple.bag", o),
      "topic " + kColor + ": has type sensor_msgs/Image (expected sensor_msgs/CameraInfo)");
  o = {};
  o.pose_topic = "/pose";
  expectContains(bagError(tmp / "simple.bag", o), "no pose topic /pose (--pose-topic)");
  o.pose_topic = kColor;
  o.pose_frames = "a,b";
  expectContains(bagError(tmp / "simple.bag", o),
                 "topic " + kColor + ": has type sensor_msgs/Image");
  {
    BagWriter w((tmp / "text.bag").string());
    w.text(kColor, 1.0, "not an image");
    w.image(kDepth, depth16(1.0, 1000));
    w.close();
  }
  expectContains(bagError(tmp / "text.bag"), "topic " + kColor + " has type std_msgs/String");
  {
    BagWriter w((tmp / "nodepth.bag").string());
    w.image(kColor, rgb8(1.0, 0));
    w.close();
  }
  expectContains(bagError(tmp / "nodepth.bag"), "no topic " + kDepth + " (--depth-topic)");
  {
    BagWriter w((tmp / "nothing.bag").string());
    w.close();
  }
  expectContains(bagError(tmp / "nothing.bag"),
                 "no topic " + kColor + " (--color-topic); the bag has no topics");
  {
    BagWriter w((tmp / "apart.bag").string());
    w.image(kColor, rgb8(1.0, 0));
    w.image(kDepth, depth16(1.5, 1000));
    w.close();
  }
  expectContains(bagError(tmp / "apart.bag"),
                 "no " + kColor + " and " + kDepth + " stamps within 0.02 s");
}

// A bag with one frame whose colour or depth message is `bad`.
std::string oneBadFrame(const fs::path& file, const ImageMessage& bad, bool bad_is_color) {
  {
    BagWriter w(file.string());
    w.image(kColor, bad_is_color ? bad : rgb8(1.0, 0));
    w.image(kDepth, bad_is_color ? depth16(1.0, 1000) : bad);
    w.close();
  }
  return bagError(file);
}

TEST(RosbagBadInput, UnknownEncodingsSizeMismatchesAndHugeImagesAreRefused) {
  const test::TempDir tmp;
  ImageMessage m = rgb8(1.0, 0);
  m.encoding = "rgba16";
  expectContains(oneBadFrame(tmp / "a.bag", m, true),
                 "topic " + kColor + ": colour encoding 'rgba16' is not supported");
  m = depth16(1.0, 1000);
  m.encoding = "mono8";
  expectContains(
      oneBadFrame(tmp / "b.bag", m, false),
      "topic " + kDepth + ": depth encoding 'mono8' is not supported (expected 16UC1 or 32FC1)");
  m = rgb8(1.0, 0);
  m.data.pop_back();
  expectContains(oneBadFrame(tmp / "c.bag", m, true),
                 "topic " + kColor + ": rgb8 image holds 35 bytes, not step 12 x height 3");
  m = depth16(1.0, 1000);
  m.step = 4;
  expectContains(oneBadFrame(tmp / "d.bag", m, false),
                 "topic " + kDepth + ": 16UC1 image step 4 is less than width 4 x 2 bytes");
  m = rgb8(1.0, 0);
  m.width = 100000;
  m.height = 100000;
  m.step = 300000;
  expectContains(oneBadFrame(tmp / "e.bag", m, true), "100000x100000 (at most 64 million");
  m = depth16(1.0, 1000);
  m.big_endian = true;
  expectContains(oneBadFrame(tmp / "f.bag", m, false), "big-endian 16UC1 depth is not supported");
  m = depth16(1.0, 1000);
  m.width = 2;
  m.step = 4;
  m.data.resize(12);
  expectContains(oneBadFrame(tmp / "g.bag", m, false),
                 "topic " + kDepth + ": depth 2x3 does not match colour 4x3 (" + kColor + ")");
}

TEST(RosbagBadInput, ACorruptArrayLengthIsRefusedBeforeAllocating) {
  // The depth image's data length field (the 4 bytes before its 24 pixel bytes) set to 4e9: the
  // generated sensor_msgs deserializer would allocate 4 GB; ours checks it against the message.
  const test::TempDir tmp;
  const fs::path file = tmp / "len.bag";
  ImageMessage d = depth16(1.0, 0x4242);
  {
    BagWriter w(file.string());
    w.image(kColor, rgb8(1.0, 0));
    w.image(kDepth, d);
    w.close();
  }
  std::string bytes = test::readFile(file);
  const std::string pixels(reinterpret_cast<const char*>(d.data.data()) + 4, 20);
  const std::size_t at = bytes.find(pixels);
  ASSERT_NE(at, std::string::npos);
  const std::size_t length = at - 4 - 4;  // the length field before pixels 0 and 1
  ASSERT_EQ(bytes.substr(length, 4), std::string("\x18\0\0\0", 4));
  bytes.replace(length, 4, "\x00\x28\x6b\xee", 4);
  std::ofstream(file, std::ios::binary | std::ios::trunc)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  expectContains(bagError(file),
                 "topic " + kDepth +
                     " message 0: data declares 4000000000 elements, more than the message holds");
}

#else  // built without rosbag_storage

TEST(Rosbag, ABagIsAnErrorSayingSegcatWasBuiltWithoutRosbag) {
  const test::TempDir tmp;
  test::writeText(tmp / "x.bag", "#ROSBAG V2.0\n");
  try {
    openSource((tmp / "x.bag").string(), {});
    FAIL() << "opened";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("SEGCAT_WITH_ROSBAG"), std::string::npos) << e.what();
  }
}

#endif

}  // namespace
}  // namespace segcat
