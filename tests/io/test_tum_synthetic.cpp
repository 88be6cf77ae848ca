// TUM RGB-D reading on tiny folders built here: association like associate.py, associations.txt in
// both column orders, pose interpolation, missing listed files, intrinsics choice.
#include "io/detail.hpp"
#include "io_test_helpers.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstdio>
#include <sstream>

namespace segcat {
namespace {

namespace fs = std::filesystem;
using test::readAll;
using test::writeText;

// Colour and depth images whose depth value identifies the file: depth = raw / 5000 m.
void writePair(const fs::path& folder, const std::string& color, const std::string& depth,
               int raw) {
  fs::create_directories((folder / color).parent_path());
  fs::create_directories((folder / depth).parent_path());
  cv::imwrite((folder / color).string(), cv::Mat(6, 8, CV_8UC3, cv::Scalar(10, 20, 30)));
  cv::imwrite((folder / depth).string(), cv::Mat(6, 8, CV_16U, cv::Scalar(raw)));
}

std::string stamp(double t) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6f", t);
  return text;
}

struct TumFolder {
  std::vector<double> rgb_times, depth_times;
};

// rgb/R.png and depth/D.png with depth raw = 1000 * (depth list position + 1).
void writeTum(const fs::path& folder, const TumFolder& t) {
  std::ostringstream rgb, depth;
  rgb << "# color images\n# file: 'synthetic'\n# timestamp filename\n";
  depth << "# depth maps\n";
  for (std::size_t i = 0; i < t.rgb_times.size(); ++i) {
    rgb << stamp(t.rgb_times[i]) << " rgb/" << stamp(t.rgb_times[i]) << ".png\n";
    cv::imwrite(
        (folder / "rgb" / (stamp(t.rgb_times[i]) + ".png")).string(),
        (fs::create_directories(folder / "rgb"), cv::Mat(6, 8, CV_8UC3, cv::Scalar::all(50))));
  }
  for (std::size_t j = 0; j < t.depth_times.size(); ++j) {
    depth << stamp(t.depth_times[j]) << " depth/" << stamp(t.depth_times[j]) << ".png\n";
    fs::create_directories(folder / "depth");
    cv::imwrite((folder / "depth" / (stamp(t.depth_times[j]) + ".png")).string(),
                cv::Mat(6, 8, CV_16U, cv::Scalar(1000.0 * static_cast<double>(j + 1))));
  }
  writeText(folder / "rgb.txt", rgb.str());
  writeText(folder / "depth.txt", depth.str());
}

// The depth list position a frame was paired with (from its depth value).
int depthPartner(const RgbdFrame& f) {
  return static_cast<int>(std::lround(f.depth.at<float>(0, 0) * 5000.0 / 1000.0)) - 1;
}

TEST(TumAssociation, NearestStampWithinTwentyMillisecondsEachUsedOnce) {
  test::TempDir dir;
  TumFolder t;
  // Colour at 30 Hz with jitter; depth offset by a few ms, one depth too far (0.03 s), and
  // two colour stamps competing for one depth stamp (greedy by |dt|: the closer wins).
  t.rgb_times = {100.000, 100.033, 100.067, 100.100, 100.133, 100.150};
  t.depth_times = {100.004, 100.030, 100.097 - 0.0, 100.163 + 0.0};
  // 100.000-100.004 (4 ms), 100.033-100.030 (3 ms), 100.100-100.097 (3 ms),
  // 100.067-100.097 is 30 ms: no; 100.150-100.163 (13 ms) beats 100.133-100.163 (30 ms: no anyway).
  writeTum(dir.path(), t);
  auto source = openSource(dir.path().string(), {});
  EXPECT_EQ(source->format(), "tum");
  ASSERT_EQ(source->size(), 4u);
  const auto frames = readAll(*source);
  ASSERT_EQ(frames.size(), 4u);
  EXPECT_DOUBLE_EQ(frames[0].timestamp, 100.000);  // the frame time is the colour stamp
  EXPECT_EQ(depthPartner(frames[0]), 0);
  EXPECT_DOUBLE_EQ(frames[1].timestamp, 100.033);
  EXPECT_EQ(depthPartner(frames[1]), 1);
  EXPECT_DOUBLE_EQ(frames[2].timestamp, 100.100);
  EXPECT_EQ(depthPartner(frames[2]), 2);
  EXPECT_DOUBLE_EQ(frames[3].timestamp, 100.150);
  EXPECT_EQ(depthPartner(frames[3]), 3);
  EXPECT_FLOAT_EQ(frames[0].depth.at<float>(0, 0), 0.2f);  // 1000 / 5000
}

TEST(TumAssociation, GreedyTakesTheClosestPairFirst) {
  test::TempDir dir;
  TumFolder t;
  t.rgb_times = {1.000, 1.010};
  t.depth_times = {1.008};  // 8 ms from the first, 2 ms from the second: the second wins
  writeTum(dir.path(), t);
  const auto frames = readAll(*openSource(dir.path().string(), {}));
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_DOUBLE_EQ(frames[0].timestamp, 1.010);
}

TEST(TumAssociation, AssociationsFileInEitherColumnOrder) {
  for (const bool depth_first : {false, true}) {
    SCOPED_TRACE(depth_first ? "depth first" : "rgb first");
    test::TempDir dir;
    std::ostringstream text;
    for (int i = 0; i < 3; ++i) {
      const std::string c = "color/" + std::to_string(i) + ".png";
      const std::string d = "depthmaps/" + std::to_string(i) + ".png";
      writePair(dir.path(), c, d, 1000 * (i + 1));
      const std::string tc = stamp(10.0 + i), td = stamp(10.001 + i);
      if (depth_first) {
        text << td << ' ' << d << ' ' << tc << ' ' << c << '\n';
      } else {
        text << tc << ' ' << c << ' ' << td << ' ' << d << '\n';
      }
    }
    writeText(dir / "associations.txt", text.str());
    auto source = openSource(dir.path().string(), {});
    EXPECT_EQ(source->format(), "tum");
    const auto frames = readAll(*source);
    ASSERT_EQ(frames.size(), 3u);
    for (int i = 0; i < 3; ++i) {
      const RgbdFrame& f = frames[static_cast<std::size_t>(i)];
      EXPECT_EQ(f.name, std::to_string(i));
      EXPECT_DOUBLE_EQ(f.timestamp, 10.0 + i);  // the colour column's stamp
      EXPECT_FLOAT_EQ(f.depth.at<float>(0, 0), 0.2f * static_cast<float>(i + 1));
      EXPECT_EQ(f.color.at<cv::Vec3b>(0, 0), cv::Vec3b(10, 20, 30));
    }
  }
}

TEST(TumPoses, GroundTruthInterpolatedAtFrameTimes) {
  test::TempDir dir;
  TumFolder t;
  t.rgb_times = {1.05, 0.99, 1.30, 1.115, 2.0};
  t.depth_times = t.rgb_times;
  writeTum(dir.path(), t);
  // Identity at t=1.0, 1 m along x and 90 deg about z at t=1.1; then a 1 s gap to t=2.1.
  const double s = std::sqrt(0.5);
  writeText(dir / "groundtruth.txt",
            "# timestamp tx ty tz qx qy qz qw\n"
            "1.0 0 0 0 0 0 0 1\n"
            "1.1 1 0 0 0 0 " +
                std::to_string(s) + " " + std::to_string(s) +
                "\n"
                "2.1 5 0 0 0 0 0 1\n");
  const auto frames = readAll(*openSource(dir.path().string(), {}));
  ASSERT_EQ(frames.size(), 5u);  // sorted by time: 0.99, 1.05, 1.115, 1.30, 2.0
  // 0.99: 10 ms before the first sample -> that sample.
  ASSERT_TRUE(frames[0].world_from_camera);
  EXPECT_NEAR(frames[0].world_from_camera->translation().x(), 0.0, 1e-12);
  // 1.05: half way -> 0.5 m, 45 deg.
  ASSERT_TRUE(frames[1].world_from_camera);
  EXPECT_NEAR(frames[1].world_from_camera->translation().x(), 0.5, 1e-9);
  const Eigen::AngleAxisd mid(frames[1].world_from_camera->rotation());
  EXPECT_NEAR(mid.angle(), M_PI / 4, 1e-6);
  EXPECT_NEAR(std::abs(mid.axis().z()), 1.0, 1e-9);
  // 1.115: 15 ms after 1.1 but inside a 1 s gap: too long to interpolate, nearest within 20 ms.
  ASSERT_TRUE(frames[2].world_from_camera);
  EXPECT_NEAR(frames[2].world_from_camera->translation().x(), 1.0, 1e-9);
  // 1.30 and 2.0: inside the gap, no sample within 20 ms -> no pose.
  EXPECT_FALSE(frames[3].world_from_camera);
  EXPECT_FALSE(frames[4].world_from_camera);
}

TEST(TumPoses, ASynthToursWorldIsLevelAnOrdinaryTrajectorysIsNot) {
  test::TempDir dir;
  TumFolder t;
  t.rgb_times = {1.0, 1.5};
  t.depth_times = t.rgb_times;
  writeTum(dir.path(), t);
  writeText(dir / "groundtruth.txt", "1.0 0 0 1.4 0 0 0 1\n");  // a pose for the first frame only
  auto frames = readAll(*openSource(dir.path().string(), {}));
  ASSERT_EQ(frames.size(), 2u);
  ASSERT_TRUE(frames[0].world_from_camera);
  EXPECT_FALSE(frames[0].gravity);  // nobody says which way is up in this trajectory's world
  // segcat synth's scene.json declares its world: z up, the floor at z = 0.
  writeText(dir / "scene.json", R"({"format": "segcat-scene", "version": 1})");
  frames = readAll(*openSource(dir.path().string(), {}));
  ASSERT_TRUE(frames[0].gravity);
  EXPECT_EQ(frames[0].gravity->up, Eigen::Vector3d::UnitZ());
  EXPECT_EQ(frames[0].gravity->floor_height, 0.0);
  EXPECT_FALSE(frames[1].gravity);  // no pose, no height
  // Another file called scene.json, or a broken one, declares nothing (the latter with a warning).
  writeText(dir / "scene.json", R"({"format": "something-else"})");
  EXPECT_FALSE(readAll(*openSource(dir.path().string(), {}))[0].gravity);
  writeText(dir / "scene.json", "{not json");
  const auto source = openSource(dir.path().string(), {});
  EXPECT_FALSE(readAll(*source)[0].gravity);
  const auto warnings = source->warnings();
  EXPECT_EQ(std::count_if(warnings.begin(), warnings.end(),
                          [](const std::string& w) {
                            return w.find("scene.json: not JSON") != std::string::npos;
                          }),
            1);
}

TEST(TumPoses, OutsideTheTrajectoryOnlyNearestWithinTolerance) {
  std::vector<io::StampedPose> trajectory(2);
  trajectory[0].timestamp = 1.0;
  trajectory[0].world_from_camera = Eigen::Isometry3d::Identity();
  trajectory[1].timestamp = 1.2;
  trajectory[1].world_from_camera = Eigen::Translation3d(2, 0, 0) * Eigen::Isometry3d::Identity();
  EXPECT_TRUE(io::poseAt(trajectory, 0.985).has_value());
  EXPECT_FALSE(io::poseAt(trajectory, 0.97).has_value());
  EXPECT_NEAR(io::poseAt(trajectory, 1.215)->translation().x(), 2.0, 1e-12);
  EXPECT_FALSE(io::poseAt(trajectory, 1.25).has_value());
  EXPECT_NEAR(io::poseAt(trajectory, 1.05)->translation().x(), 0.5, 1e-12);
  EXPECT_NEAR(io::poseAt(trajectory, 1.2)->translation().x(), 2.0, 1e-12);
}

TEST(TumFolderTest, MissingListedFileIsReportedOnceAndSkipped) {
  test::TempDir dir;
  TumFolder t;
  t.rgb_times = {1.0, 2.0, 3.0, 4.0};
  t.depth_times = t.rgb_times;
  writeTum(dir.path(), t);
  fs::remove(dir / "rgb" / (stamp(2.0) + ".png"));
  fs::remove(dir / "depth" / (stamp(3.0) + ".png"));
  auto source = openSource(dir.path().string(), {});
  EXPECT_EQ(source->size(), 2u);
  const auto warnings = source->warnings();
  const auto missing = std::count_if(warnings.begin(), warnings.end(), [](const std::string& w) {
    return w.find("2 listed frame(s) skipped") != std::string::npos &&
           w.find(stamp(2.0) + ".png") != std::string::npos;
  });
  EXPECT_EQ(missing, 1);
  const auto frames = readAll(*source);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_DOUBLE_EQ(frames[0].timestamp, 1.0);
  EXPECT_DOUBLE_EQ(frames[1].timestamp, 4.0);
}

TEST(TumFolderTest, IntrinsicsFromFolderNameFileOrDefault) {
  test::TempDir root;
  TumFolder t;
  t.rgb_times = {1.0};
  t.depth_times = {1.0};
  const fs::path fr1 = root / "rgbd_dataset_freiburg1_xyz";
  fs::create_directories(fr1);
  writeTum(fr1, t);
  RgbdFrame f;
  auto source = openSource(fr1.string(), {});
  ASSERT_TRUE(source->next(f));
  // fr1 at 640x480, scaled to the 8x6 test image.
  EXPECT_NEAR(f.intrinsics.fx, 517.3 * 8 / 640, 1e-9);
  EXPECT_TRUE(source->warnings().empty());

  const fs::path plain = root / "recording";
  fs::create_directories(plain);
  writeTum(plain, t);
  source = openSource(plain.string(), {});
  ASSERT_TRUE(source->next(f));
  EXPECT_NEAR(f.intrinsics.fx, 525.0 * 8 / 640, 1e-9);
  ASSERT_EQ(source->warnings().size(), 1u);
  EXPECT_NE(source->warnings()[0].find("PrimeSense default"), std::string::npos);

  // segcat synth's intrinsics.txt: fx fy cx cy width height.
  writeText(plain / "intrinsics.txt", "4.0 5.0 3.5 2.5 8 6\n");
  source = openSource(plain.string(), {});
  ASSERT_TRUE(source->next(f));
  EXPECT_DOUBLE_EQ(f.intrinsics.fx, 4.0);
  EXPECT_DOUBLE_EQ(f.intrinsics.cy, 2.5);
  EXPECT_TRUE(source->warnings().empty());

  // --intrinsics beats everything; --depth-scale overrides 5000.
  SourceOptions o;
  o.intrinsics = std::array<double, 4>{7, 8, 9, 10};
  o.depth_scale = 1000;
  source = openSource(plain.string(), o);
  ASSERT_TRUE(source->next(f));
  EXPECT_DOUBLE_EQ(f.intrinsics.fx, 7.0);
  EXPECT_FLOAT_EQ(f.depth.at<float>(0, 0), 1.0f);  // raw 1000 at 1000 units per metre
}

TEST(IntrinsicsFile, AllAcceptedForms) {
  test::TempDir dir;
  writeText(dir / "four.txt", "500 501 300 200\n");
  writeText(dir / "matrix.txt", "500 0 300\n0 501 200\n0 0 1\n");
  writeText(
      dir / "o3d.json",
      R"({"width": 640, "height": 480, "intrinsic_matrix": [500, 0, 0, 0, 501, 0, 300, 200, 1]})");
  for (const char* name : {"four.txt", "matrix.txt", "o3d.json"}) {
    SCOPED_TRACE(name);
    const io::IntrinsicsSpec k = io::readIntrinsicsFile(dir / name);
    EXPECT_DOUBLE_EQ(k.fx, 500);
    EXPECT_DOUBLE_EQ(k.fy, 501);
    EXPECT_DOUBLE_EQ(k.cx, 300);
    EXPECT_DOUBLE_EQ(k.cy, 200);
  }
  const Intrinsics half = io::readIntrinsicsFile(dir / "o3d.json").forImage(320, 240);
  EXPECT_DOUBLE_EQ(half.fx, 250);
  EXPECT_DOUBLE_EQ(half.cx, 149.75);  // pixel centres scale: (300 + 0.5) / 2 - 0.5
}

TEST(Names, TimestampsAndNaturalOrder) {
  EXPECT_DOUBLE_EQ(*io::timestampFromName("frame_20121214T142255.814212"), 1355494975.814212);
  EXPECT_DOUBLE_EQ(*io::timestampFromName("1305031102.175304"), 1305031102.175304);
  EXPECT_FALSE(io::timestampFromName("0001").has_value());
  EXPECT_FALSE(io::timestampFromName("learn17").has_value());
  EXPECT_TRUE(io::naturalLess("learn2", "learn17"));
  EXPECT_FALSE(io::naturalLess("learn17", "learn2"));
  EXPECT_TRUE(io::naturalLess("learn/x", "test/a"));
}

}  // namespace
}  // namespace segcat
