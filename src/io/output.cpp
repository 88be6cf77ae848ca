#include "segcat/output.hpp"

#include "segcat/frame_images.hpp"

#include "core/module.hpp"
#include "detail.hpp"
#include "io/png_writer.hpp"
#include "opencv_extras/opencv_extras_api.hpp"
#include "reservoir.hpp"
#include "segcat/core.hpp"
#include "segcat/json_text.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fcntl.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <limits>
#include <mutex>

namespace segcat {
namespace fs = std::filesystem;

namespace {

bool isNonEmptyDir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec) && !fs::is_empty(p, ec);
}

// `dir` without a trailing separator ("out/" -> "out").
fs::path withoutTrailingSlash(fs::path dir) {
  while (dir.has_filename() == false && dir.has_parent_path() && dir != dir.root_path()) {
    dir = dir.parent_path();
  }
  return dir;
}

// Built with append: GCC 12 gives a false -Wrestrict on `"." + std::string`.
std::string stagingPrefix(const fs::path& clean, const std::string& suffix) {
  std::string name(1, '.');
  name.append(clean.filename().string()).append(suffix).append("-");
  return name;
}

fs::path siblingWithSuffix(const fs::path& dir, const std::string& suffix) {
  const fs::path clean = withoutTrailingSlash(dir);
  return clean.parent_path() / (stagingPrefix(clean, suffix) + std::to_string(::getpid()));
}

// ---- signals: remove the staging folders of this process on SIGINT/SIGTERM/SIGHUP --------------

// Everything the handler touches is a fixed array and sig_atomic_t flags; it calls only
// async-signal-safe system calls (openat, getdents64, unlinkat, close, sigaction, raise).
constexpr int kStagingSlots = 8;
constexpr std::size_t kStagingPathMax = 4096;
struct StagingSlot {
  char path[kStagingPathMax];
  volatile std::sig_atomic_t used;
};
StagingSlot g_staging[kStagingSlots];
volatile std::sig_atomic_t g_committing = 0;  // a commit() is renaming: the signal waits for it
volatile std::sig_atomic_t g_pending_signal = 0;
std::mutex g_staging_mutex;  // registration (never taken by the handler)

// The fixed part of Linux's struct linux_dirent64; the NUL-terminated name follows it.
struct LinuxDirent64Head {
  std::uint64_t d_ino;
  std::int64_t d_off;
  unsigned short d_reclen;
  unsigned char d_type;
};
constexpr std::size_t kDirentNameOffset = 19;  // offsetof(linux_dirent64, d_name)

bool isDotOrDotDot(const char* name) {
  return name[0] == '.' && (name[1] == '\0' || (name[1] == '.' && name[2] == '\0'));
}

// Removes `name` in the folder `parent_fd` and, for a folder, everything below it (depth-limited:
// staging folders are two levels deep).
void removeTreeSignalSafe(int parent_fd, const char* name, int depth) {
  if (::unlinkat(parent_fd, name, 0) == 0 || errno == ENOENT) return;
  if (depth > 8) return;
  const int fd = ::openat(parent_fd, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) return;
  alignas(8) char buffer[4096];
  // Entries removed while the folder is being listed may make a pass miss some: list it again.
  for (int pass = 0; pass < 4; ++pass) {
    ::lseek(fd, 0, SEEK_SET);
    for (;;) {
      const long n = ::syscall(SYS_getdents64, fd, buffer, sizeof buffer);
      if (n <= 0) break;
      for (long offset = 0; offset < n;) {
        LinuxDirent64Head head;
        std::memcpy(&head, buffer + offset, sizeof head);
        const char* entry = buffer + offset + kDirentNameOffset;
        offset += head.d_reclen;
        if (!isDotOrDotDot(entry)) removeTreeSignalSafe(fd, entry, depth + 1);
      }
    }
    if (::unlinkat(parent_fd, name, AT_REMOVEDIR) == 0 || errno != ENOTEMPTY) break;
  }
  ::close(fd);
}

void removeStagingAndDie(int signal_number) {
  for (StagingSlot& slot : g_staging) {
    if (slot.used != 0) removeTreeSignalSafe(AT_FDCWD, slot.path, 0);
  }
  struct sigaction action {};
  action.sa_handler = SIG_DFL;
  ::sigaction(signal_number, &action, nullptr);
  ::raise(signal_number);  // the usual status (130 for SIGINT) once the handler returns
}

