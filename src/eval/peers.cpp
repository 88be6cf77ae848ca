// The segmentation peers of SPEC §8: OpenCV ximgproc GraphSegmentation and PCL's organized
// connected-component segmentation (in the module src/pcl_peer, loaded on first use). Linked into
// eval (and so the benchmarks) only.
#include "segcat/eval_segmentation.hpp"

#include "core/module.hpp"
#include "opencv_extras/opencv_extras_api.hpp"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#ifdef SEGCAT_WITH_PCL
#include "pcl_peer/pcl_peer_abi.h"
#endif

namespace segcat::eval {

void opencvGraphSegment(const RgbdFrame& frame, const OpencvGraphParams& params, cv::Mat& labels) {
  cv::Mat input = frame.color;
  if (params.depth_scale > 0) {
    cv::Mat channels[4];
    cv::Mat color_f;
    frame.color.convertTo(color_f, CV_32F);
    cv::split(color_f, channels);
    channels[3] = frame.depth * params.depth_scale;
    cv::merge(channels, 4, input);
  }
  cv::Mat zero_based;
  std::string error;
  if (!detail::opencvExtras().graphSegment(input, params.sigma, params.k, params.min_size,
                                           zero_based, error)) {
    throw Error("OpenCV GraphSegmentation", error);
  }
  labels.create(frame.color.size(), CV_32S);
  for (int y = 0; y < labels.rows; ++y) {
    const int* in = zero_based.ptr<int>(y);
    const float* z = frame.depth.ptr<float>(y);
    int* out = labels.ptr<int>(y);
    for (int x = 0; x < labels.cols; ++x) out[x] = z[x] > 0 ? in[x] + 1 : 0;
  }
}

#ifdef SEGCAT_WITH_PCL
namespace {

// The PCL peer module (src/pcl_peer), loaded once per process: SEGCAT_PCL_PEER (a path) when set,
// else the build tree's module, else the installed one.
struct PclPeerModule {
  decltype(&segcat_pcl_peer_create) create = nullptr;
  decltype(&segcat_pcl_peer_destroy) destroy = nullptr;
  decltype(&segcat_pcl_peer_segment) segment = nullptr;
};

PclPeerModule loadPclPeerModule() {
  const std::string what = "PCL peer module";
  const detail::Module module = detail::openModule(
      "SEGCAT_PCL_PEER", {SEGCAT_PCL_PEER_BUILD_PATH, SEGCAT_PCL_PEER_INSTALL_PATH}, what);
  auto symbol = [&](const char* name) { return detail::moduleSymbol(module, name, what); };
  const auto version = reinterpret_cast<decltype(&segcat_pcl_peer_abi_version)>(
      symbol("segcat_pcl_peer_abi_version"));
  if (version() != SEGCAT_PCL_PEER_ABI_VERSION) {
    throw Error(module.path, what + " of another segcat build (interface " +
                                 std::to_string(version()) + ", expected " +
                                 std::to_string(SEGCAT_PCL_PEER_ABI_VERSION) + ")");
  }
  PclPeerModule m;
  m.create = reinterpret_cast<decltype(m.create)>(symbol("segcat_pcl_peer_create"));
  m.destroy = reinterpret_cast<decltype(m.destroy)>(symbol("segcat_pcl_peer_destroy"));
  m.segment = reinterpret_cast<decltype(m.segment)>(symbol("segcat_pcl_peer_segment"));
  return m;
}

const PclPeerModule& pclPeerModule() {
  static std::mutex mutex;
  static std::optional<PclPeerModule> module;
  std::lock_guard lock(mutex);
  if (!module) module = loadPclPeerModule();  // a failure is retried by the next call
  return *module;
}

}  // namespace

struct PclOrganizedSegmenter::Impl {
  const PclPeerModule& module = pclPeerModule();
  void* peer = nullptr;
  Impl() : peer(module.create()) {
    if (!peer) throw Error("pcl peer", "out of memory");
  }
  ~Impl() { module.destroy(peer); }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;
};
#else
struct PclOrganizedSegmenter::Impl {};
#endif

PclOrganizedSegmenter::PclOrganizedSegmenter(PclOrganizedParams params)
    : params_(std::move(params)) {
  if (params_.comparator != "euclidean" && params_.comparator != "rgb-plane") {
    throw Error("pcl peer", "comparator must be 'euclidean' or 'rgb-plane'");
  }
#ifdef SEGCAT_WITH_PCL
  impl_ = std::make_unique<Impl>();
#endif
}

PclOrganizedSegmenter::~PclOrganizedSegmenter() = default;

void PclOrganizedSegmenter::segment(const RgbdFrame& frame, cv::Mat& labels) {
#ifdef SEGCAT_WITH_PCL
  if (frame.depth.type() != CV_32F || frame.color.type() != CV_8UC3 ||
      frame.depth.size() != frame.color.size()) {
    throw Error("pcl peer", "needs colour CV_8UC3 and depth CV_32F of one size");
  }
  SegcatPclPeerInput in{};
  in.width = frame.depth.cols;
  in.height = frame.depth.rows;
  in.depth = frame.depth.ptr<float>(0);
  in.depth_step = frame.depth.step[0];
  in.bgr = frame.color.ptr<unsigned char>(0);
  in.bgr_step = frame.color.step[0];
  in.fx = frame.intrinsics.fx;
  in.fy = frame.intrinsics.fy;
  in.cx = frame.intrinsics.cx;
  in.cy = frame.intrinsics.cy;
  in.comparator = params_.comparator == "euclidean" ? 0 : 1;
  in.distance_threshold = params_.distance_threshold;
  in.depth_dependent = params_.depth_dependent ? 1 : 0;
  in.angular_threshold = params_.angular_threshold;
  in.color_threshold = params_.color_threshold;
  in.min_size = params_.min_size;
  labels.create(in.height, in.width, CV_32S);
  SegcatPclPeerTimes times{};
  char error[512] = "";
  if (impl_->module.segment(impl_->peer, &in, labels.ptr<int>(0), &times, error, sizeof error) !=
      0) {
    throw Error("pcl peer", error);
  }
  prepare_ms_ = times.prepare_ms;
  segment_ms_ = times.segment_ms;
#else
  (void)frame;
  (void)labels;
  throw Error("pcl peer", "segcat was built without PCL (SEGCAT_WITH_PCL=OFF)");
#endif
}

}  // namespace segcat::eval

namespace segcat::eval {
namespace json_detail {
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(OpencvGraphParams, sigma, k, min_size, depth_scale)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(PclOrganizedParams, comparator, distance_threshold,
                                                depth_dependent, angular_threshold, color_threshold,
                                                min_size)
}  // namespace json_detail
void to_json(nlohmann::json& j, const OpencvGraphParams& p) {
  json_detail::to_json(j, p);
}
void from_json(const nlohmann::json& j, OpencvGraphParams& p) {
  json_detail::from_json(j, p);
}
void to_json(nlohmann::json& j, const PclOrganizedParams& p) {
  json_detail::to_json(j, p);
}
void from_json(const nlohmann::json& j, PclOrganizedParams& p) {
  json_detail::from_json(j, p);
}
}  // namespace segcat::eval
