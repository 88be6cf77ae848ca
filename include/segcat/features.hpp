// Segment Feature Vectors (thesis 4.5, SPEC §4): extraction in one pass over the pixels, and the
// 47-byte wire record with a framed stream format.
#pragma once

#include "segcat/segmentation.hpp"

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <iosfwd>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace segcat {

// SPEC §4's reconstruction of the thesis's Table 4.1; 47 bytes on the wire (see serialize()).
struct SegmentFeatureVector {
  float length = 0;      // sqrt(12 λ1), m: extent along the first principal axis
  float width = 0;       // sqrt(12 λ2), m
  float area = 0;        // metric surface area, m²
  float flatness = 0;    // λ3 / (λ1 + λ2 + λ3)
  float elongation = 0;  // λ2 / λ1
  std::uint8_t hue = 0;  // mean colour: hue 0..255 = 0..360°
  std::uint8_t sat = 0;  // 0..255
  std::uint8_t val = 0;  // 0..255
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();    // third eigenvector, towards the camera
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();  // XYZ mean, camera frame, m
  // m: the centroid's height above the floor; NaN when the frame's gravity is unknown (no pose,
  // or a world frame nobody declared level: FeatureParams::world_up). Not part of the thesis's
  // SFV nor of its wire record below.
  float height = std::numeric_limits<float>::quiet_NaN();
  // Degrees: the angle between the surface and the horizontal, acos |normal · up| (0 = a floor,
  // seat or table top, 90 = a wall or door); NaN where the height is. Not in the wire record.
  float tilt = std::numeric_limits<float>::quiet_NaN();
};

struct FeatureParams {
  // Smallest |cos| of the angle between the segment's normal and the viewing ray used in the area
  // (SPEC §4 "clamped"): a surface seen at > ~78° would otherwise get an unbounded area from a
  // handful of noisy pixels. 0.2 caps the correction at 5x; our choice.
  double min_abs_cos = 0.2;
  // Up (against gravity) in the world frame of the source's poses, for sources that do not
  // declare it (RgbdFrame::gravity): e.g. [0, 0, 1] for ROS (REP-103) maps and motion-capture
  // trajectories such as TUM RGB-D's. [0, 0, 0] = only what the source declares.
  std::array<double, 3> world_up = {0.0, 0.0, 0.0};
  double floor_height = 0.0;  // m: the floor's coordinate along world_up (with world_up set)
};
void to_json(nlohmann::json& j, const FeatureParams& p);
void from_json(const nlohmann::json& j, FeatureParams& p);

// Computes one SFV per segment of a Segmentation (SFV l-1 describes label l).
//
// One pass over the pixels accumulates, per segment: the count, the sums of x, y, z and of their
// products relative to the segment's first pixel in raster order (a point of the segment, so the
// offsets are bounded by the segment's own extent and the covariance does not suffer from
// cancellation 5 m away), and the integer sums of R, G, B and max(R, G, B) for the colour. Each
// run of a label along a row is summed in float, four pixels at a time, then added to the
// segment's double sums (float error ~1e-7 of one row's sums, not of the segment's). The
// covariance's eigen-decomposition is Eigen's closed-form 3x3 solver (computeDirect).
//
// The moments are area-weighted: each pixel counts with the surface area it covers, which on a
// plane is ∝ z³ (below), so the centroid and the PCA describe the surface and not the pixel grid.
// Unweighted, a plane tilted by 40° at 3 m has its centroid pulled 5 cm towards its near edge
// (measured in the tests) and its length changes with the viewing angle: the invariants would not
// be invariant.
//
// Area: a pixel of a surface with unit normal n at depth z covers z²/(fx·fy) / |n·d| m², where
// d = (x/z, y/z, 1) is its viewing ray scaled to z = 1 (SPEC §4's z²/(fx·fy)/|cos| with the exact
// obliquity factor). On a plane n·P = ρ for every point P, so n·d = ρ/z and the sum is
// Σ z³ / (fx·fy·|ρ|) — exact for planar segments, and for curved ones the area projected through
// the segment's PCA plane ρ = n·centroid. |ρ| is clamped below by min_abs_cos · |centroid|.
//
// Colour: the mean in the HSV hexcone (Smith 1978) with Cartesian coordinates (chroma plane, V).
// The hexcone's chroma plane is a linear projection of RGB, so the mean chroma is the chroma of the
// mean RGB; V is the mean of max(R, G, B). hue = hexagonal hue of the mean chroma as OpenCV's
// COLOR_BGR2HSV_FULL encodes it (256 steps per turn), sat = mean chroma / mean V, val = mean V.
//
// Segments with < 3 pixels that have depth get a zero SFV except for the centroid and colour.
class FeatureExtractor {
 public:
  explicit FeatureExtractor(FeatureParams params = {});
  const FeatureParams& params() const { return params_; }

  // Fills `out` (resized to segmentation.count(), capacity reused). Throws Error when the label
  // image does not match the frame or holds a label outside 0..count().
  void extract(const RgbdFrame& frame, const Segmentation& segmentation,
               std::vector<SegmentFeatureVector>& out);

 private:
  struct Accumulator {
    double n, w, x, y, z, xx, xy, xz, yy, yz, zz;  // w: Σ z³; x..zz: weighted by z³
    double ref_x, ref_y, ref_z;                    // float values (the run sums are float)
    std::uint64_t r, g, b, v;
    bool has_ref;
  };
  void addRun(Accumulator& a, float ry, const float* depth_row, const std::uint8_t* color_row,
              int begin, int end) const;
  FeatureParams params_;
  std::optional<WorldGravity> declared_gravity_;  // from params_.world_up, when set
  std::vector<Accumulator> acc_;                  // per segment, contiguous
  std::vector<float> ray_x_;                      // (u - cx) / fx per column
};

// --- wire format -------------------------------------------------------------------------------

// Size of one SFV record: 5 float32 (length, width, area, flatness, elongation), 3 uint8 (hue, sat,
// val), 3 float32 normal, 3 float32 centroid; little-endian, packed.
inline constexpr std::size_t kSfvRecordSize = 47;
using SfvRecord = std::array<std::uint8_t, kSfvRecordSize>;

SfvRecord serialize(const SegmentFeatureVector& sfv);
SegmentFeatureVector deserialize(const SfvRecord& record);

// One frame of a SFV stream.
//
// Stream layout, per frame (all little-endian):
//   magic "SFVS" (4 bytes) | version uint8 (= kSfvStreamVersion) | frame index uint32 |
//   timestamp float64 | count uint32 | count × 47-byte records | CRC-32 (zlib) of everything
//   from the magic to the last record (uint32).
// A stream is the concatenation of frames. ~50 segments at 30 Hz give ~72 kB/s (thesis 7.1).
struct SfvFrame {
  std::uint32_t frame_index = 0;
  double timestamp = 0.0;  // s
  std::vector<SegmentFeatureVector> sfvs;
};
inline constexpr std::uint8_t kSfvStreamVersion = 1;
inline constexpr std::uint32_t kSfvStreamMaxCount = 1u << 20;  // guards against corrupt counts

void writeSfvFrame(std::ostream& out, std::uint32_t frame_index, double timestamp,
                   std::span<const SegmentFeatureVector> sfvs);
// Reads the next frame into `frame` (reusing its buffer). Returns false at a clean end of stream;
// throws Error(stream_name, reason) on a bad magic, unknown version, corrupt record, checksum
// mismatch or truncation.
bool readSfvFrame(std::istream& in, SfvFrame& frame, const std::string& stream_name);

}  // namespace segcat
