// segcat's own PNG and JPEG decoding (src/io/image_codec.cpp) gives exactly what cv::imdecode
// gives, and the formats and cases it leaves to OpenCV (the OpenCV extras module) still decode.
#include "io/image_codec.hpp"
#include "segcat/core.hpp"
#include "segcat/output.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace segcat {
namespace {

namespace fs = std::filesystem;

std::vector<unsigned char> fileBytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Both flags: same type, same size, every pixel equal.
void expectDecodesAsOpenCv(const std::vector<unsigned char>& bytes, const std::string& what) {
  for (const int flags : {cv::IMREAD_COLOR, cv::IMREAD_UNCHANGED}) {
    SCOPED_TRACE(what + (flags == cv::IMREAD_COLOR ? " IMREAD_COLOR" : " IMREAD_UNCHANGED"));
    const cv::Mat expected = cv::imdecode(bytes, flags);
    ASSERT_FALSE(expected.empty());
    cv::Mat ours;
    io::decodeImage(bytes, flags, ours, what);
    ASSERT_EQ(ours.type(), expected.type());
    ASSERT_EQ(ours.size(), expected.size());
    EXPECT_EQ(cv::norm(ours, expected, cv::NORM_INF), 0.0);
  }
}

cv::Mat pattern(int type) {
  cv::Mat m(37, 53, type);
  cv::RNG rng(7);
  rng.fill(m, cv::RNG::UNIFORM, 0, CV_MAT_DEPTH(type) == CV_16U ? 65536 : 256);
  return m;
}

std::vector<unsigned char> encoded(const std::string& ext, const cv::Mat& image,
                                   const std::vector<int>& params = {}) {
  std::vector<unsigned char> bytes;
  EXPECT_TRUE(cv::imencode(ext, image, bytes, params));
  return bytes;
}

TEST(ImageCodec, EveryPngLayoutDecodesAsOpenCvDoes) {
  for (const int type : {CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1, CV_16UC3, CV_16UC4}) {
    expectDecodesAsOpenCv(encoded(".png", pattern(type)), "png type " + std::to_string(type));
  }
}

TEST(ImageCodec, GreyAndColourJpegsDecodeAsOpenCvDoes) {
  for (const int type : {CV_8UC1, CV_8UC3}) {
    for (const int quality : {50, 95}) {
      expectDecodesAsOpenCv(encoded(".jpg", pattern(type), {cv::IMWRITE_JPEG_QUALITY, quality}),
                            "jpeg type " + std::to_string(type) + " q" + std::to_string(quality));
    }
  }
}

// The real recordings' colour JPEGs and PNGs and their 16-bit depth PNGs.
TEST(ImageCodec, TheSharedRecordingsDecodeAsOpenCvDoes) {
  SEGCAT_SHARED_DATA(data, "");
  const std::vector<fs::path> files = {
      data / "7scenes-redkitchen-tsdf/frame-000000.color.jpg",
      data / "7scenes-redkitchen-tsdf/frame-000000.depth.png",
      data / "tum-fr3-cabinet-cubeslam/raw_imgs/0000_rgb_raw.jpg",
      data / "tum-fr3-cabinet-cubeslam/depth_imgs/0000_depth_raw.png",
      data / "open3d-rgbd-formats/SUN_color.jpg",
      data / "open3d-rgbd-formats/SUN_depth.png",
      data / "open3d-rgbd-formats/TUM_color.png",
      data / "open3d-rgbd-formats/TUM_depth.png"};
  for (const fs::path& file : files) {
    ASSERT_TRUE(fs::exists(file)) << file;
    expectDecodesAsOpenCv(fileBytes(file), file.string());
  }
}

// PNG and JPEG need no OpenCV codec: with the extras module missing they still decode, and a BMP
// is an error naming the module. In a fresh process (the module stays loaded once it is).
TEST(ImageCodec, PngAndJpegNeedNoOpenCvModule) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const std::vector<unsigned char> png = encoded(".png", pattern(CV_16UC1));
  const std::vector<unsigned char> jpeg = encoded(".jpg", pattern(CV_8UC3));
  const std::vector<unsigned char> bmp = encoded(".bmp", pattern(CV_8UC3));
  EXPECT_EXIT(
      {
        setenv("SEGCAT_OPENCV_EXTRAS", "/nonexistent/libsegcat_opencv_extras.so", 1);
        cv::Mat image;
        io::decodeImage(png, cv::IMREAD_UNCHANGED, image, "a.png");
        io::decodeImage(jpeg, cv::IMREAD_COLOR, image, "a.jpg");
        try {
          io::decodeImage(bmp, cv::IMREAD_COLOR, image, "a.bmp");
        } catch (const Error& e) {
          std::fprintf(stderr, "%s|%s\n", e.file().c_str(), e.reason().c_str());
          std::exit(3);
        }
        std::exit(0);
      },
      testing::ExitedWithCode(3),
      "/nonexistent/libsegcat_opencv_extras.so.OpenCV extras module not found");
}

