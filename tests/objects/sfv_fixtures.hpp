// A flat rectangular panel's SFV, shared by the object tests (matcher, learner, store).
#pragma once

#include "segcat/features.hpp"

#include <cstdint>

namespace segcat::test {

inline SegmentFeatureVector panelSfv(float length, float width, Eigen::Vector3f centroid,
                                     std::uint8_t hue, std::uint8_t sat, std::uint8_t val,
                                     Eigen::Vector3f normal = {0, 0, -1}) {
  SegmentFeatureVector s;
  s.length = length;
  s.width = width;
  s.area = length * width;
  s.flatness = 0.001f;
  s.elongation = width / length;
  s.hue = hue;
  s.sat = sat;
  s.val = val;
  s.normal = normal.normalized();
  s.centroid = centroid;
  return s;
}

}  // namespace segcat::test
