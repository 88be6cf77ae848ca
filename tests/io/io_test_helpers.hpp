// Small helpers shared by the reader tests.
#pragma once

#include "segcat/io.hpp"

#include <opencv2/core.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace segcat::test {

// Every frame of a source.
inline std::vector<RgbdFrame> readAll(FrameSource& source) {
  std::vector<RgbdFrame> frames;
  RgbdFrame frame;
  while (source.next(frame)) {
    frames.push_back(frame);
    frame = RgbdFrame();  // fresh buffers: frames keep their own pixels
  }
  return frames;
}

// Median of the valid (> 0) depth pixels, metres.
inline double medianDepth(const cv::Mat& depth) {
  std::vector<float> valid;
  for (int r = 0; r < depth.rows; ++r) {
    for (int c = 0; c < depth.cols; ++c) {
      if (depth.at<float>(r, c) > 0) valid.push_back(depth.at<float>(r, c));
    }
  }
  if (valid.empty()) return 0.0;
  std::nth_element(valid.begin(), valid.begin() + valid.size() / 2, valid.end());
  return valid[valid.size() / 2];
}

// True when the depth image has no NaN/inf/negative value.
inline bool depthIsClean(const cv::Mat& depth) {
  for (int r = 0; r < depth.rows; ++r) {
    for (int c = 0; c < depth.cols; ++c) {
      const float z = depth.at<float>(r, c);
      if (!std::isfinite(z) || z < 0) return false;
    }
  }
  return true;
}

inline void writeText(const std::filesystem::path& file, const std::string& text) {
  std::filesystem::create_directories(file.parent_path());
  std::ofstream(file) << text;
}

}  // namespace segcat::test
