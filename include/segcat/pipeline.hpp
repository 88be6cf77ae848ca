// The Pipeline (SPEC §1): one instance of each stage, buffers reused between frames, per-stage wall
// time. Segmenter → FeatureExtractor → ParticleTracker (the Matcher stage follows).
#pragma once

#include "segcat/config.hpp"
#include "segcat/core.hpp"
#include "segcat/features.hpp"
#include "segcat/objects.hpp"
#include "segcat/segmentation.hpp"
#include "segcat/tracking.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <vector>

namespace segcat {

// Wall time of each stage of one process() call, ms.
struct PipelineTiming {
  double segment = 0.0;
  double features = 0.0;
  double track = 0.0;
  double total = 0.0;
};

// Everything the pipeline knows about one frame; owned by the Pipeline, valid until the next call.
struct PipelineResult {
  Segmentation segmentation;
  std::vector<SegmentFeatureVector> sfvs;  // sfvs[l - 1] describes label l
  TrackedFrame tracked;                    // tracked.segments[l - 1] describes label l
  PipelineTiming timing_ms;
};

class Pipeline {
 public:
  explicit Pipeline(const Config& config = {});
  Pipeline(const SegmenterParams& segmenter, const FeatureParams& features,
           const TrackerParams& tracker);

  // Runs every stage on `frame`. Throws Error on bad input (sizes, types).
  const PipelineResult& process(const RgbdFrame& frame);
  const PipelineResult& result() const { return result_; }
  // Starts a new sequence: the tracker forgets its particles.
  void reset() { tracker_.reset(); }

  Segmenter& segmenter() { return segmenter_; }
  FeatureExtractor& features() { return features_; }
  ParticleTracker& tracker() { return tracker_; }

 private:
  Segmenter segmenter_;
  FeatureExtractor features_;
  ParticleTracker tracker_;
  PipelineResult result_;
};

// The matcher's and learner's view of the frame's segments: out[l - 1] describes label l (SFV,
// pixels, border, track ID and consistency). `out` keeps its capacity between frames.
void matchCandidates(const PipelineResult& result, std::vector<MatchCandidate>& out);

// SPEC §7 JSON of one SFV: {"length", "width", "area", "flatness", "elongation", "hsv": [h, s, v],
// "normal": [x, y, z], "centroid": [x, y, z]}.
nlohmann::json sfvToJson(const SegmentFeatureVector& sfv);

// SPEC §7 "segments" array of frames.jsonl: label, id, consistent, pixels, touches_border, sfv.
nlohmann::json segmentsToJson(const PipelineResult& result);

// The picture for people (thesis Figure 5-2): segments blended in their track ID's colour with dark
// boundaries; inconsistent segments are tinted red and hatched.
void drawTrackOverlay(const cv::Mat& color, const PipelineResult& result, cv::Mat& out);

}  // namespace segcat
