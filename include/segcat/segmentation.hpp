// RGB-D segmentation (thesis Chapter 4.1–4.4, SPEC §3).
#pragma once

#include "segcat/core.hpp"

#include <vector>

namespace segcat {

// One segment of a Segmentation; its label is its index + 1.
struct SegmentInfo {
  int pixels = 0;               // number of pixels
  cv::Rect bbox;                // bounding box, px
  bool touches_border = false;  // a pixel lies on the image border
};

// The output of the segmenter: compact labels 1..S, 0 = no depth.
struct Segmentation {
  cv::Mat labels;                     // CV_32S, same size as the frame
  std::vector<SegmentInfo> segments;  // segments[l - 1] describes label l
  int count() const { return static_cast<int>(segments.size()); }
};

}  // namespace segcat
