// RGB-D segmentation (thesis Chapter 4.1–4.4, SPEC §3).
#pragma once

#include "segcat/core.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace segcat {

// One segment of a Segmentation; its label is its index + 1.
struct SegmentInfo {
  int pixels = 0;  // number of pixels
  cv::Rect bbox;   // bounding box, px
  // It reaches the edge of the image's depth: the image border, or the inner edge of a band of
  // rows or columns along it that mostly have no depth (real sensors' registered depth leaves
  // 8–45 px; SegmenterParams::border_band_*). Its surface may go on out of view.
  bool touches_border = false;
  // Share of its boundary (pixel edges to other labels, 0 included) across which the other side is
  // nearer by more than the contour filter's depth threshold: a surface in front hides part of it
  // (a door behind a cabinet, a cabinet behind a chair). 0..1.
  float occluded = 0.0f;
};

// The output of the segmenter: compact labels 1..S, 0 = no depth.
struct Segmentation {
  cv::Mat labels;                     // CV_32S, same size as the frame
  std::vector<SegmentInfo> segments;  // segments[l - 1] describes label l
  int count() const { return static_cast<int>(segments.size()); }
};

// A pixel of the previous frame's tracked segmentation moved into this frame by the camera
// motion: the pixel (u, v) of this frame it lands on and the track ID it carried (≥ 1).
struct PriorSample {
  std::int32_t u = 0, v = 0;
  std::int64_t id = 0;
};

// Parameters of the segmenter. Colour distances are Euclidean distances in the HSV cone
// (v·s·cos h, v·s·sin h, v) with s, v in [0, 1], so they lie in [0, 2].
struct SegmenterParams {
  // Defaults: grid-tuned on mOSD learn* and the synthetic tours, the candidates then compared by
  // the detection objective on the training tours (docs/segmentation.md, "Tuning").
  float T = 0.03f;  // thesis rule only: initial per-node threshold, HSV-cone distance (tuned 0.03)
  // Growth: thesis T_root += k/N_root; original T = w + k/N (32: best F&H k of the tuning set up
  // to 32 and best detection on the training tours; 16 on mOSD learn* alone).
  float k = 32.0f;
  float A = 0.0f;  // superpixel joining threshold (thesis 4.4), HSV-cone distance (tuned: 0 = off)
  int D = 30;      // minimum segment size at 640×480, px; scales with the pixel count (thesis 4.4)
  float depth_threshold = 0.05f;  // contour filter: cut an edge when |Δz| > this, m (thesis 4.2)
  bool depth_adaptive = true;     // tuned: cut at max(depth_threshold_min, depth_noise_coeff·z²)
  // 1/m: adaptive threshold per z̄² (tuned; 1 cm at 1 m, 4 cm at 2 m, 16 cm at 4 m; noise ~z²).
  float depth_noise_coeff = 0.01f;
  float depth_threshold_min =
      0.01f;            // m: floor of the adaptive threshold (Kinect step ~3 mm at 1 m)
  int hsv_bins = 1024;  // quantisation bins of the distance range [0, 2] for the counting sort
  // "felzenszwalb" (original: join when w <= T_a, T_b; T = w + k/N) or "thesis" (Algorithm 1:
  // join when w < T_a and w < T_b, T_root += k/N_root); chosen by the detection objective.
  std::string rule = "felzenszwalb";
  int threads =
      1;  // threads for the per-pixel stages (HSV cone, weights, contour filter); same output
  // 1 = full resolution; 2 = segment 2×2-pixel blocks, labels returned at full resolution (about
  // 2× faster, slightly different segments: docs/segmentation.md "Block mode")
  int block = 1;
  // The edge of the depth image (SegmentInfo::touches_border): along each side, the outer rows or
  // columns in which fewer than border_band_min_valid of the pixels have depth form a band, at most
  // border_band_max_share of the image's side (registered Kinect-type depth: ~8–14 px left, top
  // and bottom, 33–45 px right at 640×480; 7-Scenes 8 px right); a segment whose bounding box
  // comes within 2 px of a band's inner edge, or reaches the image border, touches the border.
  float border_band_min_valid = 0.5f;  // share of a row's or column's pixels with depth
  float border_band_max_share = 0.1f;  // share of the image's width (columns) or height (rows)

