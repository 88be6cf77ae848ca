// Live OpenNI2 cameras (Kinect, Xtion, ...) through Debian's libOpenNI2: openni2:// or
// openni2://DEVICE_URI. Depth is registered to colour by the device when it can.
#include "io/detail.hpp"

#if SEGCAT_WITH_OPENNI2
#include <OpenNI.h>
#endif

#include <opencv2/imgproc.hpp>

#include <cmath>

#if SEGCAT_WITH_OPENNI2 && defined(__SANITIZE_ADDRESS__)
// Debian's OpenNI2 PrimeSense drivers leak a few hundred bytes while enumerating devices; this hook
// of LeakSanitizer (linked into every binary that can open OpenNI2) keeps sanitizer runs about our
// own code. Read by the sanitizer runtime only.
extern "C" const char* __lsan_default_suppressions() {
  return "leak:libPSLink.so\nleak:libPS1080.so\nleak:libOniFile.so\nleak:libDummyDevice.so\n";
}
// ...without a statistics block on stderr (errors stay one line).
extern "C" const char* __lsan_default_options() {
  return "print_suppressions=0";
}
#endif

namespace segcat::io {

#if SEGCAT_WITH_OPENNI2

namespace {

constexpr const char* kNoDetail = "no further detail from OpenNI2";

std::string openniError() {
  const char* text = openni::OpenNI::getExtendedError();
  std::string message = text != nullptr ? text : "";
  while (!message.empty() && (message.back() == '\n' || message.back() == ' ')) message.pop_back();
  for (char& c : message) {
    if (c == '\n' || c == '\t' || c == '\r') c = ' ';  // errors are one line
  }
  message.erase(0, message.find_first_not_of(' '));
  if (message.find_first_not_of(' ') == std::string::npos) message.clear();
  return message.empty() ? kNoDetail : message;
}

// Prefers 640x480 at 30 Hz in the given pixel format.
void chooseMode(openni::VideoStream& stream, openni::PixelFormat format) {
  const auto& modes = stream.getSensorInfo().getSupportedVideoModes();
  int best = -1;
  for (int i = 0; i < modes.getSize(); ++i) {
    if (modes[i].getPixelFormat() != format) continue;
    const bool vga = modes[i].getResolutionX() == 640 && modes[i].getResolutionY() == 480;
    if (best < 0 || (vga && modes[i].getFps() == 30)) best = i;
  }
  if (best >= 0) stream.setVideoMode(modes[best]);
}

class OpenNI2Source final : public FrameSource {
 public:
  explicit OpenNI2Source(const std::string& uri) : name_("openni2://" + uri) {
    if (openni::OpenNI::initialize() != openni::STATUS_OK) {
      const std::string reason =
          "no OpenNI2 device found: OpenNI2 initialisation failed: " + openniError();
      throw Error(name_, reason);
    }
    try {
      open(uri);
    } catch (...) {
      close();
      throw;
    }
  }
  ~OpenNI2Source() override { close(); }
  OpenNI2Source(const OpenNI2Source&) = delete;
  OpenNI2Source& operator=(const OpenNI2Source&) = delete;

