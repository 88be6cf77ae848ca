// The Pipeline (SPEC §1): one instance of each stage, buffers reused between frames, per-stage wall
// time. Segmenter → FeatureExtractor → ParticleTracker → Matcher (when templates are set).
#pragma once

#include "segcat/config.hpp"
#include "segcat/core.hpp"
#include "segcat/features.hpp"
#include "segcat/motion.hpp"
#include "segcat/objects.hpp"
#include "segcat/segmentation.hpp"
#include "segcat/tracking.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <array>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace segcat {

// Wall time of each stage of one process() call, ms.
struct PipelineTiming {
  double segment = 0.0;
  double features = 0.0;
  double motion = 0.0;  // camera motion since the previous frame (odometry; ~0 with poses or none)
  double track = 0.0;
  double match = 0.0;  // candidates, Algorithm 2 and the objects mask; 0 without templates
  double total = 0.0;
};

// Everything the pipeline knows about one frame; owned by the Pipeline, valid until the next call.
struct PipelineResult {
  Segmentation segmentation;
  std::vector<SegmentFeatureVector> sfvs;  // sfvs[l - 1] describes label l
  FrameMotion motion;                      // camera motion from the previous frame (MotionParams)
  TrackedFrame tracked;                    // tracked.segments[l - 1] describes label l
  // Match stage (empty without templates): candidates[l - 1] describes label l; the detections
  // (world position set when the frame has a pose) point into the Matcher's memory; objects is the
  // CV_16U objects/ mask (0 background, else the detection's instance number; all 0 without
  // templates), the size of the label image.
  std::vector<MatchCandidate> candidates;
  std::span<const Detection> detections;
  cv::Mat objects;
  PipelineTiming timing_ms;
};

class Pipeline {
 public:
  // Motion compensation as config.motion says (default "auto": poses, else odometry).
  explicit Pipeline(const Config& config = {});
  // Image-space tracking (motion "none", the thesis) unless `motion` says otherwise.
  Pipeline(const SegmenterParams& segmenter, const FeatureParams& features,
           const TrackerParams& tracker, const MatcherParams& matcher = {},
           const MotionParams& motion = noMotion());

  // Enables the match stage with these templates and the config's MatcherParams (replacing any
  // earlier store). An empty store is allowed: it detects nothing.
  void setTemplates(const TemplateStore& store);
  // Disables the match stage.
  void clearTemplates() { matcher_.reset(); }
  // The match stage's Matcher, nullptr without templates.
  const Matcher* matcher() const { return matcher_ ? &*matcher_ : nullptr; }

  // Runs every stage on `frame`. Throws Error on bad input (sizes, types).
  const PipelineResult& process(const RgbdFrame& frame);
  // Optional, for overlapping frames on two threads (the stream runner's prepare stage): runs the
  // segmenter's half that needs nothing of the previous frame (Segmenter::prepare) on `frame`,
  // which the process() of the same frame object then completes. The prepare() of frame n + 1 may
  // run on another thread while process(n) runs (two segmenters take turns); calls are in frame
  // order, at most one frame ahead of process(). The result is the same as process() alone.
  void prepare(const RgbdFrame& frame);
  const PipelineResult& result() const { return result_; }
  // Starts a new sequence: the tracker forgets its particles, the motion its previous frame, and
  // frames prepared but not processed are dropped.
  void reset() {
    prepared_frame_ = {};
    prepare_next_ = process_next_ = 0;
    tracker_.reset();
    motion_.reset();
    previous_points_.clear();
    if (matcher_) matcher_->reset();
  }

  Segmenter& segmenter() { return segmenters_[last_segmenter_]; }  // the last frame's
  FeatureExtractor& features() { return features_; }
  ParticleTracker& tracker() { return tracker_; }
  const MotionEstimator& motion() const { return motion_; }
  static MotionParams noMotion() {
    MotionParams p;
    p.source = "none";
    return p;
  }

 private:
  // Two segmenters take turns when frames are prepared ahead (the second one allocates its buffers
  // only then); process() without prepare() uses the first.
  std::array<Segmenter, 2> segmenters_;
  std::array<Segmentation, 2> prepared_;              // prepare()'s output, per segmenter
  std::array<const RgbdFrame*, 2> prepared_frame_{};  // the frame it was prepared for
  int prepare_next_ = 0;                              // segmenter of the next prepare()
  int process_next_ = 0;                              // segmenter of the next prepared frame
  int last_segmenter_ = 0;
  FeatureExtractor features_;
  ParticleTracker tracker_;
  MotionEstimator motion_;
  MatcherParams matcher_params_;
  std::optional<Matcher> matcher_;
  PipelineResult result_;
  // The previous frame's tracked segments as sampled 3-D points (camera frame) with their track
  // IDs, and this frame's prior for the segmenter's merge hysteresis (those points moved by the
  // camera motion, where the depth agrees).
  struct TrackedPoint {
    Eigen::Vector3f point;
    std::int64_t id;
  };
  void rememberTrackedPoints(const RgbdFrame& frame);
  void movePriorPoints(const RgbdFrame& frame);
  std::vector<TrackedPoint> previous_points_;
  std::vector<PriorSample> prior_;
};

// The matcher's and learner's view of the frame's segments: out[l - 1] describes label l (SFV,
// pixels, border, track ID and consistency). `out` keeps its capacity between frames.
void matchCandidates(const PipelineResult& result, std::vector<MatchCandidate>& out);

// SPEC §7 JSON of one SFV: {"length", "width", "area", "flatness", "elongation", "hsv": [h, s, v],
// "normal": [x, y, z], "centroid": [x, y, z]}.
nlohmann::json sfvToJson(const SegmentFeatureVector& sfv);

// SPEC §7 "segments" array of frames.jsonl: label, id, consistent, pixels, touches_border, sfv.
nlohmann::json segmentsToJson(const PipelineResult& result);

// The per-stage wall times of a frame as frames.jsonl's "timing_ms" (match only when the pipeline
// has templates).
nlohmann::json timingToJson(const PipelineTiming& timing, bool with_match);

// SPEC §7 "detections" array of frames.jsonl: category, template, instance, labels, score,
// pixels, centroid (camera frame) and world (when the frame has a pose).
nlohmann::json detectionsToJson(const PipelineResult& result);

// The colour of a category in overlays and maps (BGR): the synthetic generator's colour for its
// category names (synth::categoryColor: door green, file_cabinet blue, ...), else a stable colour
// from the name.
cv::Vec3b detectionColor(const std::string& category);

// The detect overlay (SPEC §7): the colour image with each detection's pixels (result.objects)
// blended in its category's colour, outlined, and the category name written at it.
void drawDetectionOverlay(const cv::Mat& color, const PipelineResult& result, cv::Mat& out);

// The picture for people (thesis Figure 5-2): segments blended in their track ID's colour with dark
// boundaries; inconsistent segments are tinted red and hatched.
void drawTrackOverlay(const cv::Mat& color, const PipelineResult& result, cv::Mat& out);

}  // namespace segcat