  // Depth gaps and slanted surfaces (docs/segmentation.md, "Geometry"). All off (0 / false)
  // gives the thesis's contour filter exactly.
  // px: a run of at most this many pixels without depth along a row or column, between two
  // readings that the contour filter would not cut apart, is filled by linear interpolation.
  int fill_gap = 2;
  // Cut a depth step only when it also differs by more than the threshold from the step that the
  // neighbouring pixels' slope predicts (a floor at a grazing angle is not a discontinuity).
  bool depth_slope = true;
  // Creases (thesis 7.1 "geometry in the graph"): surface normals from the organized depth on a
  // grid of 2×2-pixel cells (at 640×480; the cell scales with the image), averaged over
  // (2·normal_radius + 1)² cells; a cell where the normals normal_radius + 1 cells to either side
  // differ by more than crease_deg degrees, at a local maximum of that angle, is a crease, and
  // every edge of its pixels is cut like a depth discontinuity (a wall corner, floor–wall, two
  // faces of a box). 0 = off.
  float crease_deg = 45.0f;
  int normal_radius = 3;  // cells (6 px at 640×480): half the window the normals are averaged over
  // A crease line whose end lies within 2·(normal_radius + 1) cells of an outline (a depth-cut
  // edge or missing depth) is continued along its direction to it: the normal windows lose their
  // gradients near an outline, so creases stop short of it and the faces stay joined around the
  // end (two faces of a cabinet meeting its top). false = the crease peaks alone.
  bool crease_to_outline = true;

  // Region merging (thesis 4.4 and 7.1 "run a new Felzenszwalb algorithm on only the edges of the
  // super-pixels"): after the cleanup, adjacent segments are visited in order of the HSV-cone
  // distance w of their mean colours and merged when w ≤ Int + merge_k / thickness on both sides
  // (thickness = 2·pixels / perimeter, px at 640×480: texture strips and blocks are thin, objects
  // are not) or their boundary is weak (merge_boundary), and always only when the boundary is
  // mostly not depth-cut and the union lies on one plane. 0 = off (tuned: docs/segmentation.md).
  float merge_k = 5.0f;
  // HSV-cone distance: a boundary whose mean pixel-edge weight is at least this, around a region
  // lying on another (not reaching the image border, touching nothing else but its own holes),
  // with mean colours at least half of it apart, is an object's outline (a sheet on a wall): the
  // two never merge unless one is a strip. 0 = off (docs/segmentation.md, "Outline veto").
  float merge_edge_veto = 0.12f;
  float merge_edge_min_width = 8.0f;  // px at 640×480: thinner (2·pixels/perimeter) = a strip
  // Outline veto: share of the region's boundary (its holes' aside) that must be with the region
  // it lies on or with other coplanar regions across an outline; 1 = wholly enclosed by the one.
  float merge_enclosure_share = 1.0f;
  // HSV-cone distance: a boundary is also an outline when the mean of the colour steps across it
  // (each pixel edge's colour difference, signed from one region to the other) is at least this
  // long: noise cancels in the mean, a sheet's faint step does not. 0 = off (docs/segmentation.md,
  // "Options for faint outlines": it costs TUM persistence).
  float merge_edge_contrast = 0.0f;
  // ... and at least this share of the two regions' mean-colour distance (a lighting gradient
  // between two pieces of a wall changes little across their boundary).
  float merge_edge_step_share = 0.35f;
  // m: RMS distance of the union's points from its fitted plane allowed at 1 m; grows with z²
  // (Kinect depth noise ~z²) and is at least merge_plane_min.
  float merge_plane_coeff = 0.01f;
  float merge_plane_min = 0.01f;   // m: floor of the plane tolerance
  float merge_normal_deg = 20.0f;  // degrees: largest angle between two regions' normals
  // HSV-cone distance: coplanar segments whose boundary's mean pixel-edge weight is at most this
  // merge whatever their mean colours (a gradient or block boundary, not an object's edge).
  float merge_boundary = 0.04f;
  // Share of the pixel edges between two segments that may be depth-cut for them to merge.
  float merge_max_cut = 0.3f;
  // Temporal hysteresis of the merge (ours; thesis 7.1: segments that change their labels come
  // from the joining). With a prior (the previous frame's tracked segments moved into this frame by
  // the camera motion), two regions that carried the same track ID merge under colour thresholds
  // × (1 + merge_prior_same), two that carried different IDs under × (1 − merge_prior_different):
  // a merge decided near its threshold does not flip from frame to frame. Both 0 = every frame
  // segmented on its own (the thesis). Chosen by warp agreement and Table 6.2
  // (docs/segmentation.md).
  float merge_prior_same = 0.25f;
  float merge_prior_different = 0.25f;
  bool usesPrior() const { return merge_prior_same > 0.0f || merge_prior_different > 0.0f; }
};
void to_json(nlohmann::json& j, const SegmenterParams& p);
void from_json(const nlohmann::json& j, SegmenterParams& p);

