// Learning a template from ground truth for the detection tests: the object's large segments in the
// first frame (selected from its instance mask), followed by TemplateLearner through the frames.
#pragma once

#include "segcat/objects.hpp"
#include "segcat/pipeline.hpp"

#include <opencv2/core.hpp>

namespace segcat::test {

// `next(frame, instances)` delivers the next frame and its CV_16U instance mask (false at the
// end). Segments of `instance` with at least `min_pixels` pixels in the first frame are the STs:
// small fragments of an object are not stable enough to follow. Learns over at most `frames`.
template <class NextFrame>
ObjectTemplate learnFromTruth(NextFrame next, int instance, int frames, int min_pixels = 400) {
  Pipeline pipeline;
  std::vector<MatchCandidate> candidates;
  RgbdFrame frame;
  cv::Mat instances;
  if (!next(frame, instances)) return {};
  const PipelineResult& first = pipeline.process(frame);
  std::vector<int> labels;
  for (int label : selectInMask(first.segmentation, instances == instance, 0.5, "truth")) {
    if (first.segmentation.segments[static_cast<std::size_t>(label) - 1].pixels >= min_pixels) {
      labels.push_back(label);
    }
  }
  matchCandidates(first, candidates);
  TemplateLearner learner(candidates, labels, frame.world_from_camera);
  for (int i = 1; i < frames && next(frame, instances); ++i) {
    matchCandidates(pipeline.process(frame), candidates);
    if (learner.addFrame(candidates, frame.world_from_camera) ==
        TemplateLearner::Status::kStopped) {
      break;
    }
  }
  return learner.objectTemplate();
}

}  // namespace segcat::test