// Formats segcat does not decode itself go to OpenCV: the same pixels.
TEST(ImageCodec, OtherFormatsGoThroughOpenCv) {
  expectDecodesAsOpenCv(encoded(".bmp", pattern(CV_8UC3)), "bmp");
  expectDecodesAsOpenCv(encoded(".pgm", pattern(CV_16UC1)), "pgm");
  expectDecodesAsOpenCv(encoded(".tiff", pattern(CV_16UC1)), "tiff");
}

// A JPEG whose Exif block says "rotate 90°": cv::imdecode turns it, and so does decodeImage.
TEST(ImageCodec, AnExifOrientationIsAppliedAsOpenCvDoes) {
  std::vector<unsigned char> jpeg = encoded(".jpg", pattern(CV_8UC3));
  // APP1: "Exif\0\0", little-endian TIFF header, one IFD entry: Orientation (0x0112), SHORT, 6.
  const std::vector<unsigned char> app1 = {0xFF, 0xE1, 0x00, 0x22, 'E',  'x',  'i',  'f',  0,
                                           0,    'I',  'I',  0x2A, 0x00, 0x08, 0x00, 0x00, 0x00,
                                           0x01, 0x00, 0x12, 0x01, 0x03, 0x00, 0x01, 0x00, 0x00,
                                           0x00, 0x06, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
  jpeg.insert(jpeg.begin() + 2, app1.begin(), app1.end());
  const cv::Mat expected = cv::imdecode(jpeg, cv::IMREAD_COLOR);
  ASSERT_EQ(expected.size(), cv::Size(37, 53));  // turned
  expectDecodesAsOpenCv(jpeg, "jpeg with Exif orientation 6");
}

TEST(ImageCodec, CorruptDataIsAnErrorNamingTheSource) {
  std::vector<unsigned char> png = encoded(".png", pattern(CV_8UC3));
  png[20] ^= 0xFF;  // inside IHDR: its CRC no longer matches
  cv::Mat image;
  try {
    io::decodeImage(png, cv::IMREAD_COLOR, image, "broken.png");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), "broken.png");
    EXPECT_EQ(e.reason().rfind("cannot decode image", 0), 0u) << e.reason();
  }
  std::vector<unsigned char> jpeg = {0xFF, 0xD8, 0xFF, 0xC0, 0x00, 0x03, 0x00, 0xFF, 0xD9};
  EXPECT_THROW(io::decodeImage(jpeg, cv::IMREAD_COLOR, image, "broken.jpg"), Error);
  const std::vector<unsigned char> text = {'h', 'e', 'l', 'l', 'o'};
  EXPECT_THROW(io::decodeImage(text, cv::IMREAD_COLOR, image, "hello.txt"), Error);
}

// writeImage and readImage round trip the frame image types as PNG, and other formats by OpenCV.
TEST(ImageCodec, WriteImageAndReadImageRoundTrip) {
  test::TempDir dir;
  for (const int type : {CV_8UC1, CV_8UC3, CV_16UC1}) {
    const cv::Mat image = pattern(type);
    writeImage(dir / "a.png", image);
    EXPECT_EQ(cv::norm(readImage(dir / "a.png", cv::IMREAD_UNCHANGED), image, cv::NORM_INF), 0.0);
    EXPECT_EQ(
        cv::norm(cv::imread((dir / "a.png").string(), cv::IMREAD_UNCHANGED), image, cv::NORM_INF),
        0.0);
  }
  const cv::Mat image = pattern(CV_8UC3);
  writeImage(dir / "b.bmp", image);
  EXPECT_EQ(cv::norm(readImage(dir / "b.bmp", cv::IMREAD_COLOR), image, cv::NORM_INF), 0.0);
  EXPECT_THROW(writeImage(dir / "missing-folder" / "c.png", image), Error);
  EXPECT_THROW(readImage(dir / "none.png", cv::IMREAD_COLOR), Error);
}

}  // namespace
}  // namespace segcat
