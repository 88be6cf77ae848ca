#include "label_fixtures.hpp"
#include "segcat/features.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <numbers>
#include <sstream>

namespace segcat {
namespace {

using test::renderRectangle;
using test::segmentationFromLabels;

const cv::Vec3b kOrange(40, 120, 200);  // BGR

struct Rendered {
  RgbdFrame frame;
  Segmentation seg;
};

// The 1.0 x 0.5 m rectangle at `centre`, length along `e1`, width along `e2`.
Rendered plane(const Eigen::Vector3d& centre, const Eigen::Vector3d& e1, const Eigen::Vector3d& e2,
               cv::Vec3b bgr = kOrange) {
  Rendered r;
  cv::Mat labels;
  renderRectangle(centre, e1.normalized(), e2.normalized(), 1.0, 0.5, bgr, 1, r.frame, labels);
  r.seg = segmentationFromLabels(labels);
  return r;
}

SegmentFeatureVector extractOne(const Rendered& r) {
  FeatureExtractor extractor;
  std::vector<SegmentFeatureVector> out;
  extractor.extract(r.frame, r.seg, out);
  EXPECT_EQ(out.size(), 1u);
  return out.at(0);
}

Eigen::Matrix3d rotation(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

TEST(FeatureExtractor, FrontoParallelPlaneGivesItsSizeAreaNormalAndCentroid) {
  // At 2 m a pixel spans 3.8 mm, so the rendered extent is exact to a pixel: 0.4 % of the length.
  const Rendered r = plane({0.1, -0.05, 2.0}, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY());
  const SegmentFeatureVector f = extractOne(r);
  EXPECT_NEAR(f.length, 1.0, 0.008);
  EXPECT_NEAR(f.width, 0.5, 0.008);
  EXPECT_NEAR(f.area, 0.5, 0.005);
  EXPECT_NEAR(f.flatness, 0.0, 1e-6);
  EXPECT_NEAR(f.elongation, 0.25, 0.01);
  EXPECT_NEAR(f.normal.z(), -1.0, 1e-5);  // towards the camera
  EXPECT_NEAR(f.centroid.x(), 0.1, 0.002);
  EXPECT_NEAR(f.centroid.y(), -0.05, 0.002);
  EXPECT_NEAR(f.centroid.z(), 2.0, 1e-4);
}

TEST(FeatureExtractor, HeightAboveTheFloorNeedsAPoseAndALevelWorld) {
  // A camera 1.5 m above the floor looking level along world +x (optical z = world x, optical y =
  // world −z); the rectangle's centroid is 0.3 m below the optical axis: 1.2 m above the floor.
  Rendered r = plane({0.0, 0.3, 2.0}, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY());
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  world_from_camera.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  world_from_camera.translation() = Eigen::Vector3d(4.0, -2.0, 1.5);
  EXPECT_TRUE(std::isnan(extractOne(r).height));  // no pose
  r.frame.world_from_camera = world_from_camera;
  EXPECT_TRUE(std::isnan(extractOne(r).height));  // a pose, but nobody said which way is up
  r.frame.gravity = WorldGravity{};
  EXPECT_NEAR(extractOne(r).height, 1.2, 0.002);
  r.frame.gravity = WorldGravity{Eigen::Vector3d::UnitZ(), 0.7};  // the floor at z = 0.7
  EXPECT_NEAR(extractOne(r).height, 0.5, 0.002);

  // FeatureParams::world_up declares the world level for sources that do not, and overrides them.
  FeatureParams declared;
  declared.world_up = {0.0, 0.0, 2.0};  // any length
  declared.floor_height = -0.5;
  FeatureExtractor extractor(declared);
  std::vector<SegmentFeatureVector> out;
  r.frame.gravity.reset();
  extractor.extract(r.frame, r.seg, out);
  EXPECT_NEAR(out.at(0).height, 1.7, 0.002);
  r.frame.gravity = WorldGravity{Eigen::Vector3d::UnitZ(), 0.7};
  extractor.extract(r.frame, r.seg, out);
  EXPECT_NEAR(out.at(0).height, 1.7, 0.002);
  r.frame.world_from_camera.reset();  // and still nothing without a pose
  extractor.extract(r.frame, r.seg, out);
  EXPECT_TRUE(std::isnan(out.at(0).height));
}

// The tilt from the horizontal, for the same level camera: a wall facing it 90°, a floor-like
// plane 0°, a plane turned 30° about the camera's x axis 60°; NaN without gravity.
TEST(FeatureExtractor, TiltFromTheHorizontalNeedsAPoseAndALevelWorld) {
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  world_from_camera.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // optical y = world −z (down)
  world_from_camera.translation() = Eigen::Vector3d(4.0, -2.0, 1.5);
  const auto tilt = [&](const Eigen::Vector3d& e2, bool with_gravity) {
    Rendered r = plane({0.0, 0.3, 2.0}, Eigen::Vector3d::UnitX(), e2);
    r.frame.world_from_camera = world_from_camera;
    if (with_gravity) r.frame.gravity = WorldGravity{};
    return extractOne(r).tilt;
  };
  EXPECT_NEAR(tilt(Eigen::Vector3d::UnitY(), true), 90.0, 0.05);  // spans x and y: a wall
  // Spans x and optical z (world x and y): horizontal. Seen edge-on by a level camera, so it is
  // tilted a little towards the camera (a plane seen exactly edge-on has no pixels).
  EXPECT_NEAR(tilt(Eigen::Vector3d(0.0, 0.05, 1.0), true),
              std::atan(0.05) * 180.0 / std::numbers::pi, 0.05);
  const double a =
      30.0 * std::numbers::pi / 180.0;  // e2 30° from optical y towards z: 60° from horizontal
  EXPECT_NEAR(tilt(Eigen::Vector3d(0.0, std::cos(a), std::sin(a)), true), 60.0, 0.05);
  EXPECT_TRUE(std::isnan(tilt(Eigen::Vector3d::UnitY(), false)));
}

TEST(FeatureExtractor, UniformColourGivesOpenCvsHsv) {
  const Rendered r = plane({0, 0, 2.0}, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY());
  const SegmentFeatureVector f = extractOne(r);
  cv::Mat bgr(1, 1, CV_8UC3, cv::Scalar(kOrange[0], kOrange[1], kOrange[2])), hsv;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV_FULL);
  const cv::Vec3b expected = hsv.at<cv::Vec3b>(0, 0);
  EXPECT_NEAR(f.hue, expected[0], 1);
  EXPECT_NEAR(f.sat, expected[1], 1);
  EXPECT_NEAR(f.val, expected[2], 1);
}

TEST(FeatureExtractor, MeanColourIsTakenInTheHexcone) {
  // Half pure red, half pure green: the mean chroma is yellow with half the chroma, V stays 255.
  Rendered r;
  cv::Mat labels;
  renderRectangle({-0.25, 0, 2}, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 0.5, 0.5,
                  cv::Vec3b(0, 0, 255), 1, r.frame, labels);
  renderRectangle({0.25, 0, 2}, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 0.5, 0.5,
                  cv::Vec3b(0, 255, 0), 1, r.frame, labels);
  r.seg = segmentationFromLabels(labels);
  const SegmentFeatureVector f = extractOne(r);
  EXPECT_NEAR(f.hue, 256 * 60 / 360, 2);  // yellow
  EXPECT_NEAR(f.sat, 128, 3);
  EXPECT_EQ(f.val, 255);
}

// The invariant features of the same rectangle at 1 m, 3 m and rotated. The tolerance is the
// pixel discretisation: the rectangle's edge falls anywhere between two pixel centres, and at 3 m
// one pixel spans 5.7 mm, so a side's extent is known to ±5.7 mm (length, width: 8 mm), and one
// row of pixels more or less along the 3 m perimeter changes the area by up to ±0.5 · 0.0057 · 3 m²
// (area: 0.009 m²). Elongation λ2/λ1 = (w/l)² then moves by up to 2·0.25·0.0114 ≈ 0.006. The
// moments are area-weighted, so the tilt itself biases nothing: the centroid is exact to 2 mm.
TEST(FeatureExtractor, InvariantFeaturesDoNotDependOnDistanceOrRotation) {
  struct Pose {
    Eigen::Vector3d centre;
    Eigen::Matrix3d rotation;
  };
  const Pose poses[] = {
      {{0, 0, 1.0}, Eigen::Matrix3d::Identity()},  {{0, 0, 3.0}, Eigen::Matrix3d::Identity()},
      {{0.3, -0.2, 2.5}, rotation(0, 0, 0.6)},      // in-plane rotation
      {{0.2, 0.1, 3.0}, rotation(0.5, -0.7, 0.3)},  // tilted by ~40°
      {{0.0, 0.2, 4.5}, rotation(-0.4, 0.4, 1.2)},
  };
  const SegmentFeatureVector reference =
      extractOne(plane(poses[0].centre, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()));
  for (const Pose& pose : poses) {
    const Eigen::Vector3d e1 = pose.rotation * Eigen::Vector3d::UnitX();
    const Eigen::Vector3d e2 = pose.rotation * Eigen::Vector3d::UnitY();
    const SegmentFeatureVector f = extractOne(plane(pose.centre, e1, e2));
    SCOPED_TRACE(testing::Message() << "centre " << pose.centre.transpose());
    EXPECT_NEAR(f.length, reference.length, 0.008);
    EXPECT_NEAR(f.width, reference.width, 0.008);
    EXPECT_NEAR(f.area, reference.area, 0.009);
    EXPECT_NEAR(f.flatness, 0.0, 1e-6);
    EXPECT_NEAR(f.elongation, reference.elongation, 0.006);
    EXPECT_EQ(f.hue, reference.hue);
    EXPECT_EQ(f.sat, reference.sat);
    EXPECT_EQ(f.val, reference.val);
    // The normal is the rectangle's, oriented towards the camera.
    Eigen::Vector3d n = e1.cross(e2).normalized();
    if (n.dot(pose.centre) > 0) n = -n;
    EXPECT_GT(f.normal.cast<double>().dot(n), 1.0 - 1e-6);
    EXPECT_NEAR((f.centroid.cast<double>() - pose.centre).norm(), 0.0, 0.002);
  }
}

TEST(FeatureExtractor, CurvedSurfaceIsNotFlat) {
  // A half-cylinder of radius 0.2 m facing the camera: depth z = 1.5 - sqrt(r² - x²).
  RgbdFrame frame;
  const Intrinsics& k = frame.intrinsics;
  frame.depth = cv::Mat::zeros(k.height, k.width, CV_32F);
  frame.color = cv::Mat(k.height, k.width, CV_8UC3, cv::Scalar(90, 90, 90));
  cv::Mat labels = cv::Mat::zeros(k.height, k.width, CV_32S);
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const double ax = (u - k.cx) / k.fx, ay = (v - k.cy) / k.fy;
      // Solve x = ax z, (x)² + (z - 1.5)² = 0.04 for the nearer z.
      const double a = ax * ax + 1, b = -3.0, c = 2.25 - 0.04;
      const double disc = b * b - 4 * a * c;
      if (disc < 0) continue;
      const double z = (-b - std::sqrt(disc)) / (2 * a);
      if (std::abs(ay * z) > 0.3) continue;
      frame.depth.at<float>(v, u) = static_cast<float>(z);
      labels.at<int>(v, u) = 1;
    }
  }
  FeatureExtractor extractor;
  std::vector<SegmentFeatureVector> out;
  extractor.extract(frame, segmentationFromLabels(labels), out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_GT(out[0].flatness, 0.01);
  EXPECT_NEAR(out[0].normal.z(), -1.0, 0.01);
}

TEST(FeatureExtractor, SegmentsAreAccumulatedSeparatelyAndFarAwayIsStable) {
  // Two rectangles, the second 5 m away: its centroid and size must not lose precision.
  Rendered r;
  cv::Mat labels;
  renderRectangle({-0.6, 0, 2}, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 0.6, 0.4,
                  kOrange, 1, r.frame, labels);
  renderRectangle({1.2, 0.3, 5.0}, Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitX(), 1.2, 0.8,
                  cv::Vec3b(200, 10, 10), 2, r.frame, labels);
  r.seg = segmentationFromLabels(labels);
  FeatureExtractor extractor;
  std::vector<SegmentFeatureVector> out;
  extractor.extract(r.frame, r.seg, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_NEAR(out[0].length, 0.6, 0.01);
  EXPECT_NEAR(out[0].area, 0.24, 0.004);
  EXPECT_NEAR(out[1].length, 1.2, 0.02);  // 9.5 mm pixels at 5 m
  EXPECT_NEAR(out[1].width, 0.8, 0.02);
  EXPECT_NEAR(out[1].area, 0.96, 0.02);
  EXPECT_NEAR(out[1].flatness, 0.0, 1e-6);
  EXPECT_NEAR(out[1].centroid.z(), 5.0, 1e-4);
  EXPECT_NEAR(out[1].centroid.x(), 1.2, 0.01);
  EXPECT_GT(std::abs(static_cast<int>(out[0].hue) - out[1].hue), 100);
}

TEST(FeatureExtractor, EmptyAndTinySegments) {
  RgbdFrame frame;
  frame.depth = cv::Mat::zeros(480, 640, CV_32F);
  frame.color = cv::Mat::zeros(480, 640, CV_8UC3);
  cv::Mat labels = cv::Mat::zeros(480, 640, CV_32S);
  FeatureExtractor extractor;
  std::vector<SegmentFeatureVector> out(5);
  extractor.extract(frame, segmentationFromLabels(labels), out);
  EXPECT_TRUE(out.empty());
  // A two-pixel segment: colour and centroid, no shape.
  labels.at<int>(10, 10) = 1;
  labels.at<int>(10, 11) = 1;
  frame.depth.at<float>(10, 10) = 1.0f;
  frame.depth.at<float>(10, 11) = 1.0f;
  extractor.extract(frame, segmentationFromLabels(labels), out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].length, 0.0f);
  EXPECT_NEAR(out[0].centroid.z(), 1.0, 1e-6);
}

TEST(FeatureExtractor, RejectsLabelsOutsideTheSegmentList) {
  Rendered r = plane({0, 0, 2.0}, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY());
  r.seg.labels.at<int>(240, 320) = 7;
  FeatureExtractor extractor;
  std::vector<SegmentFeatureVector> out;
  EXPECT_THROW(extractor.extract(r.frame, r.seg, out), Error);
  r.seg.labels.at<int>(240, 320) = -1;
  EXPECT_THROW(extractor.extract(r.frame, r.seg, out), Error);
  Rendered small = plane({0, 0, 2.0}, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY());
  cv::resize(small.frame.depth, small.frame.depth, cv::Size(320, 240));
  EXPECT_THROW(extractor.extract(small.frame, small.seg, out), Error);
}

// --- wire format ---

SegmentFeatureVector sampleSfv(float s) {
  SegmentFeatureVector f;
  f.length = 1.25f * s;
  f.width = 0.5f;
  f.area = 0.61f;
  f.flatness = 0.0123f;
  f.elongation = 0.4f;
  f.hue = 17;
  f.sat = 200;
  f.val = 255;
  f.normal = Eigen::Vector3f(0.6f, 0.0f, -0.8f);
  f.centroid = Eigen::Vector3f(-0.3f, 0.25f, 4.75f);
  return f;
}

TEST(SfvRecord, RoundTripIs47LittleEndianBytes) {
  const SegmentFeatureVector f = sampleSfv(1);
  const SfvRecord record = serialize(f);
  static_assert(sizeof(record) == 47);
  // 1.25f = 0x3FA00000, little-endian first.
  EXPECT_EQ(record[0], 0x00);
  EXPECT_EQ(record[2], 0xA0);
  EXPECT_EQ(record[3], 0x3F);
  EXPECT_EQ(record[20], 17);
  EXPECT_EQ(record[21], 200);
  EXPECT_EQ(record[22], 255);
  const SegmentFeatureVector g = deserialize(record);
  EXPECT_EQ(g.length, f.length);
  EXPECT_EQ(g.width, f.width);
  EXPECT_EQ(g.area, f.area);
  EXPECT_EQ(g.flatness, f.flatness);
  EXPECT_EQ(g.elongation, f.elongation);
  EXPECT_EQ(g.hue, f.hue);
  EXPECT_EQ(g.sat, f.sat);
  EXPECT_EQ(g.val, f.val);
  EXPECT_EQ(g.normal, f.normal);
  EXPECT_EQ(g.centroid, f.centroid);
}

std::string twoFrameStream() {
  std::ostringstream out;
  const std::vector<SegmentFeatureVector> a = {sampleSfv(1), sampleSfv(2), sampleSfv(3)};
  writeSfvFrame(out, 7, 12.5, a);
  writeSfvFrame(out, 8, 12.533, std::span<const SegmentFeatureVector>());
  return out.str();
}

TEST(SfvStream, FramesRoundTrip) {
  const std::string bytes = twoFrameStream();
  EXPECT_EQ(bytes.size(), 2 * (21u + 4u) + 3 * 47u);
  std::istringstream in(bytes);
  SfvFrame frame;
  ASSERT_TRUE(readSfvFrame(in, frame, "s"));
  EXPECT_EQ(frame.frame_index, 7u);
  EXPECT_EQ(frame.timestamp, 12.5);
  ASSERT_EQ(frame.sfvs.size(), 3u);
  EXPECT_EQ(frame.sfvs[2].length, sampleSfv(3).length);
  ASSERT_TRUE(readSfvFrame(in, frame, "s"));
  EXPECT_EQ(frame.frame_index, 8u);
  EXPECT_TRUE(frame.sfvs.empty());
  EXPECT_FALSE(readSfvFrame(in, frame, "s"));
}

std::string errorOf(const std::string& bytes) {
  std::istringstream in(bytes);
  SfvFrame frame;
  try {
    while (readSfvFrame(in, frame, "stream.sfv")) {
    }
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), "stream.sfv");
    return e.reason();
  }
  return "";
}

