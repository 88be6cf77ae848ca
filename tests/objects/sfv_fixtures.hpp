// A flat rectangular panel's SFV, shared by the object tests (matcher, learner, store).
#pragma once

#include "segcat/features.hpp"
#include "segcat/objects.hpp"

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

// A segment of a hand-built frame as the Matcher and learner see it; track_id < 0 = the label.
inline MatchCandidate matchCandidate(int label, const SegmentFeatureVector& sfv, int pixels,
                                     bool consistent = true, std::int64_t track_id = -1,
                                     bool touches_border = false) {
  MatchCandidate c;
  c.label = label;
  c.sfv = sfv;
  c.pixels = pixels;
  c.consistent = consistent;
  c.touches_border = touches_border;
  c.track_id = track_id < 0 ? label : track_id;
  return c;
}

// The σ floors the hand-built matcher and learner cases were written for (our first choice, before
// the 5× tuned on the synthetic tours): the tests pin the algorithm, not the tuned defaults.
inline TemplateParams unitFloors() {
  TemplateParams p;
  p.length_floor = 0.04;
  p.width_floor = 0.04;
  p.area_floor = 0.02;
  p.size_relative_floor = 0.10;
  p.flatness_floor = 0.01;
  p.elongation_floor = 0.06;
  p.hue_floor = 10.0;
  p.sat_floor = 16.0;
  p.val_floor = 20.0;
  p.distance_floor = 0.04;
  p.distance_relative_floor = 0.10;
  p.normal_dot_floor = 0.08;
  return p;
}

inline MatcherParams unitMatcherParams() {
  MatcherParams p;
  p.sigma = unitFloors();
  p.category_sigma.clear();  // the same floors for every category, whatever its name
  return p;
}

}  // namespace segcat::test
