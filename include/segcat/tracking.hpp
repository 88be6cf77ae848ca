// Temporal data association and consistency (thesis 5.1–5.2, SPEC §5): particle voting gives every
// segment a stable track ID, particle lifetimes say which segments are consistent.
#pragma once

#include "segcat/features.hpp"
#include "segcat/segmentation.hpp"

#include <nlohmann/json.hpp>

#include <Eigen/Geometry>

#include <cstdint>
#include <optional>
#include <random>
#include <vector>

namespace segcat {

struct TrackerParams {
  int cell_size = 8;        // px: one particle per cell, 1/64 of the pixels at any size (5.1.1)
  int history = 4;          // M: (SFV, ID) pairs each particle remembers (5.1)
  double alpha = 0.5;       // weight of older votes, α^(j-1) (5.1)
  double beta = 0.05;       // σ_i = β·|μ_i| (5.1)
  double tau = 1e-6;        // winning vote / number of votes below this resets lifetimes (5.2)
  double min_lifetime = 3;  // L: consistent when the mean particle lifetime is > L (5.2)
  // Winning vote / number of votes below which the segment gets a new ID, as with no vote (ours:
  // a scene cut must not inherit IDs through votes of ~1e-30; the thesis only resets lifetimes).
  double new_id_below = 0.0;
  std::uint32_t seed = 1;  // particle placement RNG seed (runs are reproducible)
  // Features that take part in the score. SPEC §5 names invariant shape, colour and centroid; on
  // real video a segment's extent changes as the view does (partly visible, its crease pixels
  // joining one face or the other), and σ = 5 % of the shape features turned its own votes away:
  // colour and the motion-compensated centroid only (docs/tracking.md, "How the features were
  // chosen"). The thesis's set: all five shape features on.
  bool use_length = false;
  bool use_width = false;
  bool use_area = false;
  bool use_flatness = false;
  bool use_elongation = false;
  bool use_color = true;     // hue (circular, weighted by saturation), saturation, value
  bool use_centroid = true;  // x, y, z, each a feature
  bool use_normal = false;   // x, y, z of the normal, each a feature
  // σ floors, so that features near zero stay usable (ours; see docs/tracking.md). Lengths in m.
  double floor_length = 0.02;      // m: segmentation jitter of a segment's extent between frames
  double floor_width = 0.02;       // m
  double floor_area = 0.005;       // m²: 0.02 m ⨯ a 0.25 m side
  double floor_flatness = 0.005;   // flatness of planes is depth noise, ~1e-3 on Kinect
  double floor_elongation = 0.05;  // λ2/λ1 of a square jitters by ±0.05
  double floor_hue = 8;            // hue units (256 per turn): ~11°
  double floor_sat = 10;           // 0..255
  double floor_val = 12;           // 0..255: auto-exposure moves V by ~5 % between frames
  double floor_centroid = 0.05;    // m: ~1.5 frames of hand-held motion at 30 Hz
  double floor_normal = 0.1;       // unit-vector components (~6°)
  // Motion compensation (SPEC §5, docs/tracking.md; ours, beyond the thesis). A particle moved into
  // the new frame votes only where the measured depth agrees with its predicted z:
  // |z_measured − z| ≤ max(depth_tolerance, depth_tolerance_quadratic · z²) (Kinect noise ~z²).
  double depth_tolerance = 0.04;            // m
  double depth_tolerance_quadratic = 0.01;  // 1/m: 0.09 m at 3 m
  // A moved particle is re-placed at a random pixel of its cell (the thesis's random placement, for
  // thin segments) when that pixel has depth and the same segment label as its landing pixel.
  bool replace_within_cell = true;
};
void to_json(nlohmann::json& j, const TrackerParams& p);
void from_json(const nlohmann::json& j, TrackerParams& p);

// `p` with the thesis's score features (5.1): the five shape features beside colour and centroid.
inline TrackerParams withThesisFeatures(TrackerParams p = {}) {
  p.use_length = p.use_width = p.use_area = p.use_flatness = p.use_elongation = true;
  return p;
}

// Score in [0, 1] of a new SFV against a remembered one: ∏ over the features that take part of
// erfc(δ_i / (σ_i·√2)), δ_i = |μ_i − κ_i|, σ_i = max(β·|μ_i|, floor_i); μ = remembered, κ = new.
double pairScore(const SegmentFeatureVector& remembered, const SegmentFeatureVector& candidate,
                 const TrackerParams& params);

// Tracking result of one segment.
struct TrackedSegment {
  int label = 0;            // label in the Segmentation (1..S)
  std::int64_t id = 0;      // stable track ID (≥ 1), new when the segment could not be associated
                            // (new IDs are handed out in increasing order)
  bool consistent = false;  // mean particle lifetime > L
  float mean_lifetime = 0.0f;  // over the segment's particles this frame; 0 with no particle
  int particles = 0;           // particles that fell in the segment this frame
};

// Tracking result of one frame: segments[l - 1] describes label l.
struct TrackedFrame {
  std::int64_t frame = 0;  // frames seen by the tracker before this one
  std::vector<TrackedSegment> segments;
};

// The thesis's weighted random particle voting (5.1.1) with consistent segment filtering (5.2).
class ParticleTracker {
 public:
  explicit ParticleTracker(TrackerParams params = {});
  const TrackerParams& params() const { return params_; }

