// Parsing and decoding shared by every reader (private to segcat_io; the tests use it too).
// Each convention is parsed in exactly one place: text tables, numbers, TUM pose lines, 4x4 pose
// matrices, intrinsics files, depth images (all encodings), colour images, timestamps in names.
#pragma once

#include "segcat/io.hpp"

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace segcat::io {

namespace fs = std::filesystem;

// ---- output staging (output.cpp) --------------------------------------------------------------

// Registers a staging file or folder for removal on SIGINT/SIGTERM/SIGHUP; the slot, or -1 when
// every slot is taken (then only the owner's destructor cleans up).
int registerStagingPath(const fs::path& path);
void unregisterStagingPath(int slot);
// `path` absolute with symbolic links and `..` resolved as far as it exists.
fs::path resolvedOutputPath(const fs::path& path);
// True when the resolved `inner` is the resolved `outer` or lies below it.
bool pathIsWithin(const fs::path& inner, const fs::path& outer);

// ---- warnings ---------------------------------------------------------------------------------

// Warnings of one source: printed once with warn() when raised, kept for FrameSource::warnings().
class Warnings {
 public:
  void add(const std::string& message);
  const std::vector<std::string>& all() const { return messages_; }

 private:
  std::vector<std::string> messages_;
};

// ---- text -------------------------------------------------------------------------------------

// One non-empty, non-comment line of a whitespace (or comma) separated text file.
struct TableRow {
  int line = 0;  // 1-based line number in the file
  std::vector<std::string> fields;
};

// Reads a text table: '#' starts a comment, blank lines are skipped, fields are separated by
// whitespace or commas. Throws Error(file, ...) when the file cannot be read, is not a regular file
// or is larger than max_bytes.
std::vector<TableRow> readTable(const fs::path& file, std::size_t max_bytes = kMaxTableBytes);

// Parses one number strictly (the whole token); throws Error(file, "line N: 'x' is not a number").
double parseNumber(const std::string& token, const fs::path& file, int line);

// Every number in a file (whitespace/comma separated, '#' comments), strictly parsed.
std::vector<double> readNumbers(const fs::path& file, std::size_t max_bytes = kMaxTableBytes);

// Lower-case copy.
std::string lower(std::string text);

// "frame2" < "frame10": digit runs compare by value.
bool naturalLess(const std::string& a, const std::string& b);

// Seconds since the epoch encoded in a file stem: PCL grabber names (YYYYMMDDTHHMMSS.ffffff,
// UTC) or a plain decimal number of seconds (TUM-style 1305031102.175304). nullopt otherwise.
std::optional<double> timestampFromName(const std::string& stem);

// ---- poses ------------------------------------------------------------------------------------

struct StampedPose {
  double timestamp = 0.0;               // seconds
  Eigen::Isometry3d world_from_camera;  // metres
};

// One TUM trajectory line `timestamp tx ty tz qx qy qz qw` (the quaternion is normalised).
StampedPose parseTumPose(const TableRow& row, const fs::path& file);

// A whole TUM trajectory file (groundtruth.txt, --poses), in file order.
std::vector<StampedPose> readTumTrajectory(const fs::path& file);

// A 4x4 row-major world-from-camera matrix file (7-Scenes frame-N.pose.txt); nullopt when the
// matrix is not finite (7-Scenes marks lost tracking with inf/nan).
std::optional<Eigen::Isometry3d> readPoseMatrix(const fs::path& file);

// How poses of a time-sorted trajectory are looked up at a frame time.
struct PoseLookupParams {
  double max_interpolation_gap = 0.5;  // s: interpolate only between samples at most this far apart
  double max_nearest_distance = 0.02;  // s: else use the nearest sample if this close (TUM assoc.)
};

// Pose at time t: linear position + slerp between the bracketing samples, or the nearest sample
// within params.max_nearest_distance; nullopt otherwise. `trajectory` must be sorted by time.
std::optional<Eigen::Isometry3d> poseAt(const std::vector<StampedPose>& trajectory, double t,
                                        const PoseLookupParams& params = {});

// ---- intrinsics -------------------------------------------------------------------------------

// Intrinsics as given by a source, possibly without a resolution (width = height = 0).
struct IntrinsicsSpec {
  double fx = 525.0, fy = 525.0, cx = 319.5, cy = 239.5;
  int width = 0, height = 0;  // resolution they are given at; 0 = the image's
  std::string origin;         // where they came from, for `segcat info`

  // The intrinsics for an image of width x height (scaled when given at another resolution).
  Intrinsics forImage(int image_width, int image_height) const;
};

// Focal lengths and |principal point| above this many pixels are refused (no real camera has them).
inline constexpr double kMaxIntrinsicsValue = 1e6;

// `k` with `origin` set, or Error(origin, reason) when a focal length is not positive and finite or
// a value is beyond kMaxIntrinsicsValue. Every source of intrinsics goes through it.
IntrinsicsSpec checkedIntrinsics(IntrinsicsSpec k, const std::string& origin);

// The PrimeSense/Kinect v1 default (525, 525, 319.5, 239.5 at 640x480).
IntrinsicsSpec primeSenseDefault();

// Reads an intrinsics file: `fx fy cx cy`, `fx fy cx cy width height` (segcat synth's
// intrinsics.txt), a 3x3 camera matrix (7-Scenes camera-intrinsics.txt), or an Open3D
// PinholeCameraIntrinsic .json. Throws Error(file, reason) on anything else.
IntrinsicsSpec readIntrinsicsFile(const fs::path& file);

// Intrinsics chosen from, in order: --intrinsics, --intrinsics-file, an intrinsics file in
// `folder` (intrinsics.txt, camera-intrinsics.txt, intrinsics.json), `reader_default`;
// nullopt when none applies (the caller decides: estimate, or warn and use primeSenseDefault()).
std::optional<IntrinsicsSpec> chooseIntrinsics(const SourceOptions& options, const fs::path& folder,
                                               const std::optional<IntrinsicsSpec>& reader_default);

// chooseIntrinsics(), falling back to primeSenseDefault() with a warning.
IntrinsicsSpec chooseIntrinsicsOrDefault(const SourceOptions& options, const fs::path& folder,
                                         const std::optional<IntrinsicsSpec>& reader_default,
                                         Warnings& warnings);

// ---- images -----------------------------------------------------------------------------------

// Images declaring more pixels than this are refused before decoding (docs/reliability.md).
inline constexpr double kMaxImagePixels = 64e6;

// How a depth image's raw values become metres.
struct DepthDecoding {
  enum class Encoding { kScaled, kNyuRaw, kSun };
  Encoding encoding = Encoding::kScaled;
  double units_per_metre = 1000.0;  // kScaled and kSun: raw (after decoding) units per metre
};

// The decoding requested by the options (--depth-encoding, --depth-scale) with the reader's
// default scale when --depth-scale is not given.
DepthDecoding depthDecoding(const SourceOptions& options, double default_units_per_metre);

// Decodes image files, reusing its buffers between frames. Truncated/undecodable files, 8-bit
// depth and wrong channel counts throw Error(file, reason).
class ImageDecoder {
 public:
  // Any image (cv::IMREAD_* flags), with the checks every reader applies.
  void read(const fs::path& file, int flags, cv::Mat& image);
  // Colour image as CV_8UC3 BGR (grey and 16-bit colour images are converted).
  void readColor(const fs::path& file, cv::Mat& color);
  // Depth image (16-bit PNG/TIFF/PGM; 32-bit float images are taken as metres) as CV_32F metres,
  // 0 = no reading.
  void readDepth(const fs::path& file, const DepthDecoding& decoding, cv::Mat& depth);
  // The same conversion of a decoded single-channel image (CV_16U raw units, CV_32F metres with
  // NaN/inf/<= 0 = no reading); errors name `where`.
  void convertDepth(const cv::Mat& raw, const DepthDecoding& decoding, cv::Mat& depth,
                    const std::string& where);

 private:
  std::vector<unsigned char> bytes_;
  cv::Mat raw_;
  std::vector<float> table_;  // raw 16-bit value -> metres for table_decoding_
  DepthDecoding table_decoding_;
};

// ---- pairing by time ---------------------------------------------------------------------------

// Colour and depth stamps closer than this are paired (s; TUM's associate.py default).
inline constexpr double kMaxAssociationDifference = 0.02;

// Nearest-timestamp association as TUM's associate.py: every (colour, depth) pair closer than
// kMaxAssociationDifference, taken greedily by increasing |dt|, each stamp used once. Returns
// (colour index, depth index) pairs sorted by colour time (stable for equal times).
std::vector<std::pair<std::size_t, std::size_t>> associateByTime(const std::vector<double>& color,
                                                                 const std::vector<double>& depth);

// ---- sources ----------------------------------------------------------------------------------

// One frame of an image-pair stream (TUM, 7-Scenes, pattern).
struct PairEntry {
  fs::path color;
  fs::path depth;
  double timestamp = 0.0;
  std::optional<Eigen::Isometry3d> world_from_camera;
  std::string name;  // RgbdFrame::name; the colour file's stem when empty
};

// Drops entries whose colour or depth file does not exist, reporting them in one warning
// (count and the first missing name).
void dropMissingFiles(std::vector<PairEntry>& entries, const std::string& source_name,
                      Warnings& warnings);

// A stream of colour/depth image pairs; the shared back end of the TUM, 7-Scenes and pattern
// readers. Throws Error on an empty list.
// `gravity`: the level world frame of the entries' poses (RgbdFrame::gravity), when known.
std::unique_ptr<FrameSource> makePairSource(std::string name, std::string format,
                                            std::vector<PairEntry> entries, DepthDecoding decoding,
                                            IntrinsicsSpec intrinsics, Warnings warnings,
                                            std::optional<WorldGravity> gravity = std::nullopt);

// The readers. Each throws Error(file, reason) when the input is not what it expects.
bool looksLikeTum(const fs::path& folder);
std::unique_ptr<FrameSource> openTum(const fs::path& folder, const SourceOptions& options);

bool looksLikeSevenScenes(const fs::path& folder);
std::unique_ptr<FrameSource> openSevenScenes(const fs::path& folder, const SourceOptions& options);

std::unique_ptr<FrameSource> openPattern(const fs::path& folder, const SourceOptions& options);

// PCD files directly in `path` or below it (natural order); `path` itself when it is a .pcd.
std::vector<fs::path> listPcdFiles(const fs::path& path);
std::unique_ptr<FrameSource> openPcd(const fs::path& path, const SourceOptions& options);

// A ROS 1 bag (rosbag.cpp; an Error when segcat is built without rosbag_storage).
std::unique_ptr<FrameSource> openRosbag(const fs::path& file, const SourceOptions& options);

std::unique_ptr<FrameSource> openOpenNI2(const std::string& uri, const SourceOptions& options);

// Applies options.start/count/step to any source.
std::unique_ptr<FrameSource> makeSubsetSource(std::unique_ptr<FrameSource> inner, int start,
                                              int count, int step);

}  // namespace segcat::io
