#include "segcat/output.hpp"

#include "segcat/core.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace segcat {
namespace fs = std::filesystem;

namespace {

bool isNonEmptyDir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec) && !fs::is_empty(p, ec);
}

fs::path siblingWithSuffix(const fs::path& dir, const std::string& suffix) {
  fs::path clean = dir;
  if (clean.filename().empty()) clean = clean.parent_path();  // "out/" -> "out"
  // Built with append: GCC 12 gives a false -Wrestrict on `"." + std::string`.
  std::string name(1, '.');
  name.append(clean.filename().string())
      .append(suffix)
      .append("-")
      .append(std::to_string(::getpid()));
  return clean.parent_path() / name;
}

}  // namespace

std::string frameFileName(int frame) {
  char name[32];
  std::snprintf(name, sizeof name, "%06d.png", frame);
  return name;
}

OutputFolder::OutputFolder(fs::path dir, bool overwrite) : dir_(std::move(dir)) {
  if (dir_.empty()) throw Error("", "no output folder given (-o DIR)");
  std::error_code ec;
  if (fs::exists(dir_, ec) && !fs::is_directory(dir_, ec)) {
    throw Error(dir_.string(), "output path exists and is not a folder");
  }
  if (isNonEmptyDir(dir_) && !overwrite) {
    throw Error(dir_.string(),
                "output folder is not empty; refusing to mix runs (use --overwrite to replace it)");
  }
  staging_ = siblingWithSuffix(dir_, ".partial");
  fs::remove_all(staging_, ec);
  if (!fs::create_directories(staging_, ec) || ec) {
    throw Error(staging_.string(), "cannot create output folder: " + ec.message());
  }
  png_params_ = {cv::IMWRITE_PNG_COMPRESSION, 1};  // fast; labels compress well anyway
}

OutputFolder::~OutputFolder() {
  if (!committed_) {
    frames_.close();
    std::error_code ec;
    fs::remove_all(staging_, ec);
  }
}

void OutputFolder::writePng(const std::string& sub, int frame, const cv::Mat& image) {
  const fs::path folder = staging_ / sub;
  std::error_code ec;
  fs::create_directories(folder, ec);
  const fs::path file = folder / frameFileName(frame);
  if (!cv::imwrite(file.string(), image, png_params_)) {
    throw Error(file.string(), "cannot write image");
  }
}

void OutputFolder::writeLabels(int frame, const cv::Mat& labels) {
  if (labels.type() == CV_16U) {
    writePng("labels", frame, labels);
    return;
  }
  if (labels.type() != CV_32S) {
    throw Error("labels/" + frameFileName(frame), "label image must be CV_32S or CV_16U");
  }
  double max_label = 0;
  cv::minMaxLoc(labels, nullptr, &max_label);
  if (max_label > std::numeric_limits<std::uint16_t>::max()) {
    throw Error("labels/" + frameFileName(frame),
                "label " + std::to_string(static_cast<long>(max_label)) + " does not fit 16 bits");
  }
  labels.convertTo(scratch16_, CV_16U);
  writePng("labels", frame, scratch16_);
}

void OutputFolder::writeObjects(int frame, const cv::Mat& mask) {
  if (mask.type() == CV_16U) {
    writePng("objects", frame, mask);
    return;
  }
  if (mask.type() != CV_32S) {
    throw Error("objects/" + frameFileName(frame), "object mask must be CV_32S or CV_16U");
  }
  mask.convertTo(scratch16_, CV_16U);
  writePng("objects", frame, scratch16_);
}

void OutputFolder::writeOverlay(int frame, const cv::Mat& bgr) {
  if (bgr.type() != CV_8UC3) {
    throw Error("overlay/" + frameFileName(frame), "overlay must be CV_8UC3");
  }
  writePng("overlay", frame, bgr);
}

void OutputFolder::appendFrame(const nlohmann::json& record) {
  if (!frames_.is_open()) {
    frames_.open(staging_ / "frames.jsonl", std::ios::out | std::ios::trunc);
    if (!frames_) throw Error((staging_ / "frames.jsonl").string(), "cannot write");
  }
  frames_ << record.dump() << '\n';
  if (!frames_) throw Error((dir_ / "frames.jsonl").string(), "write failed (disk full?)");
}

void OutputFolder::writeText(const std::string& relative, const std::string& contents) {
  const fs::path file = staging_ / relative;
  std::error_code ec;
  fs::create_directories(file.parent_path(), ec);
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out << contents;
  if (!out) throw Error((dir_ / relative).string(), "cannot write");
}

void OutputFolder::writeImage(const std::string& relative, const cv::Mat& image) {
  const fs::path file = staging_ / relative;
  std::error_code ec;
  fs::create_directories(file.parent_path(), ec);
  if (!cv::imwrite(file.string(), image))
    throw Error((dir_ / relative).string(), "cannot write image");
}