  bool next(RgbdFrame& frame) override {
    if (depth_stream_.readFrame(&depth_frame_) != openni::STATUS_OK ||
        color_stream_.readFrame(&color_frame_) != openni::STATUS_OK) {
      throw Error(name_, "reading a frame failed: " + openniError());
    }
    const double units =
        depth_frame_.getVideoMode().getPixelFormat() == openni::PIXEL_FORMAT_DEPTH_100_UM ? 1e-4
                                                                                          : 1e-3;
    const cv::Mat raw(depth_frame_.getHeight(), depth_frame_.getWidth(), CV_16UC1,
                      const_cast<void*>(depth_frame_.getData()),
                      static_cast<std::size_t>(depth_frame_.getStrideInBytes()));
    raw.convertTo(depth_metres_, CV_32F, units);  // 0 stays 0 = no reading
    const cv::Mat rgb(color_frame_.getHeight(), color_frame_.getWidth(), CV_8UC3,
                      const_cast<void*>(color_frame_.getData()),
                      static_cast<std::size_t>(color_frame_.getStrideInBytes()));
    cv::cvtColor(rgb, frame.color, cv::COLOR_RGB2BGR);
    if (depth_metres_.size() != frame.color.size()) {
      cv::resize(depth_metres_, frame.depth, frame.color.size(), 0, 0, cv::INTER_NEAREST);
    } else {
      depth_metres_.copyTo(frame.depth);
    }
    // Registered to colour: the colour camera's field of view gives the focal length.
    const int w = frame.color.cols, h = frame.color.rows;
    const double hfov = color_stream_.getHorizontalFieldOfView();
    const double vfov = color_stream_.getVerticalFieldOfView();
    frame.intrinsics = {w / (2.0 * std::tan(hfov / 2.0)),
                        h / (2.0 * std::tan(vfov / 2.0)),
                        (w - 1) / 2.0,
                        (h - 1) / 2.0,
                        w,
                        h};
    frame.timestamp = static_cast<double>(depth_frame_.getTimestamp()) * 1e-6;
    frame.world_from_camera.reset();
    frame.name = std::to_string(index_);
    frame.index = index_++;
    return true;
  }

  std::optional<std::size_t> size() const override { return std::nullopt; }
  std::string name() const override { return name_; }
  std::string format() const override { return "openni2"; }
  std::string intrinsicsOrigin() const override { return "the colour stream's field of view"; }

 private:
  void open(const std::string& uri) {
    if (uri.empty()) {
      openni::Array<openni::DeviceInfo> devices;
      openni::OpenNI::enumerateDevices(&devices);
      if (devices.getSize() == 0) {
        const std::string detail = openniError();
        throw Error(name_,
                    "no OpenNI2 device found: " +
                        (detail == kNoDetail ? std::string("none attached (0 devices enumerated)")
                                             : detail));
      }
    }
    if (device_.open(uri.empty() ? openni::ANY_DEVICE : uri.c_str()) != openni::STATUS_OK) {
      throw Error(name_, "no OpenNI2 device found: " + openniError());
    }
    if (depth_stream_.create(device_, openni::SENSOR_DEPTH) != openni::STATUS_OK ||
        color_stream_.create(device_, openni::SENSOR_COLOR) != openni::STATUS_OK) {
      throw Error(name_, "the device has no depth and colour streams: " + openniError());
    }
    chooseMode(depth_stream_, openni::PIXEL_FORMAT_DEPTH_1_MM);
    chooseMode(color_stream_, openni::PIXEL_FORMAT_RGB888);
    if (color_stream_.getVideoMode().getPixelFormat() != openni::PIXEL_FORMAT_RGB888) {
      throw Error(name_, "the colour stream offers no RGB888 mode");
    }
    if (device_.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR)) {
      device_.setImageRegistrationMode(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR);
    }
    device_.setDepthColorSyncEnabled(true);
    if (depth_stream_.start() != openni::STATUS_OK || color_stream_.start() != openni::STATUS_OK) {
      throw Error(name_, "cannot start the streams: " + openniError());
    }
  }

  void close() {
    if (depth_stream_.isValid()) {
      depth_stream_.stop();
      depth_stream_.destroy();
    }
    if (color_stream_.isValid()) {
      color_stream_.stop();
      color_stream_.destroy();
    }
    if (device_.isValid()) device_.close();
    // No OpenNI::shutdown(): it unloads the driver plugins, whose allocations then leak
    // (LeakSanitizer reports them from unloaded modules). initialize() is idempotent, so the
    // drivers simply stay loaded for the life of the process.
  }

  std::string name_;
  openni::Device device_;
  openni::VideoStream depth_stream_, color_stream_;
  openni::VideoFrameRef depth_frame_, color_frame_;
  cv::Mat depth_metres_;
  int index_ = 0;
};

}  // namespace

std::unique_ptr<FrameSource> openOpenNI2(const std::string& uri, const SourceOptions&) {
  return std::make_unique<OpenNI2Source>(uri);
}
#else
std::unique_ptr<FrameSource> openOpenNI2(const std::string& uri, const SourceOptions&) {
  throw Error("openni2://" + uri, "live cameras need segcat built with OpenNI2 (libopenni2-dev)");
}
#endif

}  // namespace segcat::io
