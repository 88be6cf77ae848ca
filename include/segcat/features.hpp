// Segment Feature Vectors (thesis 4.5, SPEC §4).
#pragma once

#include "segcat/segmentation.hpp"

#include <Eigen/Core>

#include <cstdint>

namespace segcat {

// SPEC §4's reconstruction of the thesis's Table 4.1; 47 bytes on the wire (see serialize()).
struct SegmentFeatureVector {
  float length = 0;      // sqrt(12 λ1), m: extent along the first principal axis
  float width = 0;       // sqrt(12 λ2), m
  float area = 0;        // metric surface area, m²
  float flatness = 0;    // λ3 / (λ1 + λ2 + λ3)
  float elongation = 0;  // λ2 / λ1
  std::uint8_t hue = 0;  // mean colour: hue 0..255 = 0..360°
  std::uint8_t sat = 0;  // 0..255
  std::uint8_t val = 0;  // 0..255
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();    // third eigenvector, towards the camera
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();  // XYZ mean, camera frame, m
};

}  // namespace segcat
