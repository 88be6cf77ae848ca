// Hand-built frames and label images for the feature and tracking tests (no segmenter involved).
#pragma once

#include "segcat/core.hpp"
#include "segcat/segmentation.hpp"

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <algorithm>

namespace segcat::test {

// Fills segments[] (pixels, bbox, touches_border) from a CV_32S label image with labels 0..S.
inline Segmentation segmentationFromLabels(const cv::Mat& labels) {
  Segmentation seg;
  seg.labels = labels;
  double max_label = 0;
  cv::minMaxLoc(labels, nullptr, &max_label);
  const int count = static_cast<int>(max_label);
  seg.segments.assign(static_cast<std::size_t>(count), SegmentInfo{});
  std::vector<cv::Point> lo(count, cv::Point(labels.cols, labels.rows)),
      hi(count, cv::Point(-1, -1));
  for (int v = 0; v < labels.rows; ++v) {
    for (int u = 0; u < labels.cols; ++u) {
      const int l = labels.at<int>(v, u);
      if (l <= 0) continue;
      SegmentInfo& s = seg.segments[l - 1];
      ++s.pixels;
      lo[l - 1] = {std::min(lo[l - 1].x, u), std::min(lo[l - 1].y, v)};
      hi[l - 1] = {std::max(hi[l - 1].x, u), std::max(hi[l - 1].y, v)};
      if (u == 0 || v == 0 || u == labels.cols - 1 || v == labels.rows - 1) s.touches_border = true;
    }
  }
  for (int l = 0; l < count; ++l) {
    if (seg.segments[l].pixels > 0) seg.segments[l].bbox = cv::Rect(lo[l], hi[l] + cv::Point(1, 1));
  }
  return seg;
}

// A rectangle of `length` x `width` metres centred at `centre`, its sides along the unit vectors
// `along_length` and `along_width`, rendered exactly (ray-plane intersection at each pixel centre)
// into `frame` (depth and colour) and `labels` with `label`; nearer surfaces win.
inline void renderRectangle(const Eigen::Vector3d& centre, const Eigen::Vector3d& along_length,
                            const Eigen::Vector3d& along_width, double length, double width,
                            const cv::Vec3b& bgr, int label, RgbdFrame& frame, cv::Mat& labels) {
  const Intrinsics& k = frame.intrinsics;
  if (frame.depth.empty()) {
    frame.depth = cv::Mat::zeros(k.height, k.width, CV_32F);
    frame.color = cv::Mat(k.height, k.width, CV_8UC3, cv::Scalar(0, 0, 0));
    labels = cv::Mat::zeros(k.height, k.width, CV_32S);
  }
  const Eigen::Vector3d normal = along_length.cross(along_width).normalized();
  const double rho = normal.dot(centre);
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const Eigen::Vector3d ray((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
      const double denom = normal.dot(ray);
      if (std::abs(denom) < 1e-9) continue;
      const double z = rho / denom;
      if (z <= 0) continue;
      const Eigen::Vector3d p = z * ray - centre;
      if (std::abs(p.dot(along_length)) > length / 2 || std::abs(p.dot(along_width)) > width / 2) {
        continue;
      }
      float& d = frame.depth.at<float>(v, u);
      if (d > 0 && d <= z) continue;
      d = static_cast<float>(z);
      frame.color.at<cv::Vec3b>(v, u) = bgr;
      labels.at<int>(v, u) = label;
    }
  }
}

}  // namespace segcat::test
