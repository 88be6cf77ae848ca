// The OpenCV extras module (opencv_extras_api.hpp): thin wrappers that catch OpenCV's exceptions.
#include <opencv2/highgui.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <opencv2/ximgproc/segmentation.hpp>

#include <memory>

#include "opencv_extras/opencv_extras_api.hpp"

namespace {

using segcat::opencv_extras::Api;

bool decode(const std::vector<std::uint8_t>& bytes, int flags, cv::Mat& image, std::string& error) {
  try {
    cv::imdecode(bytes, flags, &image);
  } catch (const cv::Exception& e) {
    error = e.err;
    return false;
  }
  return !image.empty();  // empty without an exception: not an image (error stays empty)
}

bool write(const std::string& file, const cv::Mat& image, const std::vector<int>& params,
           std::string& error) {
  try {
    if (cv::imwrite(file, image, params)) return true;
    error = "cannot write image";
  } catch (const cv::Exception& e) {
    error = "cannot write image: " + e.err;
  }
  return false;
}

void* videoOpen(const std::string& file, int fourcc, double fps, cv::Size size) {
  try {
    auto writer = std::make_unique<cv::VideoWriter>();
    if (writer->open(file, cv::CAP_FFMPEG, fourcc, fps, size, true)) return writer.release();
  } catch (const cv::Exception&) {
  }
  return nullptr;
}

void videoWrite(void* writer, const cv::Mat& bgr) {
  try {
    static_cast<cv::VideoWriter*>(writer)->write(bgr);
  } catch (const cv::Exception&) {
  }
}

void videoClose(void* writer) {
  delete static_cast<cv::VideoWriter*>(writer);
}

bool windowOpen(const std::string& name, int flags, std::string& error) {
  try {
    cv::namedWindow(name, flags);
    return true;
  } catch (const cv::Exception& e) {
    error = e.err;
    return false;
  }
}

void windowClose(const std::string& name) {
  try {
    cv::destroyWindow(name);
  } catch (const cv::Exception&) {
  }
}

void windowShow(const std::string& name, const cv::Mat& image) {
  try {
    cv::imshow(name, image);
  } catch (const cv::Exception&) {
  }
}

int windowWaitKey(int delay_ms) {
  try {
    return cv::waitKey(delay_ms);
  } catch (const cv::Exception&) {
    return -1;
  }
}

bool windowVisible(const std::string& name) {
  try {
    return cv::getWindowProperty(name, cv::WND_PROP_VISIBLE) > 0;
  } catch (const cv::Exception&) {
    return false;
  }
}

void windowOnMouse(const std::string& name, void (*callback)(int, int, int, int, void*),
                   void* user) {
  try {
    cv::setMouseCallback(name, callback, user);
  } catch (const cv::Exception&) {
  }
}

bool graphSegment(const cv::Mat& image, double sigma, float k, int min_size, cv::Mat& labels,
                  std::string& error) {
  try {
    cv::ximgproc::segmentation::createGraphSegmentation(sigma, k, min_size)
        ->processImage(image, labels);
    return true;
  } catch (const cv::Exception& e) {
    error = e.err;
    return false;
  }
}

const Api kApi{segcat::opencv_extras::kAbiVersion,
               decode,
               write,
               videoOpen,
               videoWrite,
               videoClose,
               windowOpen,
               windowClose,
               windowShow,
               windowWaitKey,
               windowVisible,
               windowOnMouse,
               graphSegment};

}  // namespace

extern "C" __attribute__((visibility("default"))) const Api* segcat_opencv_extras_api() {
  return &kApi;
}
