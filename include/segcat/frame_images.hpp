// The per-frame images of an output folder (labels/, objects/, overlay/), written from any thread:
// the stream runner encodes several frames at once (docs/architecture.md "The stream runner").
#pragma once

#include "segcat/output.hpp"

#include <opencv2/core.hpp>

#include <filesystem>
#include <vector>

namespace segcat {

// Writes one OutputFolder's frame images into its staging folder, exactly as OutputFolder's
// writeLabels/writeObjects/writeOverlay do (same files, bytes and errors), but without shared
// scratch buffers: calls for different frames may run concurrently. The folder must outlive it.
// The PNGs are encoded with libdeflate (the SUB filter, level 1; docs/architecture.md "PNG
// settings").
class FrameImageWriter {
 public:
  explicit FrameImageWriter(const OutputFolder& folder) : staging_(folder.staging()) {}
  // labels/NNNNNN.png from CV_32S or CV_16U labels; `scratch16` is the caller's buffer.
  void writeLabels(int frame, const cv::Mat& labels, cv::Mat& scratch16) const;
  // objects/NNNNNN.png from a CV_16U (or CV_32S) mask.
  void writeObjects(int frame, const cv::Mat& mask, cv::Mat& scratch16) const;
  // overlay/NNNNNN.png from a CV_8UC3 picture.
  void writeOverlay(int frame, const cv::Mat& bgr) const;

 private:
  std::filesystem::path staging_;
};

}  // namespace segcat
