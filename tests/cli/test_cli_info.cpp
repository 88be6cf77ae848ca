// `segcat info` end to end: every shared dataset with its documented flags, and bad input giving
// exit code 1 with one line on stderr.
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <fstream>

namespace segcat {
namespace {

namespace fs = std::filesystem;

nlohmann::json infoJson(const std::string& args) {
  const test::CommandResult r = test::runSegcat("info " + args + " --json");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return r.exit_code == 0 ? nlohmann::json::parse(r.out) : nlohmann::json::object();
}

TEST(CliInfo, SevenScenes) {
  SEGCAT_SHARED_DATA(dir, "7scenes-redkitchen-tsdf");
  const auto j = infoJson(test::shellQuote(dir));
  EXPECT_EQ(j["format"], "7scenes");
  EXPECT_EQ(j["frames"], 300);
  EXPECT_EQ(j["width"], 640);
  EXPECT_EQ(j["height"], 480);
  EXPECT_DOUBLE_EQ(j["intrinsics"]["fx"].get<double>(), 585.0);
  EXPECT_EQ(j["intrinsics_origin"], (dir / "camera-intrinsics.txt").string());
  EXPECT_EQ(j["frames_with_pose"], 300);
  EXPECT_NEAR(j["depth"]["median"].get<double>(), 1.8995, 0.0006);  // measured, 1 mm bins
  EXPECT_GT(j["valid_depth_share"].get<double>(), 0.85);
  EXPECT_TRUE(j["warnings"].empty());
}

TEST(CliInfo, TumCabinetByPatternAndTextReport) {
  SEGCAT_SHARED_DATA(dir, "tum-fr3-cabinet-cubeslam");
  const std::string flags =
      test::shellQuote(dir) +
      " --color 'raw_imgs/%04d_rgb_raw.jpg' --depth 'depth_imgs/%04d_depth_raw.png' --depth-scale "
      "5000 --poses truth_cam_poses.txt --intrinsics 535.4,539.2,320.1,247.6";
  const test::CommandResult r = test::runSegcat("info " + flags);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("format       pattern\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("frames       58\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("resolution   640x480\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("fx 535.40  fy 539.20  cx 320.10  cy 247.60"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("poses        58 of 58 frames\n"), std::string::npos) << r.out;
  EXPECT_TRUE(r.err.empty()) << r.err;  // piped: no progress bar, no warnings
  const auto j = infoJson(flags + " --start 8 --count 10 --step 5");
  EXPECT_EQ(j["frames"], 10);  // 8, 13, ..., 53
}

TEST(CliInfo, PcdFoldersAndFiles) {
  SEGCAT_SHARED_DATA(mosd, "pcl-mosd-labeled");
  SEGCAT_SHARED_DATA(organized, "pcl-organized");
  auto j = infoJson(test::shellQuote(mosd));
  EXPECT_EQ(j["format"], "pcd");
  EXPECT_EQ(j["frames"], 13);
  EXPECT_NEAR(j["intrinsics"]["fx"].get<double>(), 525.0, 0.01);
  EXPECT_EQ(j["intrinsics_origin"], "estimated from the organized XYZ (per cloud)");
  EXPECT_EQ(j["frames_with_pose"], 0);
  j = infoJson(test::shellQuote(organized));
  EXPECT_EQ(j["frames"], 8);  // 5 single clouds + the 3-frame grabber sequence
  j = infoJson(test::shellQuote(organized / "grabber_sequences" / "pcd"));
  EXPECT_EQ(j["frames"], 3);
  EXPECT_DOUBLE_EQ(j["time"]["first"].get<double>(), 1355494975.814212);
  j = infoJson(
      test::shellQuote(organized / "grabber_sequences") +
      " --color 'tiff/*_rgb.tiff' --depth 'tiff/*_depth.tiff' --intrinsics 525,525,320,240");
  EXPECT_EQ(j["format"], "pattern");
  EXPECT_EQ(j["frames"], 3);
  EXPECT_NEAR(j["depth"]["median"].get<double>(), 0.8785, 0.0006);  // same as the PCDs'
}

TEST(CliInfo, Open3dEncodingsMatchSourceMedians) {
  SEGCAT_SHARED_DATA(dir, "open3d-rgbd-formats");
  const std::string k = " --intrinsics-file " + test::shellQuote(dir / "camera_primesense.json");
  struct Case {
    const char* flags;
    double median;  // SOURCE.md
  };
  for (const Case& c :
       {Case{"--color TUM_color.png --depth TUM_depth.png --depth-scale 5000", 2.4},
        Case{"--color NYU_color.ppm --depth NYU_depth.pgm --depth-encoding nyu-raw", 3.3},
        Case{"--color SUN_color.jpg --depth SUN_depth.png --depth-encoding sun", 2.7}}) {
    SCOPED_TRACE(c.flags);
    const auto j = infoJson(test::shellQuote(dir) + " " + c.flags + k);
    EXPECT_EQ(j["frames"], 1);
    EXPECT_NEAR(j["depth"]["median"].get<double>(), c.median, 0.05);
    EXPECT_DOUBLE_EQ(j["intrinsics"]["cx"].get<double>(), 319.5);
  }
}

// Exit 1 and exactly one stderr line "segcat: FILE: ...REASON...".
void expectOneLineError(const std::string& args, const std::string& file,
                        const std::string& reason) {
  SCOPED_TRACE(args);
  const test::CommandResult r = test::runSegcat("info " + args);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(r.err.rfind("segcat: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find(file), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(reason), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

TEST(CliInfo, BadInputExitsWithOneLine) {
  test::TempDir dir;
  const auto d = dir.path();
  cv::imwrite((d / "c.png").string(), cv::Mat(48, 64, CV_8UC3, cv::Scalar(1, 2, 3)));
  cv::imwrite((d / "d.png").string(), cv::Mat(48, 64, CV_16U, cv::Scalar(1000)));
  cv::imwrite((d / "d8.png").string(), cv::Mat(48, 64, CV_8U, cv::Scalar(1)));
  cv::imwrite((d / "small.png").string(), cv::Mat(24, 32, CV_16U, cv::Scalar(1000)));
  {
    std::ifstream in(d / "d.png", std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(d / "cut.png", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  std::ofstream(d / "k.txt") << "525 525 cx 239.5\n";
  std::ofstream(d / "bad.pcd") << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                                  "WIDTH -3\nHEIGHT 2\nPOINTS 6\nDATA ascii\n";
  std::ofstream(d / "flat.pcd")
      << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
         "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n0 0 1\n0 0 1\n";
  fs::create_directories(d / "empty_lists");
  std::ofstream(d / "empty_lists" / "rgb.txt") << "";
  std::ofstream(d / "empty_lists" / "depth.txt") << "";
  const std::string k = " --intrinsics 525,525,319.5,239.5";
  expectOneLineError(test::shellQuote(d / "nope"), (d / "nope").string(), "no such file or folder");
  expectOneLineError(test::shellQuote(d / "empty_lists") + k,
                     (d / "empty_lists" / "rgb.txt").string(), "empty list file");
  expectOneLineError(test::shellQuote(d) + " --color c.png --depth cut.png" + k,
                     (d / "cut.png").string(), "truncated PNG");
  expectOneLineError(test::shellQuote(d) + " --color c.png --depth d8.png" + k,
                     (d / "d8.png").string(), "8-bit depth image");
  expectOneLineError(test::shellQuote(d) + " --color c.png --depth small.png" + k,
                     (d / "small.png").string(), "does not match colour");
  expectOneLineError(test::shellQuote(d) + " --color c.png --depth d.png --intrinsics-file " +
                         test::shellQuote(d / "k.txt"),
                     (d / "k.txt").string(), "'cx' is not a number");
  expectOneLineError(test::shellQuote(d / "bad.pcd"), (d / "bad.pcd").string(), "corrupted header");
  expectOneLineError(test::shellQuote(d / "flat.pcd"), (d / "flat.pcd").string(),
                     "not organized (height 1)");
  expectOneLineError("openni2://", "openni2://", "no OpenNI2 device found");
}

}  // namespace
}  // namespace segcat