TEST(SfvStream, TruncationIsReportedAtEveryCut) {
  const std::string bytes = twoFrameStream();
  const std::size_t first_frame = 21 + 3 * 47 + 4;
  for (std::size_t cut = 1; cut < bytes.size(); ++cut) {
    if (cut == first_frame) continue;  // a clean frame boundary
    SCOPED_TRACE(cut);
    EXPECT_NE(errorOf(bytes.substr(0, cut)), "");
  }
  EXPECT_NE(errorOf(bytes.substr(0, 21 + 47 + 10)).find("truncated after 1 of 3 records"),
            std::string::npos);
}

TEST(SfvStream, CorruptionIsReported) {
  const std::string good = twoFrameStream();
  std::string bad_magic = good;
  bad_magic[0] = 'X';
  EXPECT_NE(errorOf(bad_magic).find("bad magic"), std::string::npos);
  std::string bad_version = good;
  bad_version[4] = 9;
  EXPECT_NE(errorOf(bad_version).find("version 9"), std::string::npos);
  std::string huge_count = good;
  huge_count[20] = '\x7f';
  EXPECT_NE(errorOf(huge_count).find("limit"), std::string::npos);
  // Any flipped bit in the records is caught by the checksum.
  for (std::size_t i = 21; i < 21 + 3 * 47; i += 5) {
    std::string flipped = good;
    flipped[i] ^= 0x10;
    EXPECT_NE(errorOf(flipped).find("checksum"), std::string::npos) << i;
  }
}

}  // namespace
}  // namespace segcat
