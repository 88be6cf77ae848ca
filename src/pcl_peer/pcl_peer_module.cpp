// The PCL segmentation peer (SPEC §8) as a loadable module: pcl::OrganizedConnectedComponent-
// Segmentation with PCL's Euclidean or RGB-plane comparator on the back-projected organized cloud.
// Loaded by eval::PclOrganizedSegmenter (src/eval/peers.cpp) through pcl_peer_abi.h.
#include "pcl_peer_abi.h"

#include <pcl/features/integral_image_normal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/euclidean_cluster_comparator.h>
#include <pcl/segmentation/organized_connected_component_segmentation.h>
#include <pcl/segmentation/rgb_plane_coefficient_comparator.h>

#include <chrono>
#include <cstdio>
#include <exception>
#include <limits>
#include <memory>
#include <vector>

namespace {

// Buffers kept from one frame to the next.
struct Peer {
  using Point = pcl::PointXYZRGBA;
  pcl::PointCloud<Point>::Ptr cloud{new pcl::PointCloud<Point>};
  pcl::PointCloud<pcl::Normal>::Ptr normals{new pcl::PointCloud<pcl::Normal>};
  pcl::PointCloud<pcl::Label> labels;
  std::vector<pcl::PointIndices> components;
  std::vector<float> plane_d;
};

const float* depthRow(const SegcatPclPeerInput& in, int y) {
  return reinterpret_cast<const float*>(reinterpret_cast<const unsigned char*>(in.depth) +
                                        static_cast<std::size_t>(y) * in.depth_step);
}

void segment(Peer& peer, const SegcatPclPeerInput& in, int* out, SegcatPclPeerTimes& times) {
  using Clock = std::chrono::steady_clock;
  using Point = Peer::Point;
  const auto start = Clock::now();
  const int w = in.width, h = in.height;
  auto& cloud = *peer.cloud;
  cloud.resize(static_cast<std::size_t>(w) * h);
  cloud.width = static_cast<std::uint32_t>(w);
  cloud.height = static_cast<std::uint32_t>(h);
  cloud.is_dense = false;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int y = 0; y < h; ++y) {
    const float* z = depthRow(in, y);
    const unsigned char* c = in.bgr + static_cast<std::size_t>(y) * in.bgr_step;
    for (int x = 0; x < w; ++x) {
      Point& p = cloud[static_cast<std::size_t>(y) * w + x];
      p.b = c[3 * x];
      p.g = c[3 * x + 1];
      p.r = c[3 * x + 2];
      p.a = 255;
      if (z[x] > 0) {
        p.x = static_cast<float>((x - in.cx) * z[x] / in.fx);
        p.y = static_cast<float>((y - in.cy) * z[x] / in.fy);
        p.z = z[x];
      } else {
        p.x = p.y = p.z = nan;
      }
    }
  }
  pcl::Comparator<Point>::Ptr comparator;
  if (in.comparator == 0) {
    auto c = std::make_shared<pcl::EuclideanClusterComparator<Point, pcl::Label>>();
    c->setInputCloud(peer.cloud);
    c->setDistanceThreshold(in.distance_threshold, in.depth_dependent != 0);
    comparator = c;
  } else {
    pcl::IntegralImageNormalEstimation<Point, pcl::Normal> ne;
    ne.setNormalEstimationMethod(ne.AVERAGE_3D_GRADIENT);
    ne.setMaxDepthChangeFactor(0.02f);
    ne.setNormalSmoothingSize(10.0f);
    ne.setInputCloud(peer.cloud);
    ne.compute(*peer.normals);
    peer.plane_d.resize(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const auto& n = (*peer.normals)[i];
      peer.plane_d[i] =
          -(n.normal_x * cloud[i].x + n.normal_y * cloud[i].y + n.normal_z * cloud[i].z);
    }
    auto c = std::make_shared<pcl::RGBPlaneCoefficientComparator<Point, pcl::Normal>>();
    c->setInputCloud(peer.cloud);
    c->setInputNormals(peer.normals);
    c->setPlaneCoeffD(peer.plane_d);
    c->setAngularThreshold(in.angular_threshold);
    c->setDistanceThreshold(in.distance_threshold, in.depth_dependent != 0);
    c->setColorThreshold(in.color_threshold);
    comparator = c;
  }
  const auto prepared = Clock::now();
  times.prepare_ms = std::chrono::duration<double, std::milli>(prepared - start).count();
  pcl::OrganizedConnectedComponentSegmentation<Point, pcl::Label> segmentation(comparator);
  segmentation.setInputCloud(peer.cloud);
  peer.components.clear();
  // segment() fills only new label entries with "invalid" (labels.resize(n, invalid)): a label
  // cloud kept from the previous frame would leave stale labels that index past its run table
  // (wrong components, or a crash with the RGB-plane comparator). Start from an empty one.
  peer.labels.clear();
  segmentation.segment(peer.labels, peer.components);
  times.segment_ms = std::chrono::duration<double, std::milli>(Clock::now() - prepared).count();

  std::fill(out, out + static_cast<std::size_t>(w) * h, 0);
  int next = 0;
  for (const auto& component : peer.components) {
    if (static_cast<int>(component.indices.size()) < in.min_size) continue;
    ++next;
    for (int i : component.indices) out[i] = depthRow(in, i / w)[i % w] > 0 ? next : 0;
  }
}

}  // namespace

extern "C" {

__attribute__((visibility("default"))) int segcat_pcl_peer_abi_version(void) {
  return SEGCAT_PCL_PEER_ABI_VERSION;
}

__attribute__((visibility("default"))) void* segcat_pcl_peer_create(void) {
  try {
    return new Peer;
  } catch (...) {
    return nullptr;
  }
}

__attribute__((visibility("default"))) void segcat_pcl_peer_destroy(void* peer) {
  delete static_cast<Peer*>(peer);
}

__attribute__((visibility("default"))) int segcat_pcl_peer_segment(void* peer,
                                                                   const SegcatPclPeerInput* input,
                                                                   int* labels,
                                                                   SegcatPclPeerTimes* times,
                                                                   char* error, size_t error_size) {
  try {
    segment(*static_cast<Peer*>(peer), *input, labels, *times);
    return 0;
  } catch (const std::exception& e) {
    std::snprintf(error, error_size, "%s", e.what());
  } catch (...) {
    std::snprintf(error, error_size, "unknown error in PCL");
  }
  return -1;
}

}  // extern "C"
