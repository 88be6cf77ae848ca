// Objects (thesis 5.3–5.4, SPEC §6): segment and edge templates learned from video, object
// templates grouped into categories, the template store on disk, and the Matcher (Algorithm 2).
#pragma once

#include "segcat/features.hpp"
#include "segcat/segmentation.hpp"

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace segcat {

// ---------------------------------------------------------------------------------------------
// Statistics

// Welford's numerically stable running mean and variance of one scalar. The spread is the
// population standard deviation (the maximum-likelihood Gaussian fit of thesis 5.3.1), so a
// template learned from one frame has std 0 and relies on the σ floors of TemplateParams.
class RunningStats {
 public:
  void add(double x);
  // Combines two accumulators exactly (Chan et al.'s parallel update): learning runs add up.
  void merge(const RunningStats& other);
  // The accumulator that `count` samples with this mean and population std would give.
  static RunningStats fromSummary(std::int64_t count, double mean, double stddev);
  std::int64_t count() const { return count_; }
  double mean() const { return mean_; }
  double variance() const { return count_ > 0 ? m2_ / static_cast<double>(count_) : 0.0; }
  double stddev() const;

 private:
  std::int64_t count_ = 0;
  double mean_ = 0.0;
  double m2_ = 0.0;  // sum of squared deviations from the mean
};

// Circular statistics of the hue (0..256 ≙ 0..360°, wrapping): running mean of the unit vector
// (cos h, sin h). mean() is its direction, stddev() the circular standard deviation
// sqrt(-2 ln R) (R = length of the mean vector), both in hue units. For a small spread this
// equals the linear population std, so hue floors compare with the other features'.
class CircularStats {
 public:
  void add(double hue);
  void merge(const CircularStats& other);
  static CircularStats fromSummary(std::int64_t count, double mean, double stddev);
  std::int64_t count() const { return count_; }
  double mean() const;  // [0, 256)
  double stddev() const;

 private:
  std::int64_t count_ = 0;
  double mean_cos_ = 0.0;
  double mean_sin_ = 0.0;
};

// Shortest distance between two hues on the 256-step circle, in [0, 128].
double hueDistance(double a, double b);

// ---------------------------------------------------------------------------------------------
// Templates

// The invariant SFV features a segment template describes, in this order everywhere. kHeight and
// kTilt (ours, not the thesis's) are known only where the frames' gravity was
// (SegmentFeatureVector::height, tilt): a template without one, or a segment without it, leaves it
// out of SegmentMatch (gravityFeature()).
enum SegmentFeature : int {
  kLength = 0,
  kWidth,
  kArea,
  kFlatness,
  kElongation,
  kHue,
  kSat,
  kVal,
  kHeight,
  kTilt,
  kSegmentFeatureCount
};
// kHeight and kTilt: measured only where the frame's gravity is known, optional in a template.
constexpr bool gravityFeature(int feature) {
  return feature == kHeight || feature == kTilt;
}
// Names used in the template store and reports ("length", ..., "val", "height", "tilt").
const char* segmentFeatureName(int feature);
// Feature `feature` of an SFV as a number (hue, sat, val in 0..255).
double segmentFeature(const SegmentFeatureVector& sfv, int feature);

// The two features of an edge between two segments of one frame.
enum EdgeFeature : int { kDistance = 0, kNormalDot, kEdgeFeatureCount };
const char* edgeFeatureName(int feature);  // "distance", "normal_dot"
// |c_a − c_b| (m) and |n_a · n_b| of two SFVs of the same frame.
std::array<double, kEdgeFeatureCount> edgeFeatures(const SegmentFeatureVector& a,
                                                   const SegmentFeatureVector& b);

// Mean and spread of one feature as stored in the template file.
struct FeatureSummary {
  double mean = 0.0;
  double std = 0.0;
};

// Segment template (ST): mean and std of each invariant SFV feature (thesis 5.3).
class SegmentTemplate {
 public:
  void add(const SegmentFeatureVector& sfv);
  void merge(const SegmentTemplate& other);
  static SegmentTemplate fromSummary(std::int64_t samples,
                                     const std::array<FeatureSummary, kSegmentFeatureCount>& f);
  std::int64_t samples() const { return hue_.count(); }
  // Whether `feature` was measured (in some of the samples); a gravity feature's mean and stddev
  // are NaN when not.
  bool has(int feature) const;
  double mean(int feature) const;
  double stddev(int feature) const;

 private:
  std::array<RunningStats, kSegmentFeatureCount> linear_;  // every feature but kHue
  CircularStats hue_;
};

// Edge template (ET) between two STs: centroid distance and |n_a·n_b| (thesis 5.3).
class EdgeTemplate {
 public:
  void add(const SegmentFeatureVector& a, const SegmentFeatureVector& b);
  void merge(const EdgeTemplate& other);
  static EdgeTemplate fromSummary(std::int64_t samples,
                                  const std::array<FeatureSummary, kEdgeFeatureCount>& f);
  std::int64_t samples() const { return stats_[0].count(); }
  double mean(int feature) const { return stats_[feature].mean(); }
  double stddev(int feature) const { return stats_[feature].stddev(); }

 private:
  std::array<RunningStats, kEdgeFeatureCount> stats_;
};

// One learned object: N STs and the N(N−1)/2 ETs between every pair (thesis 5.3.1).
class ObjectTemplate {
 public:
  ObjectTemplate() = default;
  explicit ObjectTemplate(int segment_count);
  // One frame's observation: sfvs[i] is the segment selected for ST i (all of the same frame).
  void addSample(std::span<const SegmentFeatureVector> sfvs);
  // Adds the samples of another template with the same ST order (e.g. another learning run).
  void merge(const ObjectTemplate& other);
  int segmentCount() const { return static_cast<int>(segments.size()); }
  std::int64_t samples() const { return segments.empty() ? 0 : segments.front().samples(); }
  // Index into `edges` of the ET between STs a and b (a != b, either order).
  static int edgeIndex(int a, int b, int segment_count);
  const EdgeTemplate& edge(int a, int b) const { return edges[edgeIndex(a, b, segmentCount())]; }

  std::vector<SegmentTemplate> segments;
  std::vector<EdgeTemplate> edges;  // (0,1), (0,2), ..., (0,N−1), (1,2), ...
  std::string source;               // free text: where it was learned (input, frames)
};

// A category ("door", "chair", ...) with one or more templates (e.g. four different chairs).
struct Category {
  std::string name;
  std::vector<ObjectTemplate> templates;
};

// ---------------------------------------------------------------------------------------------
// Template store (SPEC §6): {"format":"segcat-templates","version":1,"categories":[...]}

struct TemplateStore {
  std::vector<Category> categories;

  const Category* find(std::string_view name) const;
  Category* find(std::string_view name);
  // The category called `name`, appended (empty) when the store does not have it yet.
  Category& category(const std::string& name);
  // Removes a category; false when there is none of that name.
  bool removeCategory(std::string_view name);
  std::size_t templateCount() const;
};

nlohmann::json templateStoreToJson(const TemplateStore& store);
// Validates everything (format, version, shapes, finite numbers, std ≥ 0); a problem is an Error
// naming `source` and where in the file it is.
TemplateStore templateStoreFromJson(const nlohmann::json& json, const std::string& source);
// Reads a store; a missing, unreadable, broken, wrong-format or unknown-version file is an Error
// naming the file and the reason.
TemplateStore loadTemplateStore(const std::string& path);
// As loadTemplateStore, but a file that does not exist yet gives an empty store (learning into a
// new store); any other problem is still an Error, so a broken store is never overwritten.
TemplateStore loadTemplateStoreOrEmpty(const std::string& path);
// Writes the store atomically: a temporary file in the same folder, fsync, rename over `path`,
// fsync of the folder. On any failure the old file is untouched and an Error names the reason. A
// store that would not load back (a category with an empty or repeated name) is an Error and is
// not written.
void saveTemplateStore(const TemplateStore& store, const std::string& path);

// An exclusive advisory lock (flock) on the store at `path`, held for the object's lifetime. It
// is taken on the lock file `.NAME.lock` beside the store (the store itself is replaced by a
// rename, so it cannot carry a lock); the lock file stays. Waits up to `timeout_s` for another
// holder, then throws Error(path, "locked by another process"). Readers need no lock: the store
// file is always either the old or the new whole file.
class TemplateStoreLock {
 public:
  explicit TemplateStoreLock(const std::string& path, double timeout_s = 60.0);
  ~TemplateStoreLock();
  TemplateStoreLock(const TemplateStoreLock&) = delete;
  TemplateStoreLock& operator=(const TemplateStoreLock&) = delete;

 private:
  int fd_ = -1;
};

// The read-modify-write every writer of a store uses: under TemplateStoreLock, loads the store at
// `path` (empty when it does not exist yet), applies `change` and saves the result atomically; two
// processes updating one store keep both changes. Returns the store as saved. Errors from loading,
// from `change` or from saving leave the file as it was.
TemplateStore updateTemplateStore(const std::string& path,
                                  const std::function<void(TemplateStore&)>& change);

// ---------------------------------------------------------------------------------------------
// Matching (thesis 5.4, Algorithm 2)

// Floors of the σ used when comparing against a template. A template learned from a few
// near-identical frames (std ≈ 0) would otherwise match nothing but itself; the floors say how
// far a category's members may differ from the one example seen. Effective σ of a feature:
// max(sigma_scale · learned std, absolute floor, relative floor · |mean|).
struct TemplateParams {
  // Floors: 5× our first choice (length 0.04 m, ..., |n·n| 0.08), the factor chosen on the training
  // seeds of the synthetic office tour (docs/detection.md, Tuning); the learned spreads are far
  // below them, so the floors decide.
  double sigma_scale = 1.0;              // × learned std (1 = the thesis's Gaussian as fitted)
  double length_floor = 0.2;             // m, absolute σ floor of length
  double width_floor = 0.2;              // m, of width
  double area_floor = 0.1;               // m², of area
  double size_relative_floor = 0.5;      // × |mean|, relative σ floor of length, width and area
  double flatness_floor = 0.05;          // of flatness (λ3/Σλ; planar segments ~0.001)
  double elongation_floor = 0.3;         // of elongation (λ2/λ1, 0..1)
  double hue_floor = 50.0;               // hue units (256 = 360°), ≈ 70°
  double sat_floor = 80.0;               // of saturation, 0..255
  double val_floor = 100.0;              // of value (brightness), 0..255: lighting changes
  double distance_floor = 0.2;           // m, of an edge's centroid distance
  double distance_relative_floor = 0.5;  // × mean centroid distance
  double normal_dot_floor = 0.4;         // of an edge's |n_a·n_b| (0..1)
  bool use_hue = true;  // hue takes part in SegmentMatch (false for grey categories)
  bool use_sat = true;  // saturation takes part
  bool use_val = true;  // value takes part
  // Height above the floor (ours; where known): σ ≥ height_floor and ≥ height_length_share × the
  // ST's mean length (the visible part of a partly hidden surface has its centroid up to half its
  // length away; chosen on the demo's doors, docs/detection.md). Not scaled by scaledFloors:
  // where a category's surfaces sit does not vary with their shapes and colours.
  double height_floor = 0.1;         // m
  double height_length_share = 0.5;  // × mean length
  bool use_height = true;            // height takes part (where template and segment have it)
  // Tilt from the horizontal (ours; where known): σ ≥ tilt_floor, not scaled by scaledFloors (a
  // seat is level whatever its size). 25°: held out, 8° and 15° lost file-cabinet frames that
  // 25° keeps, and all three keep upright panels off level seats (docs/detection.md, "Tilt").
  double tilt_floor = 25.0;  // degrees
  bool use_tilt = true;      // tilt takes part (where template and segment have it)
};
void to_json(nlohmann::json& j, const TemplateParams& p);
void from_json(const nlohmann::json& j, TemplateParams& p);
// TemplateParams with every absolute and relative σ floor multiplied by `factor`.
TemplateParams scaledFloors(const TemplateParams& base, double factor);

// Per-category σ for the thesis's five categories, chosen by `segcat eval detection --tune`
// (leave one out, several templates per category; docs/detection.md): door ×2 without hue and
// value and chair ×3 without hue, on two training tours (seeds 1, 5: each store learned on one
// tour, as `make demo`); file cabinet ×2, and refrigerator ×1 with 5 × the learned spread and
// without hue and value, on ten training tours (seeds 1, 2, 5–12) (× = the default floors). Paper
// chose the global `sigma` itself.
std::map<std::string, TemplateParams, std::less<>> defaultCategorySigma();

struct MatcherParams {
  double segment_match_threshold = 0.25;  // SegmentMatch score must exceed this (thesis 5.4.1)
  double edge_match_threshold = 0.75;     // EdgeMatch score must exceed this (thesis 5.4.2)
  // One object seen as several instances (a refrigerator's front and side face each matching a
  // one-ST template, a chair's seat and back each matching one): an instance whose centroid lies
  // within this × the category's extent (over its templates, the largest ST mean length or, for a
  // pair of STs, their mean distance plus half of each length) of an accepted detection of the
  // same category joins that detection instead of becoming a second one. 0 = off (the thesis).
  double same_object_fraction = 0.5;
  // Box-like objects (a cabinet's top, front and side, a refrigerator's front and side): a planar
  // segment that meets one of a detection's matched segments at a convex crease is another face
  // of that object (meetAtConvexCrease). Such a segment, matched by no detection, joins the
  // detection, so its mask covers every visible face; an instance of the same category that meets
  // an accepted detection so joins it. false = the thesis: a detection is its matched segments.
  bool join_convex_faces = true;
  double crease_max_normal_dot = 0.7;  // |n_a·n_b| at most: the faces meet at ≥ 45° (ours)
  double crease_tolerance = 0.05;      // m: slack of the touching tests (depth noise, edge pixels)
  double face_max_length_ratio = 2.0;  // a joined face's length ≤ this × the matched segment's
  double face_max_flatness = 0.02;     // a joined face is planar (λ3/Σλ; planes ~0.001)
  // Coplanar rims (ours, issue 16 masks): a door's frame, a panel's other pieces — planar segments
  // no detection holds, on a matched segment's plane, touching it, and lying within its bounding
  // box (grown by twice their own thickness for a thin rim: a frame around the panel, not the wall
  // beside it) join its detection (joinFacesAndRims). false = faces at convex creases only.
  bool join_coplanar_rims = true;
  double rim_min_normal_dot = 0.906;  // |n_a·n_b| at least: within 25° of the matched plane
  double rim_max_pixel_ratio = 0.6;   // a thin rim's pixels ≤ this × the matched segment's
  int rim_box_slack = 4;              // px: a larger rim lies within the matched box grown by this
  // Parts no template matched (ours, issue 16 masks: a chair's back, legs and armrests): segments
  // touching a detection's segments, in the image and in 3-D, within the object's size of it and
  // smaller than it, join it, step by step (joinObjectParts). 0 steps = off.
  int part_max_steps = 3;             // steps: a part joined in one may bring in others in the next
  double part_reach_fraction = 0.6;   // a part lies within this × the category's extent
  double part_max_pixel_ratio = 0.6;  // a part has at most this × the detection's pixels
  // Objects mask: pixels no detection covers (unmatched fragments, pixels without depth) that a
  // detection's segments wholly enclose — not 4-connected to the outside of its bounding box
  // through pixels it does not cover — belong to it (issue 16: masks without holes). Pixels of
  // another detection are never taken. false = the union of the matched segments only.
  bool fill_enclosed = true;
  // Partial views at the image border (issue 16): a consistent segment touching the image border
  // is matched when its track was a matched segment of a detection of the category, away from
  // the border, in at least border_min_sightings frames, and a detection held it within the last
  // border_memory_frames frames (the object was recognised before the border cut it), as a
  // surface the border cuts across one extent: the other extent matches as usual, the cut one
  // and the area may be smaller than the ST's (δ = 0 up to its mean), elongation is left out,
  // and the centroid distance of its edges may be off by half the diagonal it lacks. Instances
  // with such a segment come after every instance seen whole in the conflict order. false = the
  // thesis: segments touching the border are never matched (and match() keeps no memory).
  bool match_border_segments = true;
  int border_memory_frames = 30;  // frames a detected track is remembered (1 s at 30 Hz)
  int border_min_sightings = 3;   // whole-view detections of a track before it counts at the border
  double border_min_area_fraction = 0.5;  // a border segment shows ≥ this × the ST's mean area
  // Partial views behind an occluder (ours; thesis 7.2 names occlusion as future work): a segment
  // with at least this share of its boundary hidden by a nearer surface (SegmentInfo::occluded)
  // is scored as a cut view like a border segment (one extent and the area may be smaller,
  // elongation left out, centroid slack), without the border's recall: the occluder cuts it as
  // the image border would. 0 = off (occluded segments are scored as whole views).
  double occluded_min_share = 0.1;
  TemplateParams sigma;  // σ floors and scale of every category not named below
  // Per category name: σ floors, scale and feature use replacing `sigma` for that category (how
  // far a category's members differ from the examples seen is a property of the category: door
  // panels come in many colours, refrigerators in few). Chosen per category by `segcat eval
  // detection --tune` on the training tours; empty = `sigma` for all. A config file changes the
  // categories and fields it names (configFromJson); Python's Config sets the map whole.
  std::map<std::string, TemplateParams, std::less<>> category_sigma = defaultCategorySigma();
  // The σ parameters used for `category`.
  const TemplateParams& sigmaFor(std::string_view category) const;
};
void to_json(nlohmann::json& j, const MatcherParams& p);
void from_json(const nlohmann::json& j, MatcherParams& p);

// Whether planar segments a and b (SFVs of one frame, normals towards the camera) can be two faces
// of one convex object meeting at an edge: their normals differ by the crease angle
// (|n_a·n_b| ≤ crease_max_normal_dot), each centroid lies behind the other's plane, by at most
// half the other's diagonal √(l² + w²) (it reaches that plane), and the centroids are at most
// the sum of the half diagonals apart — all with crease_tolerance. Concave pairs (a face and the
// floor or wall it stands on), coplanar and parallel neighbours (two cabinets side by side, two
// chair seats) fail.
bool meetAtConvexCrease(const SegmentFeatureVector& a, const SegmentFeatureVector& b,
                        const MatcherParams& params);

// SegmentMatch of thesis eq. 5.2: ∏_i (1 − A_i) over the used features, 1 − A_i =
// erfc(δ_i / (σ_i √2)), δ_i = |μ_i − κ_i| (circular for hue), σ_i the effective σ.
double segmentMatchScore(const SegmentTemplate& st, const SegmentFeatureVector& sfv,
                         const TemplateParams& params);
// The factors 1 − A_i of that product, one per feature (1 for a feature that takes no part):
// which feature keeps a segment from matching (`segcat eval detection` reports it).
std::array<double, kSegmentFeatureCount> segmentMatchFactors(const SegmentTemplate& st,
                                                             const SegmentFeatureVector& sfv,
                                                             const TemplateParams& params);
// EdgeMatch: the same product over the two edge features of SFVs a, b against the ET.
double edgeMatchScore(const EdgeTemplate& et, const SegmentFeatureVector& a,
                      const SegmentFeatureVector& b, const TemplateParams& params);

// What the matcher needs to know about one segment of the current frame.
struct MatchCandidate {
  int label = 0;                // segment label in the frame's label image
  SegmentFeatureVector sfv;     // its features
  int pixels = 0;               // pixel count (weights the detection centroid)
  bool consistent = false;      // the tracker declared it consistent (thesis 5.2)
  bool touches_border = false;  // a pixel lies on the image border
  std::int64_t track_id = -1;   // tracking ID, -1 when unknown
  cv::Rect box;                 // bounding box of its pixels (the join's contact test), or empty
  float occluded = 0.0f;  // SegmentInfo::occluded: share of its boundary a nearer surface hides
};

// Pairs of labels that touch in a label image (CV_32S; a pixel and its right or lower neighbour;
// label 0, no depth, is in no pair) as keys min << 32 | max, sorted and unique, in `out` (its
// capacity reused). What the Matcher's convex-crease join checks beside the geometry.
void adjacentLabelPairs(const cv::Mat& labels, std::vector<std::uint64_t>& out);

// One detected object instance.
struct Detection {
  std::string category;
  int category_index = 0;   // index in the store's categories
  int template_index = 0;   // index of the matching template within the category
  int instance = 0;         // 1..D, unique within the frame: the value in the objects/ mask
  std::vector<int> labels;  // segment labels, ascending
  double score = 0.0;       // mean segment score × mean matching-edge score (1 edge-free), 0..1
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  // camera frame, m: pixel-weighted
  std::optional<Eigen::Vector3d> world;                // world frame, m, when the pose is known
  // A matched segment touches the image border: the mask and centroid cover the visible part
  // only (the object map leaves such detections out).
  bool partial = false;
};

// Algorithm 2 of the thesis against every template of a store, for one frame at a time.
//
// Per template: each ST's candidate set holds the consistent segments whose SegmentMatch exceeds
// 0.25 (one touching the image border only as a partial view of a track recognised before, its
// size a lower bound: MatcherParams::match_border_segments). For every pair of distinct STs (a, b)
// and every pair of distinct segments s ∈ set_a, t ∈ set_b, the edge (s, t) is compared against
// ET(a, b); a match (> 0.75) links s and t. Linked segments form connected components = instances.
// The thesis's counter (matching edges, each unordered segment pair counted once) is evaluated per
// instance: an instance is found when it has ≥ |O| − 1 matching edges. With one instance in view
// this is the thesis's rule; with several, a global counter would let a lone edge pass on another
// instance's edges. A one-ST template: every candidate segment is an instance.
//
// Conflicts: every segment belongs to at most one detection. Detections are accepted greedily,
// instances seen whole before those with a segment cut by the image border, each group by
// descending score (ties: category, template, smallest label), and one sharing a segment with
// an accepted detection is dropped — so a segment claimed by two categories goes to the
// higher-scoring one, deterministically. Instances are numbered 1..D in acceptance order.
//
// All working memory is held by the Matcher and reused: no allocation per frame once the
// buffers have grown to the frame's size.
class Matcher {
 public:
  explicit Matcher(const TemplateStore& store, MatcherParams params = {});
  // Detections of this frame, valid until the next call.
  // `labels`, the frame's label image: when given, a face joins a detection at a convex crease
  // only where it touches the matched segment in the image (4-neighbours, looked for where the
  // candidates' boxes meet); without it (a caller with SFVs only) the geometry alone decides.
  std::span<const Detection> match(std::span<const MatchCandidate> segments,
                                   const std::optional<Eigen::Isometry3d>& world_from_camera,
                                   const cv::Mat* labels = nullptr);
  // The same with the frame's adjacentLabelPairs computed beforehand (recorded frames).
  std::span<const Detection> match(std::span<const MatchCandidate> segments,
                                   const std::optional<Eigen::Isometry3d>& world_from_camera,
                                   const std::vector<std::uint64_t>& adjacency);
  // The objects/ mask of the last matched frame (SPEC §7): CV_16U, 0 background, else the
  // instance number of the detection whose segments cover the pixel, or enclose it
  // (`fill_enclosed`). `labels` is that frame's label image; `mask` is reallocated only when the
  // size changes.
  void drawObjectMask(const cv::Mat& labels, cv::Mat& mask);
  const std::vector<std::string>& categoryNames() const { return category_names_; }
  const MatcherParams& params() const { return params_; }
  // Starts a new sequence: forgets the tracks of earlier detections (match_border_segments).
  void reset();

 private:
  struct CompiledSegment {  // one ST with effective σ
    std::array<float, kSegmentFeatureCount> mean{};
    std::array<float, kSegmentFeatureCount> inv_sigma_sqrt2{};  // 1 / (σ √2), 0 = unused
    std::array<float, kSegmentFeatureCount> max_delta{};        // δ beyond which 1−A ≤ τ
  };
  struct CompiledEdge {
    std::array<float, kEdgeFeatureCount> mean{};
    std::array<float, kEdgeFeatureCount> inv_sigma_sqrt2{};
    std::array<float, kEdgeFeatureCount> max_delta{};
  };
  struct CompiledTemplate {
    int category = 0;
    int template_index = 0;
    int first_segment = 0;  // into segments_
    int segment_count = 0;
    int first_edge = 0;  // into edges_
  };
  struct Hit {    // a candidate segment in an ST's set
    int segment;  // index into the frame's candidates
    float score;
  };
  struct Link {  // a matching edge between two candidates
    int a, b;
    float score;
  };
  struct TrackMemory {  // a track that was part of a detection (match_border_segments)
    std::int64_t track_id;
    int category;
    std::int64_t last_frame;  // frame_ of that detection
    int sightings;            // frames it was matched for `category` away from the border
  };
  struct Found {  // a found instance before conflict resolution
    int compiled_template;
    int first_member;  // into members_
    int member_count;
    double score;
    int min_label;
    bool partial;  // a member touches the image border
  };

  float scoreSegment(const CompiledSegment& st, const SegmentFeatureVector& sfv,
                     bool at_border) const;
  // The size part of scoreSegment for a segment the image border cuts (MatcherParams).
  float borderSizeScore(const CompiledSegment& st, const SegmentFeatureVector& sfv) const;
  // Whether the candidate is seen cut, by the image border or by a nearer surface
  // (occluded_min_share): scored with the border's size rules.
  bool cutView(const MatchCandidate& c) const {
    return c.touches_border ||
           (params_.occluded_min_share > 0.0 && c.occluded >= params_.occluded_min_share);
  }
  // `distance_slack`, m: how far the centroid distance may be off without cost (border segments).
  float scoreEdge(const CompiledEdge& et, const SegmentFeatureVector& a,
                  const SegmentFeatureVector& b, float distance_slack) const;
  // Half the diagonal a border segment lacks of ST `st`'s mean size, m (0 off the border): how
  // far its centroid (edge distances, height) may lie from the whole surface's.
  float centroidSlack(const CompiledSegment& st, const SegmentFeatureVector& sfv,
                      bool at_border) const;
  void matchTemplate(int t, std::span<const MatchCandidate> segments);
  std::span<const Detection> matchFrame(std::span<const MatchCandidate> segments,
                                        const std::optional<Eigen::Isometry3d>& world_from_camera);
  bool meetsDetectionAtCrease(int detection, const Found& f,
                              std::span<const MatchCandidate> segments);
  bool faceOf(const MatchCandidate& matched, const MatchCandidate& face);
  // Whether `rim` lies on `matched`'s plane around it and touches it (join_coplanar_rims).
  bool rimOf(const MatchCandidate& matched, const MatchCandidate& rim);
  bool touches(const MatchCandidate& a, const MatchCandidate& b);
  void joinSegment(std::size_t k, std::size_t i, const MatchCandidate& segment);
  void joinFacesAndRims(std::span<const MatchCandidate> segments, std::size_t produced);
  void joinObjectParts(std::span<const MatchCandidate> segments, std::size_t produced);
  // Per candidate: the category its track was last detected as within border_memory_frames, or −1.
  void recallTracks(std::span<const MatchCandidate> segments);
  // Remembers the tracks of this frame's matched segments.
  void rememberTracks(std::span<const MatchCandidate> segments);
  int findRoot(int i);

  MatcherParams params_;
  std::vector<std::string> category_names_;
  std::vector<CompiledSegment> segments_;
  std::vector<CompiledEdge> edges_;
  std::vector<CompiledTemplate> templates_;
  std::vector<float> category_extent_;        // per category: its templates' largest extent, m
  std::vector<Eigen::Vector3d> part_anchor_;  // joinObjectParts: detection centroids before parts
  std::vector<int> part_claimed_;             // joinObjectParts: claimed_ at the step's start

  // Per-frame working memory, reused.
  std::vector<int> eligible_;           // indices of the candidates that may be matched
  std::vector<int> recalled_category_;  // per candidate: recallTracks' category, −1 = none
  std::vector<TrackMemory> memory_;     // sorted by track_id
  std::int64_t frame_ = 0;              // match() calls since construction or reset()
  std::vector<std::vector<Hit>> sets_;  // candidate set per ST of the current template
  std::vector<float> best_score_;       // per candidate: best ST score in this template
  std::vector<int> parent_;             // union-find over candidates
  std::vector<Link> links_;
  std::vector<int> component_edges_;  // per root: matching edges
  std::vector<double> component_edge_score_;
  std::vector<int> members_;
  std::vector<Found> found_;
  std::vector<int> order_;
  // During match(): the frame's label image or its adjacency, whichever the caller gave.
  const cv::Mat* labels_ = nullptr;
  const std::vector<std::uint64_t>* adjacency_ = nullptr;
  // Per candidate: k + 1 when detection k matched it, −(k + 1) when it joined detection k as a
  // face, rim or part, 0 when no detection holds it.
  std::vector<int> claimed_;
  std::vector<Detection> detections_;
  std::vector<double> detection_pixels_;  // per detection: its pixels (centroid weights)
  std::size_t detection_count_ = 0;
  std::vector<std::uint16_t> detection_of_label_;  // per label: detection index + 1, 0 = none
  std::vector<cv::Rect> detection_box_;            // per detection: its painted pixels' box
  std::vector<std::uint8_t> outside_;              // fillEnclosed: per pixel free/wall/reached
  std::vector<int> flood_stack_;                   // fillEnclosed: pixel indices to visit
  std::vector<int> spans_;  // fillEnclosed: first/last covered pixel per row and column

  void fillEnclosed(cv::Mat& mask, const cv::Rect& box, std::uint16_t instance);
};

// ---------------------------------------------------------------------------------------------
// Learning (thesis 5.3.1): follow selected segments through a video and gather their statistics.

// Selecting the segments of one object in one frame (0-based pixels). Each throws Error naming
// `source` when the selection is impossible (pixel or box outside the image, pixel without
// depth, mask of another size, nothing selected). Labels come back ascending and unique.
std::vector<int> selectAtPoints(const Segmentation& seg, std::span<const cv::Point> points,
                                const std::string& source);
// Segments with more than `min_fraction` of their pixels inside the box / the mask's non-zero
// pixels.
std::vector<int> selectInBox(const Segmentation& seg, const cv::Rect& box, double min_fraction,
                             const std::string& source);
std::vector<int> selectInMask(const Segmentation& seg, const cv::Mat& mask, double min_fraction,
                              const std::string& source);

struct LearnerParams {
  double select_min_fraction = 0.5;     // box/mask selection: share of a segment's pixels inside
  int max_warmup_frames = 30;           // frames after the selection within which a first sample
                                        // must be taken (the tracker needs L = 3+ frames to
                                        // declare segments consistent, thesis 5.2)
  bool reassociate = true;              // re-find a selected segment whose track ID was lost
                                        // (sparse keyframes, large motion) by SFV similarity and
                                        // centroid motion instead of stopping (our addition)
  double reassociate_min_score = 0.05;  // SegmentMatch × EdgeMatch of the re-found segment against
                                        // the statistics so far (σ floors: MatcherParams)
  double reassociate_max_motion = 0.5;  // m: centroid displacement allowed between two frames
                                        // (after pose compensation when both frames have poses)
  int max_samples = 0;                  // stop after this many samples; 0 = no limit
  int max_missing_frames = 3;           // frames in a row a selected segment may be missing (not
                                        // found, not re-associated: an occlusion, a frame where it
                                        // is split or merged) before learning stops; those frames
                                        // give no sample (0 = the thesis: stop at once)
  double max_missing_seconds = 1.0;     // s: with frame times, a missing segment is also waited
                                        // for while it was last seen at most this long ago, so
                                        // the wait does not shrink with the frame rate (3 frames
                                        // are 0.1 s at 30 Hz; docs/objects.md); 0 = frames only
  // A selected segment lost before the first sample (a sliver of a face that turns out of view
  // while the tracker warms up) is dropped from the selection instead of stopping, as long as
  // one selected segment remains (ours: no sample holds it yet, so the template stays whole).
  bool drop_lost_in_warmup = true;
};
void to_json(nlohmann::json& j, const LearnerParams& p);
void from_json(const nlohmann::json& j, LearnerParams& p);

// Follows the segments selected in one frame by their track IDs and adds a sample to an
// ObjectTemplate (ST i = selected segment i) in every frame where all of them are consistent and
// none touches the border. Learning stops when a selected segment is lost: its track ID is gone
// from the frame and (with `reassociate`) no segment of the frame is similar enough to it, and
// close enough to where it was, to be the same surface under a new ID; before the first sample a
// lost segment is dropped instead (drop_lost_in_warmup) while another remains.
class TemplateLearner {
 public:
  enum class Status { kWarmingUp, kSampling, kStopped };
  // `frame` is the selection frame (processed like any other: it gives a sample when the
  // selected segments are already consistent); `labels` the selected segment labels in it.
  // `timestamp` (s): the frame's time, when the source has one (max_missing_seconds).
  TemplateLearner(std::span<const MatchCandidate> frame, std::span<const int> labels,
                  const std::optional<Eigen::Isometry3d>& world_from_camera,
                  LearnerParams params = {}, TemplateParams sigma = {},
                  std::optional<double> timestamp = std::nullopt);
  // The next frame of the sequence; returns the status after it. Frame times that do not
  // increase from frame to frame are ignored for good (the wait is then counted in frames).
  Status addFrame(std::span<const MatchCandidate> frame,
                  const std::optional<Eigen::Isometry3d>& world_from_camera,
                  std::optional<double> timestamp = std::nullopt);
  Status status() const { return status_; }
  const std::string& stopReason() const { return stop_reason_; }
  std::int64_t samples() const { return template_.samples(); }
  const ObjectTemplate& objectTemplate() const { return template_; }
  // Labels of the selected segments in the last frame (0 where not found), for display.
  const std::vector<int>& currentLabels() const { return current_labels_; }
  const std::vector<std::int64_t>& trackIds() const { return track_ids_; }
  int reassociations() const { return reassociations_; }
  int dropped() const { return dropped_; }  // selected segments dropped in the warm-up

 private:
  void process(std::span<const MatchCandidate> frame,
               const std::optional<Eigen::Isometry3d>& world_from_camera,
               std::optional<double> timestamp);
  bool stillWaiting(std::size_t i, std::optional<double> timestamp) const;
  int reassociate(int selected, std::span<const MatchCandidate> frame,
                  const std::optional<Eigen::Isometry3d>& world_from_camera,
                  const std::vector<int>& found) const;
  void stop(std::string reason);
  void dropSelected(std::size_t i);

  LearnerParams params_;
  TemplateParams sigma_;
  ObjectTemplate template_;
  std::vector<std::int64_t> track_ids_;
  std::vector<int> current_labels_;
  std::vector<SegmentFeatureVector> last_sfv_;  // last observation of each selected segment
  std::vector<std::optional<Eigen::Isometry3d>> last_seen_pose_;  // camera pose of last_sfv_
  std::vector<int> missing_;  // frames in a row each selected segment is missing
  std::vector<std::optional<double>> last_seen_time_;  // s: frame time of last_sfv_
  std::optional<double> previous_time_;                // s: the last frame's time
  bool times_usable_ = true;                           // frame times have increased so far
  std::vector<SegmentFeatureVector> sample_;
  Status status_ = Status::kWarmingUp;
  std::string stop_reason_;
  int frames_ = 0;
  int reassociations_ = 0;
  int dropped_ = 0;
};

}  // namespace segcat