extern "C" void onTerminatingSignal(int signal_number) {
  if (g_committing != 0) {
    g_pending_signal = signal_number;
    return;
  }
  const int saved_errno = errno;
  removeStagingAndDie(signal_number);
  errno = saved_errno;
}

// Installs the handler for the signals that are not ignored (nohup keeps SIGHUP ignored).
void installSignalHandlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    for (const int sig : {SIGINT, SIGTERM, SIGHUP}) {
      struct sigaction old {};
      if (::sigaction(sig, nullptr, &old) != 0 || old.sa_handler != SIG_DFL) continue;
      struct sigaction action {};
      action.sa_handler = onTerminatingSignal;
      sigemptyset(&action.sa_mask);
      for (const int other : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&action.sa_mask, other);
      ::sigaction(sig, &action, nullptr);
    }
  });
}

// The slot holding `path`, or -1 when every slot is taken (then only the destructor cleans up).
int registerStaging(const fs::path& path) {
  installSignalHandlers();
  const std::string text = fs::absolute(path).string();
  if (text.size() >= kStagingPathMax) return -1;
  const std::lock_guard<std::mutex> lock(g_staging_mutex);
  for (int i = 0; i < kStagingSlots; ++i) {
    if (g_staging[i].used != 0) continue;
    std::memcpy(g_staging[i].path, text.c_str(), text.size() + 1);
    std::atomic_signal_fence(std::memory_order_seq_cst);  // the path is whole before it is used
    g_staging[i].used = 1;
    return i;
  }
  return -1;
}

void unregisterStaging(int slot) {
  if (slot < 0) return;
  const std::lock_guard<std::mutex> lock(g_staging_mutex);
  g_staging[slot].used = 0;
}

// ---- staging folders of processes that no longer run ------------------------------------------

bool processIsAlive(long pid) {
  return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM;
}

// The process id at the end of `name` after `prefix`, or -1.
long pidAfterPrefix(const std::string& name, const std::string& prefix) {
  if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) return -1;
  long pid = 0;
  for (std::size_t i = prefix.size(); i < name.size(); ++i) {
    if (name[i] < '0' || name[i] > '9' || pid > 100000000) return -1;
    pid = pid * 10 + (name[i] - '0');
  }
  return pid > 0 ? pid : -1;
}

// Removes `.NAME.partial-PID` folders of dead processes beside `dir`. A `.NAME.old-PID` of a dead
// process is an older output its commit() had moved aside: removed when `dir` exists (the commit
// finished), else moved back to `dir`.
void removeStaleStaging(const fs::path& dir) {
  const fs::path clean = withoutTrailingSlash(dir);
  const fs::path parent = clean.has_parent_path() ? clean.parent_path() : fs::path(".");
  const std::string partial = stagingPrefix(clean, ".partial");
  const std::string old = stagingPrefix(clean, ".old");
  std::error_code ec;
  std::vector<fs::path> stale_partial, stale_old;
  for (auto it = fs::directory_iterator(parent, ec); !ec && it != fs::directory_iterator();
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const long pid_partial = pidAfterPrefix(name, partial);
    const long pid_old = pidAfterPrefix(name, old);
    const long pid = pid_partial > 0 ? pid_partial : pid_old;
    if (pid <= 0 || pid == ::getpid() || processIsAlive(pid)) continue;
    (pid_partial > 0 ? stale_partial : stale_old).push_back(it->path());
  }
  for (const fs::path& p : stale_partial) fs::remove_all(p, ec);
  for (const fs::path& p : stale_old) {
    if (fs::exists(clean, ec)) {
      fs::remove_all(p, ec);
    } else {
      fs::rename(p, clean, ec);
    }
  }
}

// `p` made absolute with symbolic links and `..` resolved as far as it exists.
fs::path resolvedPath(const fs::path& p) {
  std::error_code ec;
  fs::path absolute = fs::absolute(p, ec);
  if (ec) absolute = p;
  fs::path resolved = fs::weakly_canonical(absolute, ec);
  if (ec) resolved = absolute.lexically_normal();
  return withoutTrailingSlash(resolved);
}

