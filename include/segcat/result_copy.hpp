// Deep copies of a Pipeline's per-frame result, so the stream runner can hand a frame's result to
// the writer threads while the Pipeline goes on with the next frame.
#pragma once

#include "segcat/pipeline.hpp"

#include <vector>

namespace segcat {

// Copies every member of `from` into `to`, reusing `to`'s buffers (no allocation once they have
// grown to a frame's size): the label image and the objects mask are copied pixel by pixel, the
// detections into `detections`, which `to.detections` then points at. `to` stays valid after the
// Pipeline's next process() call.
void copyPipelineResult(const PipelineResult& from, PipelineResult& to,
                        std::vector<Detection>& detections);

}  // namespace segcat
