// Every reader against the real recordings in ../shared/data, with their documented flags
// (each folder's SOURCE.md). Expected pixel values were read independently of OpenCV/PCL (a
// pure-Python PNG/LZF-PCD decoder) and hard-coded here.
#include "io_test_helpers.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace segcat {
namespace {

using test::medianDepth;
using test::readAll;

TEST(SevenScenes, ReadsAllFramesWithDepthIntrinsicsAndPoses) {
  SEGCAT_SHARED_DATA(dir, "7scenes-redkitchen-tsdf");
  auto source = openSource(dir.string(), {});
  EXPECT_EQ(source->format(), "7scenes");
  ASSERT_EQ(source->size(), 300u);
  RgbdFrame f;
  ASSERT_TRUE(source->next(f));
  EXPECT_EQ(f.name, "frame-000000");
  EXPECT_EQ(f.index, 0);
  EXPECT_EQ(f.color.type(), CV_8UC3);
  EXPECT_EQ(f.depth.type(), CV_32F);
  EXPECT_EQ(f.depth.cols, 640);
  EXPECT_EQ(f.depth.rows, 480);
  EXPECT_FLOAT_EQ(f.depth.at<float>(240, 320), 1.382f);  // raw 1382 mm
  EXPECT_FLOAT_EQ(f.depth.at<float>(100, 100), 2.215f);  // raw 2215 mm
  EXPECT_DOUBLE_EQ(f.intrinsics.fx, 585.0);              // camera-intrinsics.txt
  EXPECT_DOUBLE_EQ(f.intrinsics.cy, 240.0);
  ASSERT_TRUE(f.world_from_camera.has_value());
  // The translation as printed; the rotation is the file's (0.9093129 at (0, 0), orthonormal to
  // ~1e-4) made exactly orthonormal through its unit quaternion.
  EXPECT_DOUBLE_EQ(f.world_from_camera->matrix()(0, 3), -3.404563400000000239e-01);
  EXPECT_NEAR(f.world_from_camera->matrix()(0, 0), 0.9093129, 1e-4);
  const Eigen::Matrix3d r = f.world_from_camera->linear();
  EXPECT_LT((r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_TRUE(test::depthIsClean(f.depth));
  // The last frame (the CLI test reads all 300).
  SourceOptions last;
  last.start = 299;
  source = openSource(dir.string(), last);
  EXPECT_EQ(source->size(), 1u);
  ASSERT_TRUE(source->next(f));
  EXPECT_FALSE(source->next(f));
  EXPECT_EQ(f.name, "frame-000299");
  EXPECT_EQ(f.index, 299);
  EXPECT_NEAR(f.timestamp, 299 / 30.0, 1e-9);
}

TEST(SevenScenes, StartCountStepSelectFramesByIndex) {
  SEGCAT_SHARED_DATA(dir, "7scenes-redkitchen-tsdf");
  SourceOptions o;
  o.start = 10;
  o.count = 5;
  o.step = 3;
  auto source = openSource(dir.string(), o);
  EXPECT_EQ(source->size(), 5u);
  const auto frames = readAll(*source);
  ASSERT_EQ(frames.size(), 5u);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(frames[static_cast<std::size_t>(i)].index, 10 + 3 * i);
  o.start = 295;
  o.count = -1;
  o.step = 2;
  EXPECT_EQ(openSource(dir.string(), o)->size(), 3u);  // 295, 297, 299
  EXPECT_EQ(readAll(*openSource(dir.string(), o)).size(), 3u);
}

TEST(Pattern, TumCabinetKeyframesWithPosesAndIntrinsics) {
  SEGCAT_SHARED_DATA(dir, "tum-fr3-cabinet-cubeslam");
  SourceOptions o;
  o.color_pattern = "raw_imgs/%04d_rgb_raw.jpg";
  o.depth_pattern = "depth_imgs/%04d_depth_raw.png";
  o.depth_scale = 5000;
  o.poses_file = "truth_cam_poses.txt";
  o.intrinsics = std::array<double, 4>{535.4, 539.2, 320.1, 247.6};
  auto source = openSource(dir.string(), o);
  EXPECT_EQ(source->format(), "pattern");
  ASSERT_EQ(source->size(), 58u);
  EXPECT_TRUE(source->warnings().empty());
  const auto frames = readAll(*source);
  ASSERT_EQ(frames.size(), 58u);
  const RgbdFrame& f = frames.front();
  EXPECT_EQ(f.name, "0000_rgb_raw");
  EXPECT_FLOAT_EQ(f.depth.at<float>(240, 320), 4740 / 5000.0f);
  EXPECT_FLOAT_EQ(f.depth.at<float>(100, 100), 11355 / 5000.0f);
  EXPECT_DOUBLE_EQ(f.intrinsics.fy, 539.2);
  EXPECT_EQ(f.intrinsics.width, 640);
  EXPECT_DOUBLE_EQ(f.timestamp, 1341841278.8427);
  ASSERT_TRUE(f.world_from_camera);
  EXPECT_NEAR(f.world_from_camera->translation().x(), -2.5508, 1e-12);
  EXPECT_NEAR(f.world_from_camera->translation().z(), 1.1019, 1e-12);
  const Eigen::Quaterniond q(f.world_from_camera->rotation());
  const Eigen::Quaterniond expected =
      Eigen::Quaterniond(0.2239, -0.4871, 0.7673, -0.3519).normalized();
  EXPECT_NEAR(q.angularDistance(expected), 0.0, 1e-9);
  EXPECT_EQ(frames.back().name, "0057_rgb_raw");
  EXPECT_NEAR(frames.back().timestamp, 1341841317.25, 0.01);
  for (const RgbdFrame& g : frames) EXPECT_TRUE(g.world_from_camera.has_value());
  const double median = medianDepth(f.depth);
  EXPECT_GT(median, 1.0);  // SOURCE.md: median ~1.2-1.7 m
  EXPECT_LT(median, 1.8);
}

TEST(Pcd, MosdFolderIsThirteenOrganizedClouds) {
  SEGCAT_SHARED_DATA(dir, "pcl-mosd-labeled");
  auto source = openSource(dir.string(), {});
  EXPECT_EQ(source->format(), "pcd");
  ASSERT_EQ(source->size(), 13u);
  const auto frames = readAll(*source);
  ASSERT_EQ(frames.size(), 13u);
  EXPECT_EQ(frames[0].name, "learn0");  // natural order: learn0, learn17, learn25, learn33, test0..
  EXPECT_EQ(frames[3].name, "learn33");
  EXPECT_EQ(frames[4].name, "test0");
  EXPECT_EQ(frames[12].name, "test64");
  const RgbdFrame& f = frames[0];
  EXPECT_FLOAT_EQ(f.depth.at<float>(240, 320), 0.6119999885559082f);
  EXPECT_FLOAT_EQ(f.depth.at<float>(300, 100), 0.8840001225471497f);
  // rgba 0xe3bfae at (320, 240): R 0xe3, G 0xbf, B 0xae.
  EXPECT_EQ(f.color.at<cv::Vec3b>(240, 320), cv::Vec3b(0xae, 0xbf, 0xe3));
  // Intrinsics estimated from the XYZ: the PrimeSense grid (x = (u - 319.5) z / 525).
  EXPECT_NEAR(f.intrinsics.fx, 525.0, 0.5);
  EXPECT_NEAR(f.intrinsics.fy, 525.0, 0.5);
  EXPECT_NEAR(f.intrinsics.cx, 319.5, 0.5);
  EXPECT_NEAR(f.intrinsics.cy, 239.5, 0.5);
  for (const RgbdFrame& g : frames) {
    EXPECT_EQ(g.depth.cols, 640);
    EXPECT_EQ(g.depth.rows, 480);
    EXPECT_TRUE(test::depthIsClean(g.depth));  // NaN -> 0
    EXPECT_FALSE(g.world_from_camera.has_value());
  }
}

TEST(Pcd, SingleOrganizedCloudsWithRgbAndRgba) {
  SEGCAT_SHARED_DATA(dir, "pcl-organized");
  for (const char* name :
       {"milk_cartoon_all_small_clorox.pcd", "table_scene_mug_stereo_textured.pcd", "office1.pcd",
        "five_people.pcd", "region_growing_rgb_tutorial.pcd"}) {
    SCOPED_TRACE(name);
    auto source = openSource((dir / name).string(), {});
    ASSERT_EQ(source->size(), 1u);
    const auto frames = readAll(*source);
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_EQ(frames[0].depth.cols, 640);
    EXPECT_EQ(frames[0].depth.rows, 480);
    EXPECT_GT(cv::countNonZero(frames[0].depth), 10000);
    EXPECT_TRUE(test::depthIsClean(frames[0].depth));
  }
  // office1 uses float-packed rgb: 0xc1b5b1 at (320, 240).
  const auto office = readAll(*openSource((dir / "office1.pcd").string(), {}));
  EXPECT_FLOAT_EQ(office[0].depth.at<float>(240, 320), 5.050000190734863f);
  EXPECT_EQ(office[0].color.at<cv::Vec3b>(240, 320), cv::Vec3b(0xb1, 0xb5, 0xc1));
  EXPECT_NEAR(office[0].intrinsics.fx, 525.0, 0.5);
  EXPECT_NEAR(office[0].intrinsics.cx, 320.0, 0.5);  // x = 0 at u = 320 in this cloud
}

// PCL's PCD reader is the PCL io module (src/pcl_io), loaded on the first PCD read: missing, it is
// one error naming its path. In a fresh process (the module stays loaded once it is).
TEST(Pcd, AMissingPclIoModuleIsAnErrorNamingItsPath) {
  SEGCAT_SHARED_DATA(dir, "pcl-organized");
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        setenv("SEGCAT_PCL_IO", "/nonexistent/libsegcat_pcl_io.so", 1);
        try {
          readAll(*openSource((dir / "office1.pcd").string(), {}));
        } catch (const Error& e) {
          std::fprintf(stderr, "%s|%s\n", e.file().c_str(), e.reason().c_str());
          std::exit(3);
        }
        std::exit(0);
      },
      testing::ExitedWithCode(3), "/nonexistent/libsegcat_pcl_io.so.PCL io module not found");
}

TEST(Pcd, GrabberSequenceFolderHasTimestampsFromNames) {
  SEGCAT_SHARED_DATA(dir, "pcl-organized/grabber_sequences/pcd");
  const auto frames = readAll(*openSource(dir.string(), {}));
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_DOUBLE_EQ(frames[0].timestamp, 1355494975.814212);  // 20121214T142255.814212 UTC
  EXPECT_NEAR(frames[2].timestamp - frames[0].timestamp, 0.518183, 1e-6);
  EXPECT_FLOAT_EQ(frames[0].depth.at<float>(240, 320), 0.8540000319480896f);
  EXPECT_EQ(frames[0].color.at<cv::Vec3b>(240, 320), cv::Vec3b(0x72, 0x78, 0x7a));
  EXPECT_NEAR(frames[0].intrinsics.fx, 525.0, 0.5);  // pclzf/*.xml: 525, 525, 320, 240
  EXPECT_NEAR(frames[0].intrinsics.cx, 320.0, 0.5);
}

TEST(Pattern, TiffGrabberSequenceByGlobMatchesThePcdDepth) {
  SEGCAT_SHARED_DATA(dir, "pcl-organized/grabber_sequences");
  SourceOptions o;
  o.color_pattern = "tiff/*_rgb.tiff";
  o.depth_pattern = "tiff/*_depth.tiff";
  o.intrinsics = std::array<double, 4>{525, 525, 320, 240};
  const auto tiff = readAll(*openSource(dir.string(), o));
  ASSERT_EQ(tiff.size(), 3u);
  EXPECT_DOUBLE_EQ(tiff[0].timestamp, 1355494975.814212);
  EXPECT_EQ(tiff[0].name, "frame_20121214T142255.814212_rgb");
  EXPECT_FLOAT_EQ(tiff[0].depth.at<float>(240, 320), 0.854f);  // 854 mm, as the PCD's z
  const auto pcd = readAll(*openSource((dir / "pcd").string(), {}));
  ASSERT_EQ(pcd.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    cv::Mat both = (tiff[i].depth > 0) & (pcd[i].depth > 0);
    cv::Mat diff;
    cv::absdiff(tiff[i].depth, pcd[i].depth, diff);
    double worst = 0;
    cv::minMaxLoc(diff, nullptr, &worst, nullptr, nullptr, both);
    EXPECT_LT(worst, 0.0011) << "frame " << i;  // same recording: mm vs float metres
    EXPECT_GT(cv::countNonZero(both), 100000);
  }
}

TEST(Pattern, Open3dSingleFramesInTumNyuAndSunEncodings) {
  SEGCAT_SHARED_DATA(dir, "open3d-rgbd-formats");
  SourceOptions o;
  o.color_pattern = "TUM_color.png";
  o.depth_pattern = "TUM_depth.png";
  o.depth_scale = 5000;
  o.intrinsics_file = (dir / "camera_primesense.json").string();
  auto tum = readAll(*openSource(dir.string(), o));
  ASSERT_EQ(tum.size(), 1u);
  EXPECT_FLOAT_EQ(tum[0].depth.at<float>(240, 320), 10920 / 5000.0f);
  EXPECT_NEAR(medianDepth(tum[0].depth), 2.4, 0.1);
  EXPECT_DOUBLE_EQ(tum[0].intrinsics.cx, 319.5);

  o.color_pattern = "NYU_color.ppm";
  o.depth_pattern = "NYU_depth.pgm";
  o.depth_scale.reset();
  o.depth_encoding = "nyu-raw";
  auto nyu = readAll(*openSource(dir.string(), o));
  ASSERT_EQ(nyu.size(), 1u);
  EXPECT_EQ(nyu[0].color.size(), cv::Size(640, 480));
  // Little-endian raw disparity 977 at (320, 240): 351.3 / (1092.5 - 977).
  EXPECT_FLOAT_EQ(nyu[0].depth.at<float>(240, 320), static_cast<float>(351.3 / (1092.5 - 977)));
  EXPECT_NEAR(medianDepth(nyu[0].depth), 3.3, 0.1);
  EXPECT_TRUE(test::depthIsClean(nyu[0].depth));

  o.color_pattern = "SUN_color.jpg";
  o.depth_pattern = "SUN_depth.png";
  o.depth_encoding = "sun";
  auto sun = readAll(*openSource(dir.string(), o));
  ASSERT_EQ(sun.size(), 1u);
  EXPECT_FLOAT_EQ(sun[0].depth.at<float>(300, 320), 6.375f);  // raw 51000 rotr 3 = 6375 mm
  EXPECT_FLOAT_EQ(sun[0].depth.at<float>(200, 400), 3.010f);  // raw 24080 -> 3010 mm
  EXPECT_EQ(sun[0].depth.at<float>(240, 320), 0.0f);          // raw 0: no reading
  EXPECT_NEAR(medianDepth(sun[0].depth), 2.7, 0.1);
}

}  // namespace
}  // namespace segcat
