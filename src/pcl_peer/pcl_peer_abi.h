// The C interface of the PCL peer module (libsegcat_pcl_peer.so). eval::PclOrganizedSegmenter
// loads it with dlopen when a PCL peer is first built, so that PCL's segmentation, features,
// filters and search libraries (~35 MB of resident relocations and code) are mapped only by the
// runs that compare against PCL, not by every segcat process (docs/architecture.md, "PCL peer").
// Plain C types only: the module links PCL and OpenCV's core, nothing of segcat.
#pragma once

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SEGCAT_PCL_PEER_ABI_VERSION 1

struct SegcatPclPeerInput {
  int width;
  int height;
  const float* depth;  // metres, 0 or NaN = no reading
  size_t depth_step;   // bytes per row
  const unsigned char* bgr;
  size_t bgr_step;  // bytes per row
  double fx, fy, cx, cy;
  int comparator;  // 0 = Euclidean, 1 = RGB plane coefficient
  float distance_threshold;
  int depth_dependent;
  float angular_threshold;
  float color_threshold;
  int min_size;
};

struct SegcatPclPeerTimes {
  double prepare_ms;  // building the cloud (and the normals)
  double segment_ms;  // PCL's OrganizedConnectedComponentSegmentation
};

int segcat_pcl_peer_abi_version(void);
void* segcat_pcl_peer_create(void);
void segcat_pcl_peer_destroy(void* peer);
// Writes width·height labels (row-major, 1-based, 0 = no depth or below min_size). Returns 0, or
// -1 with a NUL-terminated message in `error`.
int segcat_pcl_peer_segment(void* peer, const struct SegcatPclPeerInput* input, int* labels,
                            struct SegcatPclPeerTimes* times, char* error, size_t error_size);

#ifdef __cplusplus
}
#endif