// Wall time of each stage of the last segment() call, ms.
struct SegmenterTiming {
  double graph = 0.0;           // HSV-cone conversion and edge weights
  double contour_filter = 0.0;  // depth-discontinuity cuts
  double creases = 0.0;         // normals and crease cuts (crease_deg > 0)
  double sort = 0.0;            // counting sort of the uncut edges
  double union_find = 0.0;      // Felzenszwalb superpixels
  double joining = 0.0;         // superpixel joining at A
  double cleanup = 0.0;         // small-segment merging, compact labels, segment info
  double merging = 0.0;         // region merging (merge_k > 0)
  double blocks = 0.0;          // block > 1: reduction to blocks, full-resolution labels
  double total = 0.0;           // the whole call
};

// Sets SegmentInfo::touches_border of every segment of `labels` (CV_32S, 0 = no depth): true when
// its bounding box reaches the edge of the depth image, false otherwise. The edge: within 2 px of
// the inner edge of a band of outer rows or columns with fewer than params.border_band_min_valid of
// their pixels labelled (at most params.border_band_max_share of the side), or, where a side has no
// band, the image border. The Segmenter calls it on every frame; it is where the flag is set.
void markBorderSegments(const cv::Mat& labels, std::span<SegmentInfo> segments,
                        const SegmenterParams& params);

// The thesis segmenter: 4-connected HSV-distance graph, contour filter, Felzenszwalb superpixels
// over counting-sorted edges, superpixel joining and small-segment cleanup. All buffers are members
// reused across frames; the output does not depend on `threads`.
class Segmenter {
 public:
  explicit Segmenter(SegmenterParams params = {});
  // Segments `frame` (colour CV_8UC3 and depth CV_32F of the same size; empty gives no segments).
  // Throws Error on a size or type mismatch. `prior` (optional) biases the region merging towards
  // the previous frame's segments (merge_prior_same, merge_prior_different); samples off the image
  // are ignored.
  void segment(const RgbdFrame& frame, Segmentation& out, std::span<const PriorSample> prior = {});
  // segment() in two halves, for a caller that overlaps frames (the stream runner's prepare
  // stage): prepare() runs every stage that does not depend on the prior (graph to cleanup),
  // finish() the region merging with `prior` and the output (segment info, border flags). Same
  // result as segment(). Between the two calls the segmenter holds the frame's state, so each of
  // two frames in flight needs its own Segmenter; `frame` and `out` must be the same objects in
  // both calls. finish() without a prepare() before it throws Error.
  void prepare(const RgbdFrame& frame, Segmentation& out);
  void finish(const RgbdFrame& frame, Segmentation& out, std::span<const PriorSample> prior = {});
  const SegmenterTiming& lastTiming() const { return timing_; }
  // CPU time of the calling thread per stage of the last call, ms (equals the wall time when the
  // machine is idle and threads = 1; used by the benchmark on a shared machine).
  const SegmenterTiming& lastCpuTiming() const { return cpu_timing_; }
  const SegmenterParams& params() const { return params_; }

