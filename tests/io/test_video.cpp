// VideoOutput and fpsFromTimestamps: frame rate from timestamps, frames written and read back,
// staging beside the target, and the checks done before the run.
#include "segcat/core.hpp"
#include "segcat/output.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <opencv2/videoio.hpp>

#include <limits>

namespace segcat::test {
namespace {

namespace fs = std::filesystem;

int decodedFrames(const fs::path& path) {
  cv::VideoCapture capture(path.string(), cv::CAP_FFMPEG);
  int frames = 0;
  cv::Mat frame;
  while (capture.read(frame)) ++frames;
  return frames;
}

TEST(Video, FpsIsOneOverTheMedianPositiveInterval) {
  EXPECT_DOUBLE_EQ(fpsFromTimestamps({0.0, 0.1, 0.2, 0.35}), 10.0);
  EXPECT_DOUBLE_EQ(fpsFromTimestamps({0.0, 0.1, 0.3}), 6.667);  // even count: the mean, 1 / 0.15
  EXPECT_DOUBLE_EQ(fpsFromTimestamps({0.0, 0.033333, 0.066667, 0.1}), 30.0);  // µs timestamps
  // A dropped frame, a repeated and a NaN timestamp do not change it.
  EXPECT_NEAR(fpsFromTimestamps({1.0, 1.04, 1.08, 1.16, 1.16, 1.20,
                                 std::numeric_limits<double>::quiet_NaN(), 1.24}),
              25.0, 1e-12);
  EXPECT_EQ(fpsFromTimestamps({}), 0.0);
  EXPECT_EQ(fpsFromTimestamps({5.0}), 0.0);
  EXPECT_EQ(fpsFromTimestamps({0.0, 0.0, 0.0}), 0.0);
}

TEST(Video, WritesEveryFrameThroughAStagingFile) {
  const TempDir tmp;
  const fs::path path = tmp / "v.mp4";
  {
    VideoOutput video(path, 0.0, false);
    cv::Mat frame(48, 64, CV_8UC3, cv::Scalar(10, 200, 30));
    for (int i = 0; i < 40; ++i) video.add(frame, 0.05 * i);  // past kProbeFrames
    EXPECT_FALSE(fs::exists(path));
    EXPECT_EQ(video.frames(), 40);
    EXPECT_THROW(video.add(cv::Mat(10, 10, CV_8UC3), 2.0), Error);  // another size
    video.commit();
    EXPECT_DOUBLE_EQ(video.fps(), 20.0);
  }
  EXPECT_EQ(decodedFrames(path), 40);
  EXPECT_EQ(countFiles(tmp.path()), 1);  // no staging file left

  {  // Constant timestamps (a PCD folder): the default rate. An unfinished video leaves nothing.
    VideoOutput video(tmp / "w.avi", 0.0, false);
    video.add(cv::Mat(48, 64, CV_8UC3, cv::Scalar::all(0)), 0.0);
    video.add(cv::Mat(48, 64, CV_8UC3, cv::Scalar::all(0)), 0.0);
    video.finish();
    EXPECT_DOUBLE_EQ(video.fps(), VideoOutput::kDefaultFps);
  }
  EXPECT_FALSE(fs::exists(tmp / "w.avi"));
  EXPECT_EQ(countFiles(tmp.path()), 1);
}

TEST(Video, RefusesBadPathsBeforeTheRun) {
  const TempDir tmp;
  EXPECT_THROW(VideoOutput(tmp / "v.gif", 0.0, false), Error);
  EXPECT_THROW(VideoOutput(tmp / "no" / "v.mp4", 0.0, false), Error);
  EXPECT_THROW(VideoOutput(tmp.path(), 0.0, true), Error);
  EXPECT_THROW(VideoOutput(tmp / "v.mp4", -1.0, false), Error);
  VideoOutput empty(tmp / "v.mp4", 0.0, false);
  EXPECT_THROW(empty.commit(), Error);  // no frames
}

}  // namespace
}  // namespace segcat::test
