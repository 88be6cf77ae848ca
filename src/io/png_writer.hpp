// PNG encoding of the per-frame images (labels/, objects/, overlay/) with libdeflate: the SUB
// filter on every row and libdeflate's level 1, which encode a 7-Scenes overlay in about half the
// time of OpenCV's fastest PNG preset at the same size (docs/architecture.md "PNG settings").
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

namespace segcat::io {

// True for the types encodePng writes: CV_8UC1, CV_8UC3 (BGR, stored as RGB) and CV_16UC1.
bool pngEncodable(const cv::Mat& image);

// The PNG file of `image` (a pngEncodable type) in `png`. Reuses this thread's buffers and
// compressor, so calls from several threads at once are fine and a warm thread does not allocate
// (`png` keeps its capacity).
void encodePng(const cv::Mat& image, std::vector<std::uint8_t>& png);

}  // namespace segcat::io