  // Edge ids (2·pixel + {0 right, 1 down}) of the last frame: the uncut edges by weight, then the
  // depth-cut ones by weight; and the quantised weight of an edge id (for tests and tools). With
  // block > 1 they are those of the image of blocks (pixel = block); depthCutMask() is at the
  // frame's resolution in either mode.
  const std::vector<std::uint32_t>& sortedEdges() const { return sorted_; }
  // CV_8U mask (255) of the pixels of the last frame on either side of a depth-cut edge.
  void depthCutMask(cv::Mat& mask) const;
  std::size_t uncutEdgeCount() const { return uncut_count_; }
  int edgeBin(std::uint32_t edge) const;

 private:
  void buildGraph(const cv::Mat& color);
  void contourFilter(const cv::Mat& depth);
  void creaseFilter(const cv::Mat& depth, const Intrinsics& intrinsics);
  void closeCreases(int gw, int gh, int cell, int max_cells);
  void sortEdges();
  template <bool kThesis>
  void superpixels();
  void joinSuperpixels();
  void cleanup(Segmentation& out);
  const cv::Mat& fillDepth(const cv::Mat& depth);
  void mergeRegions(const RgbdFrame& frame, Segmentation& out, std::span<const PriorSample> prior);
  void reduceToBlocks(const RgbdFrame& frame);
  void expandLabels(const RgbdFrame& frame, Segmentation& out);
  void regionPriors(const Segmentation& out, std::span<const PriorSample> prior);
  void markOccludedSegments(const cv::Mat& depth, Segmentation& out);
  int find(int x);
  int unite(int a, int b);  // roots a != b; returns the new root

  // What prepare() left for finish(): nothing, an empty frame, or a frame's superpixels.
  enum class Prepared { kNone, kEmpty, kFrame };
  Prepared prepared_ = Prepared::kNone;
  RgbdFrame reduced_;  // block mode: headers of the blocks' images (block_color_, block_depth_)

  SegmenterParams params_;
  SegmenterTiming timing_;
  SegmenterTiming cpu_timing_;
  int width_ = 0;  // of the image segmented (the blocks' when block > 1)
  int height_ = 0;
  int scale_ = 1;  // pixels per block side of the last frame (1: full resolution)
  int frame_width_ = 0, frame_height_ = 0;  // of the last frame
  int bins_ = 1024;
  float bin_width_ = 0.0f;  // HSV-cone distance per bin

  // Per root of the union-find forest; after the cleanup, size < 0 holds −label.
  struct Root {
    int size;
    float threshold;
  };

  std::vector<float> row_scratch_;               // per thread planar B, G, R of one row
  std::vector<float> cone_x_, cone_y_, cone_v_;  // per pixel HSV-cone coordinates
  // Per pixel, the edge to x+1 and to y+1: its bin after the graph stage, then its sort key
  // (bin if uncut, bins + bin if cut by depth, kAbsent without depth or off the image).
  std::vector<std::uint16_t> weight_right_, weight_down_;
  static constexpr std::uint16_t kAbsent = 0xFFFF;
  std::vector<std::uint8_t> valid_;             // per pixel: has depth
  std::vector<std::uint32_t> histogram_;        // per thread row block: edges per sort key
  std::vector<std::uint32_t> bin_start_;        // counting sort: first sorted index per key
  std::vector<std::uint32_t> cursor_;           // counting sort scratch
  std::vector<std::uint32_t> sorted_;           // uncut then cut edge ids, each part by weight
  std::vector<std::uint32_t> candidates_;       // cleanup: edges touching a small segment
  std::vector<std::uint32_t> candidate_order_;  // cleanup: their order by weight
  std::size_t uncut_count_ = 0;
  // Union-find forest, one entry per pixel: parents apart from the root data so that the common
  // "same parent" test and the finds touch 4 bytes per pixel.
  std::vector<int> parent_;
  std::vector<Root> root_;
  std::vector<int> bounds_;       // per label x0, y0, x1, y1 while building the output
  cv::Mat filled_depth_;          // depth with small gaps filled (fill_gap > 0)
  std::vector<int> column_last_;  // gap filling: last row with depth per column

