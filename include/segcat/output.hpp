// Output folders (SPEC §7): labels/, objects/, overlay/ PNGs, frames.jsonl and summary.json, the
// overlay video (--video), plus the overlay colouring and per-stage timing summary every command
// shares.
#pragma once

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace segcat {

// One run's output folder. Everything is written into a staging folder `.NAME.partial-PID` beside
// `dir`; commit() moves it into place, so a run that fails (bad input, crash, Ctrl-C) never leaves
// a half-written folder and never damages the output of an earlier run. SIGINT, SIGTERM and SIGHUP
// remove the staging folder before the process ends (a signal during commit() waits for it), and
// staging folders left by processes that no longer run (SIGKILL) are removed by the next run into
// the same folder (docs/reliability.md "Signals").
class OutputFolder {
 public:
  // Refuses an existing non-empty `dir` unless `overwrite` (then it is replaced at commit()), and
  // any `dir` that is, contains or lies inside one of `inputs` (files or folders the run reads;
  // "" and device URIs like openni2:// are skipped), before anything is written or removed.
  OutputFolder(std::filesystem::path dir, bool overwrite,
               const std::vector<std::string>& inputs = {});
  ~OutputFolder();  // removes the staging folder unless committed
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  // labels/NNNNNN.png: 16-bit segment labels (CV_32S or CV_16U in; 0 = no depth).
  void writeLabels(int frame, const cv::Mat& labels);
  // objects/NNNNNN.png: 16-bit object mask (0 background, else the detection's instance number).
  void writeObjects(int frame, const cv::Mat& mask);
  // overlay/NNNNNN.png: a picture for people (CV_8UC3 BGR).
  void writeOverlay(int frame, const cv::Mat& bgr);
  // One line of frames.jsonl.
  void appendFrame(const nlohmann::json& record);
  // summary.json (pretty-printed).
  void writeSummary(const nlohmann::json& summary);
  // Any other file of the run (map.json, README, ...), relative to the folder.
  void writeText(const std::string& relative, const std::string& contents);
  void writeImage(const std::string& relative, const cv::Mat& image);

  // Moves the finished run to `dir()`. Without it the run leaves nothing behind.
  void commit();

  const std::filesystem::path& dir() const { return dir_; }
  const std::filesystem::path& staging() const { return staging_; }

 private:
  void moveIntoPlace();
  std::filesystem::path dir_;
  std::filesystem::path staging_;
  std::ofstream frames_;
  cv::Mat scratch16_;
  bool committed_ = false;
  int signal_slot_ = -1;  // registration for the SIGINT/SIGTERM cleanup
};

// A video of a run's overlay stream (`--video FILE`), written with OpenCV's VideoWriter (FFmpeg
// backend): .mp4 and .mkv as H.264 (fourcc avc1, mp4v when the encoder is missing), .avi as MJPG.
// Like OutputFolder it never damages an older file: frames go to a staging file
// `.STEM.partial-PID.EXT` beside `path` (removed on failure, Ctrl-C and SIGTERM), and commit()
// moves it into place. A `path` inside the run's OutputFolder is staged inside that folder's
// staging folder instead, and moves into place with it. The frame rate is `fps` when given (> 0),
// else 1 / the median interval between the timestamps of the first kProbeFrames frames (buffered
// until then), else kDefaultFps.
class VideoOutput {
 public:
  static constexpr int kProbeFrames = 30;
  static constexpr double kDefaultFps = 30.0;

  // Checks everything that can be checked before the run, with Error(path, reason): the extension,
  // an existing file (refused unless `overwrite`) or folder at `path`, a missing or unwritable
  // folder, overlap with `inputs` (as OutputFolder).
  VideoOutput(std::filesystem::path path, double fps, bool overwrite,
              const std::vector<std::string>& inputs = {}, const OutputFolder* folder = nullptr);
  ~VideoOutput();  // removes the staging file unless committed
  VideoOutput(const VideoOutput&) = delete;
  VideoOutput& operator=(const VideoOutput&) = delete;

  // Appends one CV_8UC3 BGR frame; every frame must have the first one's size.
  void add(const cv::Mat& bgr, double timestamp);
  // Encodes what is buffered and closes the file; Error(path, "no frames ...") when none came.
  void finish();
  // finish(), then moves the file into place (for a path inside `folder`: call it after the
  // folder's commit(); then there is nothing left to move).
  void commit();

  const std::filesystem::path& path() const { return path_; }
  int frames() const { return frames_; }
  double fps() const { return fps_; }  // 0 until the writer is open
  std::string fourcc() const { return fourcc_; }

 private:
  void open();
  std::filesystem::path path_;
  std::filesystem::path staging_;
  bool in_folder_ = false;  // staged inside an OutputFolder's staging folder
  double requested_fps_ = 0.0;
  double fps_ = 0.0;
  std::string fourcc_;
  std::vector<cv::Mat> buffered_;
  std::vector<double> timestamps_;
  cv::Size size_;
  int frames_ = 0;
  bool finished_ = false;
  bool committed_ = false;
  int signal_slot_ = -1;
  struct Writer;
  std::unique_ptr<Writer> writer_;
};

// Frames per second from frame timestamps (seconds): 1 / the median of the positive intervals
// between consecutive timestamps, rounded to 0.001; 0 when there is none.
double fpsFromTimestamps(const std::vector<double>& timestamps);

// Throws Error(output, reason) when `output` is, contains or lies inside one of `inputs` (after
// resolving symbolic links and `..`); "" and URIs (openni2://...) in `inputs` are skipped.
void refuseOutputOverlappingInputs(const std::filesystem::path& output,
                                   const std::vector<std::string>& inputs);

// The file name of frame `frame` in labels/, objects/, overlay/: NNNNNN.png.
std::string frameFileName(int frame);

// Reads a 16-bit label or object PNG back as CV_32S; Error naming the file when it is not 16-bit.
cv::Mat readLabelImage(const std::filesystem::path& path);

// Reads an image file as cv::imread(file, flags) does, with the readers' checks (a regular file,
// size limits, truncation); Error naming the file and the reason. PNG and JPEG are decoded by
// segcat itself, other formats by OpenCV in the OpenCV extras module (docs/architecture.md).
cv::Mat readImage(const std::filesystem::path& file, int flags);

// Writes an image as cv::imwrite(file, image) does (format from the extension): PNGs of the types
// the frame images use (8-bit grey or BGR, 16-bit grey) with segcat's own encoder, anything else
// through OpenCV. Error naming the file on failure.
void writeImage(const std::filesystem::path& file, const cv::Mat& image);

// A stable, well-spread colour for an id (segment label, track id, instance), never black.
cv::Vec3b idColor(std::int64_t id);

// Blends `color` with one colour per label (colour of label l = idColor(ids[l]) when `ids` is
// given, else idColor(l)); label 0 is left as it is, and boundaries between labels are drawn dark.
void drawLabelOverlay(const cv::Mat& color, const cv::Mat& labels,
                      const std::vector<std::int64_t>* ids, double alpha, cv::Mat& out);

// Per-stage wall times of a run: mean, median, p90 and max per stage, in ms. Memory is bounded for
// streams of any length: count, mean and max are exact; median and p90 are exact up to
// kMaxSamples frames and taken from a uniform random sample of kMaxSamples frames beyond.
class StageTimes {
 public:
  static constexpr std::size_t kMaxSamples = 8192;  // per stage (64 KiB)

  void add(const std::string& stage, double ms);
  void add(const nlohmann::json& timing_ms);  // every numeric member of a frame's timing_ms
  nlohmann::json summary() const;
  double median(const std::string& stage) const;  // NaN when the stage was never timed

 private:
  struct Stage {
    std::vector<double> samples;  // every value, or a reservoir sample of kMaxSamples of them
    std::size_t count = 0;
    double sum = 0.0;
    double max = 0.0;
    std::uint64_t random = 0x9E3779B97F4A7C15ull;  // reservoir choice (deterministic)
  };
  std::map<std::string, Stage> stages_;
};

}  // namespace segcat
