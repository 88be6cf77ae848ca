// FrameImageWriter: the same files as OutputFolder's writers, from several threads at once.
#include "io/png_writer.hpp"
#include "segcat/core.hpp"
#include "segcat/frame_images.hpp"
#include "segcat/output.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <thread>
#include <vector>

namespace segcat {
namespace {

cv::Mat labelImage(int seed) {
  cv::Mat labels(48, 64, CV_32S);
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x) labels.at<int>(y, x) = (x / 8 + y / 6 * 8 + seed) % 300;
  }
  return labels;
}

cv::Mat overlayImage(int seed) {
  cv::Mat bgr(48, 64, CV_8UC3);
  cv::randu(bgr, cv::Scalar::all(0), cv::Scalar::all(255));
  bgr.at<cv::Vec3b>(0, 0) = cv::Vec3b(static_cast<uchar>(seed), 0, 0);
  return bgr;
}

TEST(FrameImageWriter, WritesTheBytesOutputFolderWrites) {
  test::TempDir dir;
  OutputFolder a(dir / "a", false), b(dir / "b", false);
  const FrameImageWriter images(b);
  cv::Mat scratch;
  const cv::Mat labels = labelImage(1), overlay = overlayImage(1);
  cv::Mat objects(48, 64, CV_16U, cv::Scalar(0));
  objects(cv::Rect(10, 10, 20, 12)).setTo(2);
  a.writeLabels(3, labels);
  a.writeObjects(3, objects);
  a.writeOverlay(3, overlay);
  images.writeLabels(3, labels, scratch);
  images.writeObjects(3, objects, scratch);
  images.writeOverlay(3, overlay);
  a.commit();
  b.commit();
  for (const char* file : {"labels/000003.png", "objects/000003.png", "overlay/000003.png"}) {
    const std::string bytes = test::readFile(dir / "a" / file);
    EXPECT_FALSE(bytes.empty()) << file;
    EXPECT_EQ(bytes, test::readFile(dir / "b" / file)) << file;
  }
  EXPECT_EQ(cv::countNonZero(readLabelImage(dir / "b" / "labels/000003.png") != labels), 0);
  EXPECT_EQ(
      cv::norm(cv::imread((dir / "b" / "overlay/000003.png").string()), overlay, cv::NORM_INF),
      0.0);
}

TEST(FrameImageWriter, ThreadsWritingDifferentFramesEachGetTheirOwnFile) {
  test::TempDir dir;
  OutputFolder folder(dir / "out", false);
  const FrameImageWriter images(folder);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      cv::Mat scratch;
      for (int i = 0; i < 6; ++i) {
        const int frame = t * 6 + i;
        images.writeLabels(frame, labelImage(frame), scratch);
        images.writeOverlay(frame, overlayImage(frame));
      }
    });
  }
  for (std::thread& t : threads) t.join();
  folder.commit();
  EXPECT_EQ(test::countFiles(dir / "out" / "labels"), 24);
  EXPECT_EQ(test::countFiles(dir / "out" / "overlay"), 24);
  for (int frame = 0; frame < 24; ++frame) {
    const cv::Mat back = readLabelImage(dir / "out" / "labels" / frameFileName(frame));
    EXPECT_EQ(cv::countNonZero(back != labelImage(frame)), 0) << frame;
  }
}

TEST(FrameImageWriter, RefusesWrongTypesLikeOutputFolder) {
  test::TempDir dir;
  OutputFolder folder(dir / "out", false);
  const FrameImageWriter images(folder);
  cv::Mat scratch;
  try {
    images.writeLabels(3, cv::Mat(4, 4, CV_8U, cv::Scalar(1)), scratch);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "labels/000003.png: label image must be CV_32S or CV_16U");
  }
  cv::Mat big(4, 4, CV_32S, cv::Scalar(70000));
  EXPECT_THROW(images.writeLabels(0, big, scratch), Error);
  EXPECT_THROW(images.writeOverlay(0, cv::Mat(4, 4, CV_8U)), Error);
}

// The libdeflate encoder (io/png_writer.hpp): what OpenCV's decoder reads back is the image, for
// every type it writes, odd sizes, a single pixel, a non-contiguous view and values that wrap
// around in the SUB filter (0 next to 255 / 65535).
TEST(PngWriter, EveryTypeDecodesToTheSameImage) {
  cv::RNG rng(7);
  for (const int type : {CV_8UC1, CV_8UC3, CV_16UC1}) {
    for (const cv::Size size : {cv::Size(1, 1), cv::Size(3, 2), cv::Size(641, 37)}) {
      cv::Mat image(size, type);
      rng.fill(image, cv::RNG::UNIFORM, 0, type == CV_16UC1 ? 65536 : 256);
      image.at<std::uint8_t>(0, 0) = 0;
      ASSERT_TRUE(io::pngEncodable(image));
      std::vector<std::uint8_t> png;
      io::encodePng(image, png);
      const cv::Mat back = cv::imdecode(png, cv::IMREAD_UNCHANGED);
      ASSERT_EQ(back.type(), type) << size;
      EXPECT_EQ(cv::norm(back, image, cv::NORM_INF), 0.0) << type << " " << size;
    }
  }
  const cv::Mat view = overlayImage(3)(cv::Rect(5, 4, 17, 9));  // rows not contiguous
  std::vector<std::uint8_t> png;
  io::encodePng(view, png);
  EXPECT_EQ(cv::norm(cv::imdecode(png, cv::IMREAD_UNCHANGED), view, cv::NORM_INF), 0.0);
  cv::Mat stripes(4, 6, CV_16UC1);
  for (int x = 0; x < 6; ++x) stripes.col(x).setTo(x % 2 == 0 ? 0 : 65535);
  io::encodePng(stripes, png);
  EXPECT_EQ(cv::norm(cv::imdecode(png, cv::IMREAD_UNCHANGED), stripes, cv::NORM_INF), 0.0);
  EXPECT_FALSE(io::pngEncodable(cv::Mat(2, 2, CV_32F)));
  EXPECT_FALSE(io::pngEncodable(cv::Mat()));
}

}  // namespace
}  // namespace segcat