// True when `inner` is `outer` or below it (both resolved).
bool isWithin(const fs::path& inner, const fs::path& outer) {
  auto o = outer.begin();
  auto i = inner.begin();
  for (; o != outer.end(); ++o, ++i) {
    if (o->empty()) continue;  // a trailing separator
    if (i == inner.end() || *i != *o) return false;
  }
  return true;
}

}  // namespace

namespace io {
int registerStagingPath(const fs::path& path) {
  return registerStaging(path);
}
void unregisterStagingPath(int slot) {
  unregisterStaging(slot);
}
fs::path resolvedOutputPath(const fs::path& path) {
  return resolvedPath(path);
}
bool pathIsWithin(const fs::path& inner, const fs::path& outer) {
  return isWithin(inner, outer);
}
}  // namespace io

void refuseOutputOverlappingInputs(const fs::path& output, const std::vector<std::string>& inputs) {
  const fs::path out = resolvedPath(output);
  for (const std::string& input : inputs) {
    if (input.empty() || input.find("://") != std::string::npos) continue;
    const fs::path in = resolvedPath(input);
    if (isWithin(in, out)) {
      const std::string relation = in == out ? "is" : "contains";
      throw Error(output.string(), "output " + relation + " the input " + input +
                                       "; refusing to replace what the run reads");
    }
    if (isWithin(out, in)) {
      throw Error(output.string(),
                  "output lies inside the input " + input + "; write it somewhere else");
    }
  }
}

std::string frameFileName(int frame) {
  char name[32];
  std::snprintf(name, sizeof name, "%06d.png", frame);
  return name;
}

OutputFolder::OutputFolder(fs::path dir, bool overwrite, const std::vector<std::string>& inputs)
    : dir_(std::move(dir)) {
  if (dir_.empty()) throw Error("", "no output folder given (-o DIR)");
  refuseOutputOverlappingInputs(dir_, inputs);
  removeStaleStaging(dir_);  // first: it may move an interrupted commit's old output back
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
  signal_slot_ = registerStaging(staging_);
  if (!fs::create_directories(staging_, ec) || ec) {
    unregisterStaging(signal_slot_);
    throw Error(staging_.string(), "cannot create output folder: " + ec.message());
  }
}

OutputFolder::~OutputFolder() {
  if (!committed_) {
    frames_.close();
    std::error_code ec;
    fs::remove_all(staging_, ec);
  }
  unregisterStaging(signal_slot_);
}

namespace {

// `image` (a pngEncodable type) as a PNG file, with segcat's encoder.
void writePng(const fs::path& file, const cv::Mat& image) {
  thread_local std::vector<std::uint8_t> png;
  io::encodePng(image, png);
  std::FILE* out = std::fopen(file.c_str(), "wb");
  if (out == nullptr)
    throw Error(file.string(), std::string("cannot write image: ") + std::strerror(errno));
  const bool written = std::fwrite(png.data(), 1, png.size(), out) == png.size();
  if (std::fclose(out) != 0 || !written) {
    throw Error(file.string(), "cannot write image (disk full?)");
  }
}

void writeFramePng(const fs::path& staging, const std::string& sub, int frame,
                   const cv::Mat& image) {
  const fs::path folder = staging / sub;
  std::error_code ec;
  fs::create_directories(folder, ec);  // concurrent calls: the folder exists for every caller
  const fs::path file = folder / frameFileName(frame);
  if (io::pngEncodable(image)) {
    writePng(file, image);
  } else {
    writeImage(file, image);
  }
}

}  // namespace

void writeImage(const fs::path& file, const cv::Mat& image) {
  if (io::lower(file.extension().string()) == ".png" && io::pngEncodable(image)) {
    writePng(file, image);
    return;
  }
  std::string error;
  if (!detail::opencvExtras().write(file.string(), image, {}, error)) {
    throw Error(file.string(), error);
  }
}

