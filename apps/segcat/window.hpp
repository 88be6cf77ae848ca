// The windows of `segcat learn` and `segcat detect --view`: OpenCV's highgui, called through the
// OpenCV extras module (src/opencv_extras) so that the runs without a window do not link Qt.
#pragma once

#include <opencv2/highgui.hpp>  // the cv::WINDOW_* and cv::EVENT_* constants only

#include <string>

#include "core/module.hpp"
#include "opencv_extras/opencv_extras_api.hpp"
#include "segcat/core.hpp"

namespace segcat::cli::window {

// cv::namedWindow; Error naming the window when it cannot be made.
inline void open(const std::string& name, int flags) {
  std::string error;
  if (!detail::opencvExtras().windowOpen(name, flags, error)) {
    throw Error(name, "cannot open the window: " + error);
  }
}
inline void close(const std::string& name) {
  detail::opencvExtras().windowClose(name);
}
inline void show(const std::string& name, const cv::Mat& image) {
  detail::opencvExtras().windowShow(name, image);
}
inline int waitKey(int delay_ms) {
  return detail::opencvExtras().windowWaitKey(delay_ms);
}
inline bool visible(const std::string& name) {
  return detail::opencvExtras().windowVisible(name);
}
inline void onMouse(const std::string& name, void (*callback)(int, int, int, int, void*),
                    void* user) {
  detail::opencvExtras().windowOnMouse(name, callback, user);
}

}  // namespace segcat::cli::window
