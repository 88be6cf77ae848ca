#include "segcat/result_copy.hpp"

namespace segcat {

void copyPipelineResult(const PipelineResult& from, PipelineResult& to,
                        std::vector<Detection>& detections) {
  from.segmentation.labels.copyTo(to.segmentation.labels);
  to.segmentation.segments = from.segmentation.segments;
  to.sfvs = from.sfvs;
  to.motion = from.motion;
  to.tracked = from.tracked;
  to.candidates = from.candidates;
  detections.assign(from.detections.begin(), from.detections.end());
  to.detections = std::span<const Detection>(detections.data(), detections.size());
  if (from.objects.empty()) {
    to.objects.release();
  } else {
    from.objects.copyTo(to.objects);
  }
  to.timing_ms = from.timing_ms;
}

}  // namespace segcat
