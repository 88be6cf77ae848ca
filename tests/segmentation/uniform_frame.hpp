// A frame of one colour at one depth, the segmentation tests' building block.
#pragma once

#include "segcat/core.hpp"

#include <opencv2/core.hpp>

namespace segcat::test {

inline RgbdFrame makeFrame(int width, int height, cv::Vec3b color, float depth) {
  RgbdFrame frame;
  frame.color = cv::Mat(height, width, CV_8UC3, cv::Scalar(color[0], color[1], color[2]));
  frame.depth = cv::Mat(height, width, CV_32F, cv::Scalar(depth));
  frame.intrinsics = Intrinsics{}.scaled(width, height);
  return frame;
}

}  // namespace segcat::test
