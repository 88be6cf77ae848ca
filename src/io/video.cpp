// The overlay video of a run (--video FILE): OpenCV's VideoWriter through its FFmpeg backend,
// staged beside the target (or inside the run's output staging folder) and moved into place at
// commit(), like OutputFolder.
#include "core/module.hpp"
#include "detail.hpp"
#include "opencv_extras/opencv_extras_api.hpp"
#include "segcat/core.hpp"
#include "segcat/output.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>

namespace segcat {
namespace fs = std::filesystem;

// OpenCV's FFmpeg video writer, in the OpenCV extras module.
struct VideoOutput::Writer {
  void* handle = nullptr;
  Writer() = default;
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;
  ~Writer() { release(); }
  bool isOpened() const { return handle != nullptr; }
  bool open(const std::string& file, int fourcc, double fps, cv::Size size) {
    release();
    handle = detail::opencvExtras().videoOpen(file, fourcc, fps, size);
    return handle != nullptr;
  }
  void write(const cv::Mat& bgr) { detail::opencvExtras().videoWrite(handle, bgr); }
  void release() {
    if (handle) detail::opencvExtras().videoClose(handle);
    handle = nullptr;
  }
};

namespace {

// The fourccs to try for a container, best first; empty when the extension is not supported.
std::vector<std::string> fourccsFor(const std::string& extension) {
  if (extension == ".mp4" || extension == ".mkv") return {"avc1", "mp4v"};
  if (extension == ".avi") return {"MJPG"};
  return {};
}

std::string reasonOf(const std::error_code& ec) {
  return ec ? ec.message() : std::string("unknown error");
}

}  // namespace

double fpsFromTimestamps(const std::vector<double>& timestamps) {
  std::vector<double> intervals;
  for (std::size_t i = 1; i < timestamps.size(); ++i) {
    const double dt = timestamps[i] - timestamps[i - 1];
    if (std::isfinite(dt) && dt > 0.0) intervals.push_back(dt);
  }
  if (intervals.empty()) return 0.0;
  const auto mid = intervals.begin() + static_cast<std::ptrdiff_t>(intervals.size() / 2);
  std::nth_element(intervals.begin(), mid, intervals.end());
  double median = *mid;
  if (intervals.size() % 2 == 0) {
    median = 0.5 * (median + *std::max_element(intervals.begin(), mid));
  }
  // To 0.001 fps: timestamps written with microseconds (33.333 ms) give 30, not 30.0003.
  return std::round(1000.0 / median) / 1000.0;
}

VideoOutput::VideoOutput(fs::path path, double fps, bool overwrite,
                         const std::vector<std::string>& inputs, const OutputFolder* folder)
    : path_(std::move(path)), requested_fps_(fps), writer_(std::make_unique<Writer>()) {
  const std::string name = path_.string();
  if (path_.empty() || !path_.has_filename()) throw Error(name, "no video file name given");
  const std::string extension = io::lower(path_.extension().string());
  if (fourccsFor(extension).empty()) {
    throw Error(name, "unsupported video extension '" + path_.extension().string() +
                          "' (use .mp4, .mkv or .avi)");
  }
  if (!(fps >= 0.0) || !std::isfinite(fps)) {
    throw Error(name, "frame rate must be positive, got " + std::to_string(fps));
  }
  refuseOutputOverlappingInputs(path_, inputs);
  std::error_code ec;
  if (fs::is_directory(path_, ec)) throw Error(name, "video path is a folder");
  if (fs::exists(path_, ec) && !overwrite) {
    throw Error(name, "video file exists; refusing to replace it (use --overwrite)");
  }
  const fs::path resolved = io::resolvedOutputPath(path_);
  if (folder != nullptr) {
    const fs::path out = io::resolvedOutputPath(folder->dir());
    if (io::pathIsWithin(resolved, out)) {
      if (resolved == out) throw Error(name, "video path is the output folder");
      in_folder_ = true;
      staging_ = folder->staging() / resolved.lexically_relative(out);
      fs::create_directories(staging_.parent_path(), ec);
      if (ec) throw Error(name, "cannot create its folder: " + reasonOf(ec));
    }
  }
  if (!in_folder_) {
    const fs::path parent = resolved.parent_path();
    if (!fs::is_directory(parent, ec)) {
      throw Error(name, fs::exists(parent, ec) ? parent.string() + " is not a folder"
                                               : "folder " + parent.string() + " does not exist");
    }
    // Built with append: GCC 12 gives a false -Wrestrict on `"." + std::string`.
    std::string staging_name(1, '.');
    staging_name.append(resolved.stem().string())
        .append(".partial-")
        .append(std::to_string(::getpid()))
        .append(path_.extension().string());
    staging_ = parent / staging_name;
    signal_slot_ = io::registerStagingPath(staging_);
  }
  // Unwritable places fail here, before the run, not after it.
  std::ofstream probe(staging_, std::ios::binary | std::ios::trunc);
  if (!probe) {
    const std::string reason = std::strerror(errno);
    io::unregisterStagingPath(signal_slot_);
    signal_slot_ = -1;
    throw Error(name, "cannot write the video here: " + reason);
  }
}

VideoOutput::~VideoOutput() {
  if (writer_) writer_->release();
  if (!committed_ && !in_folder_) {
    std::error_code ec;
    fs::remove(staging_, ec);
  }
  io::unregisterStagingPath(signal_slot_);
}

void VideoOutput::open() {
  if (requested_fps_ > 0.0) {
    fps_ = requested_fps_;
  } else {
    fps_ = fpsFromTimestamps(timestamps_);
    if (!(fps_ > 0.0) || !std::isfinite(fps_)) fps_ = kDefaultFps;
  }
  for (const std::string& code : fourccsFor(io::lower(path_.extension().string()))) {
    int fourcc = 0;  // as cv::VideoWriter::fourcc: the four characters, the first lowest
    for (int i = 3; i >= 0; --i) fourcc = (fourcc << 8) | static_cast<unsigned char>(code[i]);
    if (writer_->open(staging_.string(), fourcc, fps_, size_)) {
      fourcc_ = code;
      return;
    }
  }
  throw Error(path_.string(), "OpenCV cannot open a video writer for it (FFmpeg backend missing?)");
}

void VideoOutput::add(const cv::Mat& bgr, double timestamp) {
  if (finished_) throw Error(path_.string(), "video already finished");
  if (bgr.empty() || bgr.type() != CV_8UC3) {
    throw Error(path_.string(), "video frames must be 8-bit BGR images");
  }
  if (frames_ == 0) {
    size_ = bgr.size();
  } else if (bgr.size() != size_) {
    throw Error(path_.string(), "frame " + std::to_string(frames_) + " is " +
                                    std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
                                    ", the video is " + std::to_string(size_.width) + "x" +
                                    std::to_string(size_.height));
  }
  ++frames_;
  if (!writer_->isOpened()) {
    buffered_.push_back(bgr.clone());
    timestamps_.push_back(timestamp);
    if (static_cast<int>(buffered_.size()) < kProbeFrames && requested_fps_ <= 0.0) return;
    open();
    for (const cv::Mat& f : buffered_) writer_->write(f);
    buffered_.clear();
    return;
  }
  writer_->write(bgr);
}

void VideoOutput::finish() {
  if (finished_) return;
  if (frames_ == 0) throw Error(path_.string(), "no frames to write to the video");
  if (!writer_->isOpened()) {
    open();
    for (const cv::Mat& f : buffered_) writer_->write(f);
    buffered_.clear();
  }
  writer_->release();
  std::error_code ec;
  if (fs::file_size(staging_, ec) == 0 || ec) {
    throw Error(path_.string(), "the video writer wrote nothing (disk full?)");
  }
  finished_ = true;
}

void VideoOutput::commit() {
  finish();
  if (committed_) return;
  if (!in_folder_) {
    std::error_code ec;
    fs::rename(staging_, path_, ec);
    if (ec) throw Error(path_.string(), "cannot move the video into place: " + reasonOf(ec));
  }
  committed_ = true;
}

}  // namespace segcat