  // Associates this frame's segments with the previous frames'. `sfvs[l - 1]` describes label l.
  // The first frame (and the first after a resolution change or reset()) gets new IDs everywhere.
  // Image-space particles (thesis 5.1.1): each is re-placed at a random pixel of its cell.
  void track(const Segmentation& segmentation, const std::vector<SegmentFeatureVector>& sfvs,
             TrackedFrame& out);
  // Motion-compensated particles: each remembers the 3-D point it sampled (from `depth`, CV_32F
  // metres, the size of the labels, and `intrinsics`); in the next frame it is moved by
  // `current_from_previous`, re-projected and votes from where it lands. A particle landing
  // off-image, without depth or on a depth that disagrees is dropped; one particle per cell is kept
  // (the longest-lived, then the one on the smaller segment, then the lowest index) and empty cells
  // get fresh particles. The remembered SFVs' centroids and normals are moved into this camera
  // frame before they are scored. Without a
  // motion (nullopt: first frame, failed odometry) the particles stay in their cells as in the
  // image-space track().
  void track(const Segmentation& segmentation, const std::vector<SegmentFeatureVector>& sfvs,
             const cv::Mat& depth, const Intrinsics& intrinsics,
             const std::optional<Eigen::Isometry3d>& current_from_previous, TrackedFrame& out);
  // Particles that moved into this frame and voted (last motion-compensated track()).
  int movedParticles() const { return moved_; }
  // Forgets every particle and frame (IDs keep counting up, so they stay unique).
  void reset();

 private:
  struct Entry {           // one remembered (SFV, ID) pair: the SFV is frames_[slot][segment]
    std::int32_t segment;  // segment index in that frame, -1 = the particle saw no segment
    std::int64_t id;
  };
  struct Memo {  // pair score cache for one old segment: valid for new segment `segment`
    std::int32_t segment;
    float score;
  };
  struct Candidate {
    std::int64_t id;
    double vote;
  };
  void resize(int width, int height);
  void check(const Segmentation& segmentation, const std::vector<SegmentFeatureVector>& sfvs);
  int labelAt(const cv::Mat& labels, int u, int v, int count) const;
  void randomPixelInCell(int cx, int cy, int& u, int& v);  // one RNG draw
  void placeInCells(const cv::Mat& labels, int count);     // step 1 of the image-space tracker
  void moveParticles(const Segmentation& segmentation, const cv::Mat& depth,
                     const Eigen::Isometry3d& current_from_previous);
  void rememberPoints(const cv::Mat& depth, const Intrinsics& intrinsics);
  void vote(const Segmentation& segmentation, const std::vector<SegmentFeatureVector>& sfvs,
            const std::vector<std::vector<SegmentFeatureVector>>& remembered,
            TrackedFrame& out);  // steps 2–5, shared by both

  TrackerParams params_;
  std::mt19937 rng_;
  std::int64_t next_id_ = 1;
  std::int64_t frame_ = 0;  // frames tracked since the last reset
  int width_ = 0, height_ = 0, cell_ = 0, cells_x_ = 0, cells_y_ = 0;
  // Particles, structure of arrays.
  std::vector<std::int32_t> segment_of_;  // this frame's segment index, -1 = none
  std::vector<std::int32_t> lifetime_;    // ≥ 1 once the particle has seen a segment
  std::vector<std::int64_t> last_id_;     // ID of the last segment it was in, 0 = none yet
  std::vector<Entry> history_;            // particle p, frame f: history_[p * M + f % M]
  // Motion compensation: where each particle sampled this frame, its 3-D point (camera frame, z = 0
  // without depth), and the next frame's particles while they are being moved.
  std::vector<std::int32_t> pixel_u_, pixel_v_;
  std::vector<Eigen::Vector3f> point_;
  bool has_points_ = false;  // point_ holds the previous frame's points, seen with intrinsics_
  Intrinsics intrinsics_;
  int moved_ = 0;
  std::vector<std::int32_t> claim_;  // per cell: the moved particle kept there, -1 = none
  std::vector<std::int32_t> land_u_, land_v_, land_size_;  // landing pixel, its segment's size
  // Motion path: each slot's SFVs with centroid and normal in the current camera frame.
  std::vector<Eigen::Isometry3f> current_from_slot_;
  std::vector<std::vector<SegmentFeatureVector>> compensated_;
  std::vector<std::int32_t> next_lifetime_;
  std::vector<std::int64_t> next_last_id_;
  std::vector<Entry> next_history_;
  // The last M frames' SFVs (slot f % M) and pair-score memo.
  std::vector<std::vector<SegmentFeatureVector>> frames_;
  std::vector<std::int64_t> frame_numbers_;  // which frame each slot holds, -1 = none
  std::vector<std::vector<Memo>> memo_;
  // Per-frame scratch.
  std::vector<std::int32_t> segment_start_, order_;  // particles grouped by segment
  std::vector<Candidate> candidates_;
  std::vector<std::int64_t> best_id_;
  std::vector<double> normalised_vote_;
  std::vector<std::int32_t> by_size_;
  std::vector<std::int64_t> taken_;  // open-addressing set of IDs taken this frame, 0 = empty
};

}  // namespace segcat
