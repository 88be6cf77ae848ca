// `--video FILE` on `segment` and `track` end to end (detect: test_cli_detect.cpp): the overlay
// stream as a video with one frame per input frame, the frame rate from the timestamps or --fps,
// and bad paths refused in one line before the run, never damaging an older video.
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <string>

namespace segcat::test {
namespace {

namespace fs = std::filesystem;

constexpr int kFrames = 8;

// Frames decoded from `path` by OpenCV's FFmpeg backend (every frame read, not the header count),
// and the frame rate the container declares.
struct VideoFacts {
  int frames = -1;
  double fps = 0.0;
  cv::Size size;
};
VideoFacts readVideo(const fs::path& path) {
  VideoFacts facts;
  cv::VideoCapture capture(path.string(), cv::CAP_FFMPEG);
  if (!capture.isOpened()) return facts;
  facts.fps = capture.get(cv::CAP_PROP_FPS);
  facts.frames = 0;
  cv::Mat frame;
  while (capture.read(frame)) {
    facts.size = frame.size();
    ++facts.frames;
  }
  return facts;
}

using CliVideo = StaticTabletopSuite<kFrames>;

TEST_F(CliVideo, SegmentWritesOneVideoFramePerInputFrameAtTheInputsRate) {
  const TempDir tmp;
  const fs::path out = tmp / "out";
  const fs::path video = tmp / "segment.mp4";
  const CommandResult r = runSegcat("segment " + shellQuote(sequence()) + " -o " + shellQuote(out) +
                                    " --video " + shellQuote(video) + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const VideoFacts facts = readVideo(video);
  EXPECT_EQ(facts.frames, kFrames);
  EXPECT_NEAR(facts.fps, 30.0, 0.01);
  EXPECT_EQ(facts.size, cv::Size(160, 120));
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["video"]["frames"], kFrames);
  EXPECT_NEAR(summary["video"]["fps"].get<double>(), 30.0, 1e-6);
  EXPECT_EQ(summary["video"]["file"], video.string());
  EXPECT_EQ(countFiles(out / "overlay"), kFrames);  // the overlay pictures are still written
  // No staging file is left beside the video.
  for (const auto& entry : fs::directory_iterator(tmp.path())) {
    EXPECT_EQ(entry.path().filename().string().find(".partial"), std::string::npos) << entry.path();
  }
}

TEST_F(CliVideo, TrackTakesFpsStepAndAVideoInsideTheOutputFolder) {
  const TempDir tmp;
  const fs::path out = tmp / "out";
  // --fps overrides the timestamps; .mkv and .avi containers; --no-overlay still makes the video.
  const CommandResult r =
      runSegcat("track " + shellQuote(sequence()) + " -o " + shellQuote(out) + " --video " +
                shellQuote(tmp / "track.mkv") + " --fps 12 --no-overlay --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  VideoFacts facts = readVideo(tmp / "track.mkv");
  EXPECT_EQ(facts.frames, kFrames);
  EXPECT_NEAR(facts.fps, 12.0, 0.01);
  EXPECT_FALSE(fs::exists(out / "overlay"));

  // Every second frame: 15 fps from the timestamps; the video moves into place with the folder.
  const fs::path out2 = tmp / "out2";
  const CommandResult inside =
      runSegcat("track " + shellQuote(sequence()) + " -o " + shellQuote(out2) + " --video " +
                shellQuote(out2 / "track.avi") + " --step 2 --quiet");
  ASSERT_EQ(inside.exit_code, 0) << inside.err;
  facts = readVideo(out2 / "track.avi");
  EXPECT_EQ(facts.frames, kFrames / 2);
  EXPECT_NEAR(facts.fps, 15.0, 0.01);
}

// PNG and JPEG frames need no OpenCV codec (src/io/image_codec.cpp): with the OpenCV extras module
// missing a run still reads and writes its frames, and only --video, which needs OpenCV's
// writer, fails: one line naming the module, no output left.
TEST_F(CliVideo, WithoutTheOpenCvModuleFramesStillRunAndAVideoIsAOneLineError) {
  const TempDir tmp;
  const std::string module = "/nonexistent/libsegcat_opencv_extras.so";
  setenv("SEGCAT_OPENCV_EXTRAS", module.c_str(), 1);
  const CommandResult plain = runSegcat("segment " + shellQuote(sequence()) + " -o " +
                                        shellQuote(tmp / "plain") + " --quiet");
  const CommandResult video =
      runSegcat("segment " + shellQuote(sequence()) + " -o " + shellQuote(tmp / "video") +
                " --video " + shellQuote(tmp / "run.mp4") + " --quiet");
  unsetenv("SEGCAT_OPENCV_EXTRAS");
  EXPECT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_EQ(countFiles(tmp / "plain" / "labels"), kFrames);
  EXPECT_EQ(video.exit_code, 1);
  EXPECT_EQ(video.err, "segcat: " + module + ": OpenCV extras module not found (set " +
                           "SEGCAT_OPENCV_EXTRAS to its path)\n");
  EXPECT_FALSE(fs::exists(tmp / "video"));
  EXPECT_FALSE(fs::exists(tmp / "run.mp4"));
}

TEST_F(CliVideo, BadVideoPathsAreOneLineErrorsThatKeepTheOldVideo) {
  const TempDir tmp;
  const fs::path video = tmp / "old.mp4";
  ASSERT_EQ(runSegcat("segment " + shellQuote(sequence()) + " -o " + shellQuote(tmp / "first") +
                      " --video " + shellQuote(video) + " --count 3 --quiet")
                .exit_code,
            0);
  const std::string before = readFile(video);
  ASSERT_FALSE(before.empty());
  std::ofstream(tmp / "a-file") << "not a folder";

  struct Case {
    std::string args;
    std::string file;    // named first in the message
    std::string reason;  // part of the message
  };
  const std::vector<Case> cases = {
      {"--video " + shellQuote(tmp / "run.gif"), (tmp / "run.gif").string(),
       "unsupported video extension '.gif'"},
      {"--video " + shellQuote(tmp / "missing" / "run.mp4"), (tmp / "missing" / "run.mp4").string(),
       "does not exist"},
      {"--video " + shellQuote(tmp / "a-file" / "run.mp4"), (tmp / "a-file" / "run.mp4").string(),
       "is not a folder"},
      {"--video " + shellQuote(tmp.path()) + "/x.mp4 --overwrite --start 100", sequence().string(),
       "no frames"},
      {"--video " + shellQuote(video), video.string(), "exists"},
      {"--video " + shellQuote(video) + " --overwrite --start 100", sequence().string(),
       "no frames"},
      {"--video " + shellQuote(sequence() / "x.mp4") + " --overwrite",
       (sequence() / "x.mp4").string(), "inside the input"},
  };
  for (const Case& c : cases) {
    const CommandResult r = runSegcat("segment " + shellQuote(sequence()) + " -o " +
                                      shellQuote(tmp / "out") + " " + c.args + " --quiet");
    EXPECT_EQ(r.exit_code, 1) << c.args;
    EXPECT_EQ(r.err.rfind("segcat: " + c.file + ": ", 0), 0u) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.reason), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(readFile(video), before) << c.args;
    EXPECT_FALSE(fs::exists(tmp / "out")) << c.args;
  }
  EXPECT_FALSE(fs::exists(tmp / "x.mp4"));
  // --fps needs --video and must be positive.
  EXPECT_NE(runSegcat("segment " + shellQuote(sequence()) + " -o " + shellQuote(tmp / "out") +
                      " --fps 10 --quiet")
                .exit_code,
            0);
  EXPECT_NE(runSegcat("segment " + shellQuote(sequence()) + " -o " + shellQuote(tmp / "out") +
                      " --video " + shellQuote(tmp / "y.mp4") + " --fps 0 --quiet")
                .exit_code,
            0);
  // The staging files of the failed runs are gone.
  for (const auto& entry : fs::directory_iterator(tmp.path())) {
    EXPECT_EQ(entry.path().filename().string().find(".partial"), std::string::npos) << entry.path();
  }
}

}  // namespace
}  // namespace segcat::test