  // Region merging scratch (sized by the segment count, reused).
  struct RegionStats {
    double n;      // pixels
    double c[3];   // sums of HSV-cone x, y, v
    double w;      // pixels with depth
    double p[3];   // sums of x, y, z relative to the frame's reference point, m
    double pp[6];  // sums of xx, xy, xz, yy, yz, zz
  };
  struct RegionPair {
    std::uint64_t key;  // (a << 32) | b, a < b, labels 1..S; 0 = empty slot
    int edges;          // pixel edges between a and b
    int cut;            // of those, depth-cut
    std::int64_t bins;  // sum of their weight bins
    float step[3];      // sum over them of a's pixel's cone colour minus b's (x, y, v)
  };
  std::vector<RegionStats> region_stats_;
  std::vector<RegionPair> region_pairs_;
  std::vector<std::uint32_t> pair_order_;
  std::vector<float> pair_weight_;
  std::vector<int> region_perimeter_;         // pixel edges to other labels (0 included)
  std::vector<int> occluded_edges_;           // per label: boundary edges with a nearer other side
  std::vector<int> region_pixels_;            // pixels of each region (its root's: the merged size)
  std::vector<SegmentInfo> merged_segments_;  // the merged segments' info, swapped into the output
  std::vector<int> region_parent_;
  std::vector<float> region_threshold_;
  std::vector<int> enclosure_holes_;          // mergeRegions' outline veto: the regions inside one
  std::vector<std::uint8_t> enclosure_open_;  // per enclosure_holes_ entry: touches others too
  struct BoundarySums {  // over the pixel edges of a boundary between two regions
    std::int64_t edges = 0, bins = 0, cut = 0;
    double step[3] = {0.0, 0.0, 0.0};  // colour steps, from one side to the other
  };
  std::vector<BoundarySums> enclosure_sums_;  // per enclosure_holes_ entry: its boundary with r
  std::vector<std::uint64_t> outline_pairs_;  // pairs of regions found to be an outline
  std::vector<int> region_label_;
  // Per region, the track ID most prior samples in it carry (0 = none or no majority), and scratch.
  std::vector<std::int64_t> region_prior_;
  std::vector<int> region_prior_votes_, region_prior_samples_;
  // Crease filter scratch: per grid cell, planes of the points (x, y, z; z = 0 without depth) and
  // of the unit normals (0 = none), the angle scores and the peak flags; per row of cells, the 8
  // planes of the gradients (horizontal, vertical, their counts), a ring of the last
  // 2·normal_radius + 2 rows of their row box sums, the running column sum, and which gradients
  // span a depth-cut edge.
  std::vector<float> cell_point_, cell_normal_, cell_grad_, cell_ring_, cell_acc_;
  std::vector<float> crease_h_, crease_v_;
  std::vector<std::uint8_t> crease_, cell_broken_;
  // One byte per pixel of a row (+ 8 zero bytes): cut edges (crease filter), no depth (gap
  // filling), label boundaries (region merging).
  std::vector<std::uint8_t> row_flags_;
  // Block mode (block > 1): the frame reduced to blocks (each block's medoid colour; the mean of
  // its valid depth readings on the nearest surface), its segmentation, the map from block labels
  // to the output's labels, and scratch of the full-resolution boundary refinement.
  cv::Mat block_color_, block_depth_;
  Segmentation block_out_;
  std::vector<int> block_map_;
  std::vector<float> block_stats_;
  std::vector<std::uint8_t> block_flags_;
};

}  // namespace segcat