namespace {

void writeLabelPng(const fs::path& staging, int frame, const cv::Mat& labels, cv::Mat& scratch16) {
  if (labels.type() == CV_16U) {
    writeFramePng(staging, "labels", frame, labels);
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
  labels.convertTo(scratch16, CV_16U);
  writeFramePng(staging, "labels", frame, scratch16);
}

void writeObjectPng(const fs::path& staging, int frame, const cv::Mat& mask, cv::Mat& scratch16) {
  if (mask.type() == CV_16U) {
    writeFramePng(staging, "objects", frame, mask);
    return;
  }
  if (mask.type() != CV_32S) {
    throw Error("objects/" + frameFileName(frame), "object mask must be CV_32S or CV_16U");
  }
  mask.convertTo(scratch16, CV_16U);
  writeFramePng(staging, "objects", frame, scratch16);
}

void writeOverlayPng(const fs::path& staging, int frame, const cv::Mat& bgr) {
  if (bgr.type() != CV_8UC3) {
    throw Error("overlay/" + frameFileName(frame), "overlay must be CV_8UC3");
  }
  writeFramePng(staging, "overlay", frame, bgr);
}

}  // namespace

void FrameImageWriter::writeLabels(int frame, const cv::Mat& labels, cv::Mat& scratch16) const {
  writeLabelPng(staging_, frame, labels, scratch16);
}

void FrameImageWriter::writeObjects(int frame, const cv::Mat& mask, cv::Mat& scratch16) const {
  writeObjectPng(staging_, frame, mask, scratch16);
}

void FrameImageWriter::writeOverlay(int frame, const cv::Mat& bgr) const {
  writeOverlayPng(staging_, frame, bgr);
}

void OutputFolder::writeLabels(int frame, const cv::Mat& labels) {
  writeLabelPng(staging_, frame, labels, scratch16_);
}

void OutputFolder::writeObjects(int frame, const cv::Mat& mask) {
  writeObjectPng(staging_, frame, mask, scratch16_);
}

void OutputFolder::writeOverlay(int frame, const cv::Mat& bgr) {
  writeOverlayPng(staging_, frame, bgr);
}

void OutputFolder::appendFrame(const nlohmann::json& record) {
  if (!frames_.is_open()) {
    frames_.open(staging_ / "frames.jsonl", std::ios::out | std::ios::trunc);
    if (!frames_) throw Error((staging_ / "frames.jsonl").string(), "cannot write");
  }
  frames_ << toJsonText(record) << '\n';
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
  try {
    segcat::writeImage(file, image);
  } catch (const Error& e) {
    throw Error((dir_ / relative).string(), e.reason());
  }
}

void OutputFolder::writeSummary(const nlohmann::json& summary) {
  writeText("summary.json", toJsonText(summary, 2) + "\n");
}

void OutputFolder::commit() {
  if (committed_) return;
  frames_.close();
  // A SIGINT/SIGTERM from here on waits until the renames are done (the handler would otherwise
  // remove the staging folder after the old output was moved aside).
  g_committing = 1;
  try {
    moveIntoPlace();
  } catch (...) {
    g_committing = 0;
    if (g_pending_signal != 0) removeStagingAndDie(g_pending_signal);
    throw;
  }
  committed_ = true;
  unregisterStaging(signal_slot_);
  signal_slot_ = -1;
  g_committing = 0;
  if (g_pending_signal != 0) removeStagingAndDie(g_pending_signal);
}

void OutputFolder::moveIntoPlace() {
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
}

cv::Mat readLabelImage(const fs::path& path) {
  const cv::Mat raw = readImage(path, cv::IMREAD_UNCHANGED);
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
  Stage& s = stages_[stage];
  s.max = s.count == 0 ? ms : std::max(s.max, ms);
  s.sum += ms;
  ++s.count;
  io::reservoirAdd(s.samples, s.random, s.count, kMaxSamples, ms);
}

void StageTimes::add(const nlohmann::json& timing_ms) {
  for (const auto& [stage, value] : timing_ms.items()) {
    if (value.is_number()) add(stage, value.get<double>());
  }
}

namespace {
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
  const auto it = stages_.find(stage);
  return it == stages_.end() ? std::numeric_limits<double>::quiet_NaN()
                             : medianOf(it->second.samples);
}

nlohmann::json StageTimes::summary() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [stage, s] : stages_) {
    j[stage] = {{"mean", s.sum / static_cast<double>(s.count)},
                {"median", medianOf(s.samples)},
                {"p90", io::sampleQuantile(s.samples, 0.9)},
                {"max", s.max},
                {"frames", s.count}};
  }
  return j;
}

}  // namespace segcat
