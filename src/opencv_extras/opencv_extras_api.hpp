// The interface of the OpenCV extras module (libsegcat_opencv_extras.so): OpenCV's image codecs
// for the formats segcat does not decode itself (TIFF, PNM, BMP, EXR, ...), its video writer, its
// windows and the ximgproc GraphSegmentation peer. Those OpenCV modules pull in ~300 shared
// libraries (FFmpeg, GStreamer, GDAL, Qt) whose dynamic linking costs a quarter of a second at
// the start of any process that links them; in the module, only the runs that use them pay it. The
// module and segcat are built together (same compiler, same OpenCV), so the table passes C++ types;
// kAbiVersion guards against a module of another build. No function throws: failures return false
// or null with the reason in `error`.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace segcat::opencv_extras {

inline constexpr int kAbiVersion = 1;

struct Api {
  int abi_version = kAbiVersion;
  // cv::imdecode with cv::IMREAD_* flags; false with an empty `error` when it is not an image.
  bool (*decode)(const std::vector<std::uint8_t>& bytes, int flags, cv::Mat& image,
                 std::string& error) = nullptr;
  // cv::imwrite (format from the file's extension) with cv::IMWRITE_* parameters.
  bool (*write)(const std::string& file, const cv::Mat& image, const std::vector<int>& params,
                std::string& error) = nullptr;
  // cv::VideoWriter through FFmpeg: open (null on failure), write one BGR frame, close.
  void* (*videoOpen)(const std::string& file, int fourcc, double fps, cv::Size size) = nullptr;
  void (*videoWrite)(void* writer, const cv::Mat& bgr) = nullptr;
  void (*videoClose)(void* writer) = nullptr;
  // highgui, as cv::namedWindow (cv::WINDOW_* flags), destroyWindow, imshow, waitKey,
  // getWindowProperty(WND_PROP_VISIBLE) > 0 and setMouseCallback.
  bool (*windowOpen)(const std::string& name, int flags, std::string& error) = nullptr;
  void (*windowClose)(const std::string& name) = nullptr;
  void (*windowShow)(const std::string& name, const cv::Mat& image) = nullptr;
  int (*windowWaitKey)(int delay_ms) = nullptr;
  bool (*windowVisible)(const std::string& name) = nullptr;
  void (*windowOnMouse)(const std::string& name, void (*callback)(int, int, int, int, void*),
                        void* user) = nullptr;
  // cv::ximgproc::segmentation::GraphSegmentation::processImage: zero-based CV_32S labels.
  bool (*graphSegment)(const cv::Mat& image, double sigma, float k, int min_size, cv::Mat& labels,
                       std::string& error) = nullptr;
};

}  // namespace segcat::opencv_extras

extern "C" const segcat::opencv_extras::Api* segcat_opencv_extras_api();