void OutputFolder::writeSummary(const nlohmann::json& summary) {
  writeText("summary.json", summary.dump(2) + "\n");
}

void OutputFolder::commit() {
  if (committed_) return;
  frames_.close();
  std::error_code ec;
  fs::path old;
  if (fs::exists(dir_, ec)) {
    old = siblingWithSuffix(dir_, ".old");
    fs::remove_all(old, ec);
    fs::rename(dir_, old, ec);
    if (ec) throw Error(dir_.string(), "cannot replace the old output: " + ec.message());
  } else if (!dir_.parent_path().empty()) {
    fs::create_directories(dir_.parent_path(), ec);
  }
  fs::rename(staging_, dir_, ec);
  if (ec) {
    std::error_code ignore;
    if (!old.empty()) fs::rename(old, dir_, ignore);  // put the old run back
    throw Error(dir_.string(), "cannot move the finished run into place: " + ec.message());
  }
  if (!old.empty()) fs::remove_all(old, ec);
  committed_ = true;
}

cv::Mat readLabelImage(const fs::path& path) {
  const cv::Mat raw = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (raw.empty()) throw Error(path.string(), "cannot read image (missing or not an image)");
  if (raw.type() != CV_16U) throw Error(path.string(), "label image must be 16-bit single channel");
  cv::Mat labels;
  raw.convertTo(labels, CV_32S);
  return labels;
}

cv::Vec3b idColor(std::int64_t id) {
  // splitmix64: neighbouring ids get unrelated colours.
  std::uint64_t z = static_cast<std::uint64_t>(id) + 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  // Keep every channel in 40..255 so no segment is near-black.
  return {static_cast<std::uint8_t>(40 + (z & 0xFF) % 216),
          static_cast<std::uint8_t>(40 + ((z >> 8) & 0xFF) % 216),
          static_cast<std::uint8_t>(40 + ((z >> 16) & 0xFF) % 216)};
}

void drawLabelOverlay(const cv::Mat& color, const cv::Mat& labels,
                      const std::vector<std::int64_t>* ids, double alpha, cv::Mat& out) {
  CV_Assert(color.type() == CV_8UC3 && labels.type() == CV_32S && color.size() == labels.size());
  color.copyTo(out);
  const int rows = labels.rows;
  const int cols = labels.cols;
  const double keep = 1.0 - alpha;
  for (int y = 0; y < rows; ++y) {
    const int* l = labels.ptr<int>(y);
    const int* below = y + 1 < rows ? labels.ptr<int>(y + 1) : nullptr;
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < cols; ++x) {
      const int label = l[x];
      if (label <= 0) continue;
      const bool boundary = (x + 1 < cols && l[x + 1] != label) || (below && below[x] != label);
      if (boundary) {
        o[x] = cv::Vec3b(20, 20, 20);
        continue;
      }
      const std::int64_t key =
          ids != nullptr && static_cast<std::size_t>(label) < ids->size() ? (*ids)[label] : label;
      const cv::Vec3b c = idColor(key);
      for (int ch = 0; ch < 3; ++ch) {
        o[x][ch] = static_cast<std::uint8_t>(keep * o[x][ch] + alpha * c[ch] + 0.5);
      }
    }
  }
}

void StageTimes::add(const std::string& stage, double ms) {
  samples_[stage].push_back(ms);
}

void StageTimes::add(const nlohmann::json& timing_ms) {
  for (const auto& [stage, value] : timing_ms.items()) {
    if (value.is_number()) add(stage, value.get<double>());
  }
}

namespace {
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto k =
      static_cast<std::size_t>(std::clamp(q * (v.size() - 1) + 0.5, 0.0, v.size() - 1.0));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}
double medianOf(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const std::size_t n = v.size();
  std::nth_element(v.begin(), v.begin() + n / 2, v.end());
  const double hi = v[n / 2];
  if (n % 2 == 1) return hi;
  return 0.5 * (hi + *std::max_element(v.begin(), v.begin() + n / 2));
}
}  // namespace

double StageTimes::median(const std::string& stage) const {
  const auto it = samples_.find(stage);
  return it == samples_.end() ? std::numeric_limits<double>::quiet_NaN() : medianOf(it->second);
}

nlohmann::json StageTimes::summary() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [stage, v] : samples_) {
    double sum = 0;
    for (double x : v) sum += x;
    j[stage] = {{"mean", sum / v.size()},
                {"median", medianOf(v)},
                {"p90", quantile(v, 0.9)},
                {"max", *std::max_element(v.begin(), v.end())},
                {"frames", v.size()}};
  }
  return j;
}

}  // namespace segcat
