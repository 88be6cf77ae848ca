// openSource(): format detection, and --start/--count/--step for every source alike.
#include "io/detail.hpp"

namespace segcat {

bool FrameSource::skip() {
  RgbdFrame scratch;
  return next(scratch);
}

namespace io {
namespace {

// Delivers frames start, start+step, ... (at most count) of the inner stream.
class SubsetSource final : public FrameSource {
 public:
  SubsetSource(std::unique_ptr<FrameSource> inner, int start, int count, int step)
      : inner_(std::move(inner)), start_(start), count_(count), step_(step) {}

  bool next(RgbdFrame& frame) override {
    if (count_ >= 0 && delivered_ >= count_) return false;
    const int gap = delivered_ == 0 ? start_ : step_ - 1;
    for (int i = 0; i < gap; ++i) {
      if (!inner_->skip()) return false;
    }
    if (!inner_->next(frame)) return false;
    ++delivered_;
    return true;
  }

  std::optional<std::size_t> size() const override {
    const auto n = inner_->size();
    if (!n) return std::nullopt;
    const std::size_t start = static_cast<std::size_t>(start_);
    const std::size_t remaining = *n > start ? *n - start : 0;
    std::size_t k =
        (remaining + static_cast<std::size_t>(step_) - 1) / static_cast<std::size_t>(step_);
    if (count_ >= 0) k = std::min(k, static_cast<std::size_t>(count_));
    return k;
  }

  std::string name() const override { return inner_->name(); }
  std::string format() const override { return inner_->format(); }
  std::vector<std::string> warnings() const override { return inner_->warnings(); }
  std::string intrinsicsOrigin() const override { return inner_->intrinsicsOrigin(); }

 private:
  std::unique_ptr<FrameSource> inner_;
  int start_, count_, step_;
  int delivered_ = 0;
};

constexpr const char* kOpenNI2Scheme = "openni2://";

std::unique_ptr<FrameSource> openUnsubset(const std::string& path, const SourceOptions& options) {
  const bool openni2_uri = path.rfind(kOpenNI2Scheme, 0) == 0;
  if (openni2_uri || options.format == "openni2") {
    return openOpenNI2(openni2_uri ? path.substr(std::string(kOpenNI2Scheme).size()) : path,
                       options);
  }
  if (path.empty()) throw Error("(input)", "no input path given");
  const fs::path p(path);
  const bool pattern = !options.color_pattern.empty() || !options.depth_pattern.empty();
  if (options.format == "pattern" || (options.format.empty() && pattern)) {
    return openPattern(p, options);
  }
  std::error_code ec;
  if (!fs::exists(p, ec)) throw Error(path, "no such file or folder");
  if (options.format == "tum") return openTum(p, options);
  if (options.format == "7scenes") return openSevenScenes(p, options);
  if (options.format == "pcd") return openPcd(p, options);
  if (options.format == "rosbag") return openRosbag(p, options);
  if (!options.format.empty()) {
    throw Error("--format", "unknown format '" + options.format +
                                "' (expected tum, 7scenes, pattern, pcd, rosbag or openni2)");
  }
  if (!fs::is_directory(p, ec)) {
    if (lower(p.extension().string()) == ".pcd") return openPcd(p, options);
    if (lower(p.extension().string()) == ".bag") return openRosbag(p, options);
    throw Error(path,
                "not a recognised input file (a .pcd file, a .bag ROS bag, or a folder; image "
                "pairs need --color and --depth)");
  }
  if (looksLikeTum(p)) return openTum(p, options);
  if (looksLikeSevenScenes(p)) return openSevenScenes(p, options);
  if (!listPcdFiles(p).empty()) return openPcd(p, options);
  throw Error(path,
              "unknown input layout: looked for rgb.txt + depth.txt or associations.txt "
              "(TUM), frame-NNNNNN.color.png|jpg (7-Scenes), *.pcd files (PCD); for image "
              "pairs pass --color and --depth");
}

}  // namespace

std::unique_ptr<FrameSource> makeSubsetSource(std::unique_ptr<FrameSource> inner, int start,
                                              int count, int step) {
  if (start < 0) throw Error("--start", "must be >= 0");
  if (step < 1) throw Error("--step", "must be >= 1");
  if (count < -1) throw Error("--count", "must be >= 0, or -1 for all");
  return std::make_unique<SubsetSource>(std::move(inner), start, count, step);
}

}  // namespace io

std::unique_ptr<FrameSource> openSource(const std::string& path, const SourceOptions& options) {
  return io::makeSubsetSource(io::openUnsubset(path, options), options.start, options.count,
                              options.step);
}

}  // namespace segcat
