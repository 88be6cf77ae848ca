// The segmentation peers of SPEC §8: OpenCV ximgproc GraphSegmentation and PCL's organized
// connected-component segmentation. Linked into eval (and so the benchmarks) only.
#include "segcat/eval_segmentation.hpp"

#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc/segmentation.hpp>

#include <chrono>
#include <cmath>
#include <limits>

#ifdef SEGCAT_WITH_PCL
#include <pcl/features/integral_image_normal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/euclidean_cluster_comparator.h>
#include <pcl/segmentation/organized_connected_component_segmentation.h>
#include <pcl/segmentation/rgb_plane_coefficient_comparator.h>
#endif

namespace segcat::eval {

void opencvGraphSegment(const RgbdFrame& frame, const OpencvGraphParams& params, cv::Mat& labels) {
  auto segmenter =
      cv::ximgproc::segmentation::createGraphSegmentation(params.sigma, params.k, params.min_size);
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
  segmenter->processImage(input, zero_based);
  labels.create(frame.color.size(), CV_32S);
  for (int y = 0; y < labels.rows; ++y) {
    const int* in = zero_based.ptr<int>(y);
    const float* z = frame.depth.ptr<float>(y);
    int* out = labels.ptr<int>(y);
    for (int x = 0; x < labels.cols; ++x) out[x] = z[x] > 0 ? in[x] + 1 : 0;
  }
}

#ifdef SEGCAT_WITH_PCL
struct PclOrganizedSegmenter::Impl {
  using Point = pcl::PointXYZRGBA;
  pcl::PointCloud<Point>::Ptr cloud{new pcl::PointCloud<Point>};
  pcl::PointCloud<pcl::Normal>::Ptr normals{new pcl::PointCloud<pcl::Normal>};
  pcl::PointCloud<pcl::Label> labels;
  std::vector<pcl::PointIndices> components;
  std::vector<float> plane_d;
};
#else
struct PclOrganizedSegmenter::Impl {};
#endif

PclOrganizedSegmenter::PclOrganizedSegmenter(PclOrganizedParams params)
    : params_(std::move(params)), impl_(std::make_unique<Impl>()) {
  if (params_.comparator != "euclidean" && params_.comparator != "rgb-plane") {
    throw Error("pcl peer", "comparator must be 'euclidean' or 'rgb-plane'");
  }
}

PclOrganizedSegmenter::~PclOrganizedSegmenter() = default;

void PclOrganizedSegmenter::segment(const RgbdFrame& frame, cv::Mat& labels) {
#ifdef SEGCAT_WITH_PCL
  using Clock = std::chrono::steady_clock;
  auto start = Clock::now();
  using Point = Impl::Point;
  const int w = frame.depth.cols, h = frame.depth.rows;
  auto& cloud = *impl_->cloud;
  cloud.resize(static_cast<std::size_t>(w) * h);
  cloud.width = static_cast<std::uint32_t>(w);
  cloud.height = static_cast<std::uint32_t>(h);
  cloud.is_dense = false;
  const Intrinsics& k = frame.intrinsics;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int y = 0; y < h; ++y) {
    const float* z = frame.depth.ptr<float>(y);
    const cv::Vec3b* c = frame.color.ptr<cv::Vec3b>(y);
    for (int x = 0; x < w; ++x) {
      Point& p = cloud[static_cast<std::size_t>(y) * w + x];
      p.b = c[x][0];
      p.g = c[x][1];
      p.r = c[x][2];
      p.a = 255;
      if (z[x] > 0) {
        p.x = static_cast<float>((x - k.cx) * z[x] / k.fx);
        p.y = static_cast<float>((y - k.cy) * z[x] / k.fy);
        p.z = z[x];
      } else {
        p.x = p.y = p.z = nan;
      }
    }
  }
  pcl::Comparator<Point>::Ptr comparator;
  if (params_.comparator == "euclidean") {
    auto c = std::make_shared<pcl::EuclideanClusterComparator<Point, pcl::Label>>();
    c->setInputCloud(impl_->cloud);
    c->setDistanceThreshold(params_.distance_threshold, params_.depth_dependent);
    comparator = c;
  } else {
    pcl::IntegralImageNormalEstimation<Point, pcl::Normal> ne;
    ne.setNormalEstimationMethod(ne.AVERAGE_3D_GRADIENT);
    ne.setMaxDepthChangeFactor(0.02f);
    ne.setNormalSmoothingSize(10.0f);
    ne.setInputCloud(impl_->cloud);
    ne.compute(*impl_->normals);
    impl_->plane_d.resize(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const auto& n = (*impl_->normals)[i];
      impl_->plane_d[i] =
          -(n.normal_x * cloud[i].x + n.normal_y * cloud[i].y + n.normal_z * cloud[i].z);
    }
    auto c = std::make_shared<pcl::RGBPlaneCoefficientComparator<Point, pcl::Normal>>();
    c->setInputCloud(impl_->cloud);
    c->setInputNormals(impl_->normals);
    c->setPlaneCoeffD(impl_->plane_d);
    c->setAngularThreshold(params_.angular_threshold);
    c->setDistanceThreshold(params_.distance_threshold, params_.depth_dependent);
    c->setColorThreshold(params_.color_threshold);
    comparator = c;
  }
  const auto prepared = Clock::now();
  prepare_ms_ = std::chrono::duration<double, std::milli>(prepared - start).count();
  pcl::OrganizedConnectedComponentSegmentation<Point, pcl::Label> segmentation(comparator);
  segmentation.setInputCloud(impl_->cloud);
  impl_->components.clear();
  // segment() fills only new label entries with "invalid" (labels.resize(n, invalid)): a label
  // cloud kept from the previous frame would leave stale labels that index past its run table
  // (wrong components, or a crash with the RGB-plane comparator). Start from an empty one.
  impl_->labels.clear();
  segmentation.segment(impl_->labels, impl_->components);
  segment_ms_ = std::chrono::duration<double, std::milli>(Clock::now() - prepared).count();

  labels.create(h, w, CV_32S);
  labels.setTo(0);
  int* out = labels.ptr<int>(0);
  int next = 0;
  for (const auto& component : impl_->components) {
    if (static_cast<int>(component.indices.size()) < params_.min_size) continue;
    ++next;
    for (int i : component.indices) out[i] = frame.depth.ptr<float>(0)[i] > 0 ? next : 0;
  }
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
