// Bad input: every case is a segcat::Error naming the file and the reason, never a crash.
#include "io/detail.hpp"
#include "io_test_helpers.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <fstream>

namespace segcat {
namespace {

namespace fs = std::filesystem;
using test::writeText;

// Runs `open` then reads every frame; expects an Error whose what() names `file` and `reason`.
template <typename F>
void expectError(F&& open, const std::string& file, const std::string& reason) {
  try {
    auto source = open();
    RgbdFrame f;
    while (source->next(f)) {
    }
    ADD_FAILURE() << "no error; expected '" << file << ": " << reason << "'";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(file), std::string::npos) << what;
    EXPECT_NE(what.find(reason), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << "one line: " << what;
  }
}

SourceOptions pairOptions(const std::string& color, const std::string& depth) {
  SourceOptions o;
  o.color_pattern = color;
  o.depth_pattern = depth;
  o.intrinsics = std::array<double, 4>{525, 525, 319.5, 239.5};
  return o;
}

void writeImages(const fs::path& dir) {
  cv::imwrite((dir / "c.png").string(), cv::Mat(48, 64, CV_8UC3, cv::Scalar(1, 2, 3)));
  cv::imwrite((dir / "c.jpg").string(), cv::Mat(48, 64, CV_8UC3, cv::Scalar(1, 2, 3)));
  cv::imwrite((dir / "d.png").string(), cv::Mat(48, 64, CV_16U, cv::Scalar(1234)));
  cv::imwrite((dir / "d8.png").string(), cv::Mat(48, 64, CV_8U, cv::Scalar(12)));
  cv::imwrite((dir / "small.png").string(), cv::Mat(24, 32, CV_16U, cv::Scalar(1234)));
}

void truncate(const fs::path& from, const fs::path& to) {
  std::ifstream in(from, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream(to, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
}

TEST(BadInput, MissingFolder) {
  expectError([] { return openSource("/nonexistent/segcat/recording", {}); },
              "/nonexistent/segcat/recording", "no such file or folder");
  SourceOptions o = pairOptions("%04d.png", "%04d_d.png");
  expectError([&] { return openSource("/nonexistent/segcat/pairs", o); },
              "/nonexistent/segcat/pairs", "no such folder");
}

TEST(BadInput, UnknownLayoutSaysWhatWasLookedFor) {
  test::TempDir dir;
  writeText(dir / "notes.txt", "hello\n");
  expectError([&] { return openSource(dir.path().string(), {}); }, dir.path().string(),
              "looked for rgb.txt + depth.txt");
}

TEST(BadInput, EmptyListFile) {
  test::TempDir dir;
  writeText(dir / "rgb.txt", "# only comments\n\n");
  writeText(dir / "depth.txt", "1.0 depth/1.png\n");
  expectError([&] { return openSource(dir.path().string(), {}); }, (dir / "rgb.txt").string(),
              "empty list file");
  test::TempDir assoc;
  writeText(assoc / "associations.txt", "");
  expectError([&] { return openSource(assoc.path().string(), {}); },
              (assoc / "associations.txt").string(), "empty list file");
}

TEST(BadInput, NonNumericTimestampInList) {
  test::TempDir dir;
  writeText(dir / "rgb.txt", "1.0 rgb/1.png\nabc rgb/2.png\n");
  writeText(dir / "depth.txt", "1.0 depth/1.png\n");
  expectError([&] { return openSource(dir.path().string(), {}); }, (dir / "rgb.txt").string(),
              "line 2: 'abc' is not a number");
}

TEST(BadInput, TruncatedPngAndJpeg) {
  test::TempDir dir;
  writeImages(dir.path());
  truncate(dir / "d.png", dir / "cut.png");
  expectError([&] { return openSource(dir.path().string(), pairOptions("c.png", "cut.png")); },
              (dir / "cut.png").string(), "truncated PNG");
  truncate(dir / "c.jpg", dir / "cut.jpg");
  expectError([&] { return openSource(dir.path().string(), pairOptions("cut.jpg", "d.png")); },
              (dir / "cut.jpg").string(), "truncated JPEG");
}

TEST(BadInput, UndecodableAndEmptyImage) {
  test::TempDir dir;
  writeImages(dir.path());
  writeText(dir / "junk.png", "this is not an image at all");
  expectError([&] { return openSource(dir.path().string(), pairOptions("c.png", "junk.png")); },
              (dir / "junk.png").string(), "cannot decode image");
  writeText(dir / "empty.png", "");
  expectError([&] { return openSource(dir.path().string(), pairOptions("empty.png", "d.png")); },
              (dir / "empty.png").string(), "empty file");
}

TEST(BadInput, EightBitDepth) {
  test::TempDir dir;
  writeImages(dir.path());
  expectError([&] { return openSource(dir.path().string(), pairOptions("c.png", "d8.png")); },
              (dir / "d8.png").string(), "8-bit depth image");
}

TEST(BadInput, ColourDepthSizeMismatch) {
  test::TempDir dir;
  writeImages(dir.path());
  expectError([&] { return openSource(dir.path().string(), pairOptions("c.png", "small.png")); },
              (dir / "small.png").string(), "depth 32x24 does not match colour 64x48");
}

TEST(BadInput, NonNumericIntrinsicsFile) {
  test::TempDir dir;
  writeImages(dir.path());
  writeText(dir / "k.txt", "fx=525 525 319.5 239.5\n");
  SourceOptions o = pairOptions("c.png", "d.png");
  o.intrinsics.reset();
  o.intrinsics_file = (dir / "k.txt").string();
  expectError([&] { return openSource(dir.path().string(), o); }, (dir / "k.txt").string(),
              "'fx=525' is not a number");
  writeText(dir / "k.txt", "525 525 319.5\n");
  expectError([&] { return openSource(dir.path().string(), o); }, (dir / "k.txt").string(),
              "got 3 numbers");
  // The same parser for an intrinsics.txt found in the folder.
  o.intrinsics_file.clear();
  writeText(dir / "intrinsics.txt", "525 525 abc 239.5\n");
  expectError([&] { return openSource(dir.path().string(), o); }, (dir / "intrinsics.txt").string(),
              "'abc' is not a number");
}

TEST(BadInput, SevenScenesBrokenPoseAndMissingDepth) {
  test::TempDir dir;
  cv::imwrite((dir / "frame-000000.color.png").string(),
              cv::Mat(6, 8, CV_8UC3, cv::Scalar::all(9)));
  cv::imwrite((dir / "frame-000000.depth.png").string(), cv::Mat(6, 8, CV_16U, cv::Scalar(65535)));
  cv::imwrite((dir / "frame-000001.color.png").string(),
              cv::Mat(6, 8, CV_8UC3, cv::Scalar::all(9)));
  writeText(dir / "frame-000000.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  auto source = openSource(dir.path().string(), {});
  EXPECT_EQ(source->size(), 1u);  // frame 1 has no depth: reported and skipped
  RgbdFrame f;
  ASSERT_TRUE(source->next(f));
  EXPECT_EQ(cv::countNonZero(f.depth), 0);  // 65535 = invalid
  EXPECT_TRUE(f.world_from_camera->isApprox(Eigen::Isometry3d::Identity()));
  writeText(dir / "frame-000000.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1 zero\n0 0 0 1\n");
  expectError([&] { return openSource(dir.path().string(), {}); },
              (dir / "frame-000000.pose.txt").string(), "'zero' is not a number");
}

const char* kPcdHeader =
    "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z rgba\nSIZE 4 4 4 4\n"
    "TYPE F F F U\nCOUNT 1 1 1 1\n";

TEST(Pcd, SmallAsciiOrganizedCloud) {
  test::TempDir dir;
  writeText(dir / "cloud.pcd",
            std::string(kPcdHeader) +
                "WIDTH 2\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA ascii\n"
                "-0.5 -0.5 1 16711680\n0.5 -0.5 1 65280\nnan nan nan 255\n"
                "0.5 0.5 2 4294967295\n");
  auto source = openSource((dir / "cloud.pcd").string(), {});
  EXPECT_EQ(source->format(), "pcd");
  RgbdFrame f;
  ASSERT_TRUE(source->next(f));
  EXPECT_FLOAT_EQ(f.depth.at<float>(0, 0), 1.0f);
  EXPECT_FLOAT_EQ(f.depth.at<float>(1, 0), 0.0f);  // NaN -> no reading
  EXPECT_FLOAT_EQ(f.depth.at<float>(1, 1), 2.0f);
  EXPECT_EQ(f.color.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 255));  // 0xFF0000 = red
  EXPECT_EQ(f.color.at<cv::Vec3b>(0, 1), cv::Vec3b(0, 255, 0));
  EXPECT_FALSE(source->next(f));
}

TEST(BadInput, PcdCorruptedHeader) {
  test::TempDir dir;
  writeText(dir / "bad.pcd",
            std::string(kPcdHeader) + "WIDTH two\nHEIGHT 2\nPOINTS 4\nDATA ascii\n1 2 3 4\n");
  expectError([&] { return openSource((dir / "bad.pcd").string(), {}); },
              (dir / "bad.pcd").string(), "cannot read PCD");
  writeText(dir / "garbage.pcd", "\x01\x02 not a point cloud\n");
  expectError([&] { return openSource((dir / "garbage.pcd").string(), {}); },
              (dir / "garbage.pcd").string(), "cannot read PCD");
}

TEST(BadInput, PcdTruncatedBinaryData) {
  SEGCAT_SHARED_DATA(cloud, "pcl-organized/office1.pcd");
  test::TempDir dir;
  truncate(cloud, dir / "cut.pcd");
  expectError([&] { return openSource((dir / "cut.pcd").string(), {}); },
              (dir / "cut.pcd").string(), "cannot read PCD");
}

TEST(BadInput, UnorganizedCloud) {
  test::TempDir dir;
  writeText(dir / "flat.pcd",
            std::string(kPcdHeader) +
                "WIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n"
                "0 0 1 0\n0 0 1 0\n0 0 1 0\n");
  expectError([&] { return openSource((dir / "flat.pcd").string(), {}); },
              (dir / "flat.pcd").string(), "cloud is not organized (height 1)");
}

TEST(BadInput, PatternMistakes) {
  test::TempDir dir;
  writeImages(dir.path());
  expectError([&] { return openSource(dir.path().string(), pairOptions("%04d.png", "d.png")); },
              "--color/--depth", "both need a frame number");
  expectError([&] { return openSource(dir.path().string(), pairOptions("%s.png", "%s.png")); },
              "--color", "only an integer conversion");
  expectError([&] { return openSource(dir.path().string(), pairOptions("c.png", "")); }, "--depth",
              "missing");
  expectError([&] { return openSource(dir.path().string(), pairOptions("%d_c.png", "%d_d.png")); },
              dir.path().string(), "no colour/depth pair matches");
  SourceOptions o = pairOptions("c.png", "d.png");
  o.poses_file = "poses.txt";
  writeText(dir / "poses.txt", "0 1 2 3 0 0 0\n");
  expectError([&] { return openSource(dir.path().string(), o); }, (dir / "poses.txt").string(),
              "expected 'timestamp tx ty tz qx qy qz qw'");
}

TEST(BadInput, OpenNI2WithoutDevice) {
  expectError([] { return openSource("openni2://", {}); }, "openni2://", "no OpenNI2 device found");
  expectError([] { return openSource("openni2://no-such-device-uri", {}); },
              "openni2://no-such-device-uri", "no OpenNI2 device found");
}

TEST(Pattern, NumberedFramesPairByNumberAndSkipUnpaired) {
  test::TempDir dir;
  for (int i : {3, 4, 5, 7}) {
    char c[32], d[32];
    std::snprintf(c, sizeof c, "color_%04d.png", i);
    std::snprintf(d, sizeof d, "depth_%d.png", i);
    cv::imwrite((dir / c).string(), cv::Mat(6, 8, CV_8UC3, cv::Scalar::all(i)));
    if (i != 5) cv::imwrite((dir / d).string(), cv::Mat(6, 8, CV_16U, cv::Scalar(1000 * i)));
  }
  cv::imwrite((dir / "color_12.png").string(), cv::Mat(6, 8, CV_8UC3));  // not %04d: ignored
  auto source = openSource(dir.path().string(), pairOptions("color_%04d.png", "depth_%d.png"));
  ASSERT_EQ(source->size(), 3u);
  ASSERT_EQ(source->warnings().size(), 1u);
  EXPECT_NE(source->warnings()[0].find("1 image(s) without a partner"), std::string::npos);
  const auto frames = test::readAll(*source);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].name, "color_0003");
  EXPECT_FLOAT_EQ(frames[0].depth.at<float>(0, 0), 3.0f);  // pattern default: millimetres
  EXPECT_EQ(frames[2].name, "color_0007");
  EXPECT_DOUBLE_EQ(frames[2].timestamp, 7 / 30.0);
  EXPECT_EQ(frames[2].index, 2);
}

}  // namespace
}  // namespace segcat
