// The benchmarks' template stores: 5 categories, 9 templates, 17 STs (door; file cabinet ×2;
// chair ×4; refrigerator; paper), each learned from 30 jittered samples of hand-sized parts; and
// stores of 1 to 20 categories made from them (issue 12's scaling table).
#pragma once

#include "segcat/objects.hpp"

#include <random>
#include <string>
#include <vector>

namespace segcat::bench {

inline SegmentFeatureVector part(float length, float width, std::uint8_t hue, std::uint8_t sat,
                                 std::uint8_t val, Eigen::Vector3f normal,
                                 Eigen::Vector3f centroid) {
  SegmentFeatureVector s;
  s.length = length;
  s.width = width;
  s.area = length * width;
  s.flatness = 0.002f;
  s.elongation = width / length;
  s.hue = hue;
  s.sat = sat;
  s.val = val;
  s.normal = normal.normalized();
  s.centroid = centroid;
  return s;
}

inline ObjectTemplate learned(std::vector<SegmentFeatureVector> parts, std::mt19937& rng) {
  ObjectTemplate t(static_cast<int>(parts.size()));
  std::normal_distribution<float> noise(0.0f, 0.01f);
  for (int k = 0; k < 30; ++k) {
    std::vector<SegmentFeatureVector> sample = parts;
    for (auto& s : sample) {
      s.length += noise(rng);
      s.width += noise(rng);
      s.centroid += Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
    }
    t.addSample(sample);
  }
  return t;
}

// 5 categories, 9 templates, 17 STs: door, file cabinet (2), chair (4), refrigerator, paper.
inline TemplateStore fiveCategories() {
  std::mt19937 rng(1);
  const Eigen::Vector3f f{0, 0, -1}, up{0, -1, 0};
  TemplateStore store;
  store.category("door").templates.push_back(
      learned({part(2.0f, 0.9f, 20, 90, 150, f, {0, 0, 3})}, rng));
  auto& cabinet = store.category("file_cabinet");
  cabinet.templates.push_back(learned({part(0.45f, 0.28f, 150, 20, 140, f, {0, 0, 2}),
                                       part(0.45f, 0.28f, 150, 20, 140, f, {0, 0.3f, 2}),
                                       part(0.45f, 0.28f, 150, 20, 140, f, {0, 0.6f, 2})},
                                      rng));
  cabinet.templates.push_back(learned({part(0.80f, 0.30f, 150, 20, 140, f, {0, 0, 2}),
                                       part(0.80f, 0.30f, 150, 20, 140, f, {0, 0.32f, 2})},
                                      rng));
  auto& chair = store.category("chair");
  for (int k = 0; k < 4; ++k) {
    const float s = 0.40f + 0.03f * k;
    chair.templates.push_back(learned({part(s, s, 170, 120, 60, up, {0, 0.3f, 2}),
                                       part(s + 0.1f, s, 170, 120, 60, f, {0, 0, 2.2f})},
                                      rng));
  }
  store.category("refrigerator")
      .templates.push_back(learned({part(1.1f, 0.7f, 30, 10, 220, f, {0, -0.3f, 2.5f}),
                                    part(0.6f, 0.7f, 30, 10, 220, f, {0, 0.6f, 2.5f})},
                                   rng));
  store.category("paper").templates.push_back(
      learned({part(0.28f, 0.216f, 40, 10, 235, f, {0, 0, 1.5f})}, rng));
  return store;
}

// `count` categories: the first `count` of fiveCategories() as they are, and beyond five, copies of
// those five ("door_2", ...) whose parts are 10 % larger and 20 hue steps further on per round, so
// that every category is matched against each frame as a distinct one.
inline TemplateStore categories(int count) {
  const TemplateStore five = fiveCategories();
  TemplateStore store;
  for (int k = 0; k < count; ++k) {
    const Category& source = five.categories[static_cast<std::size_t>(k % 5)];
    const int round = k / 5;
    Category& copy =
        store.category(round == 0 ? source.name : source.name + "_" + std::to_string(round + 1));
    if (round == 0) {
      copy.templates = source.templates;
      continue;
    }
    std::mt19937 rng(static_cast<unsigned>(k + 1));
    for (const ObjectTemplate& t : source.templates) {
      std::vector<SegmentFeatureVector> parts;
      for (const SegmentTemplate& st : t.segments) {
        const float grow = 1.0f + 0.1f * static_cast<float>(round);
        parts.push_back(part(
            static_cast<float>(st.mean(kLength)) * grow, static_cast<float>(st.mean(kWidth)) * grow,
            static_cast<std::uint8_t>((static_cast<int>(st.mean(kHue)) + 20 * round) % 256),
            static_cast<std::uint8_t>(st.mean(kSat)), static_cast<std::uint8_t>(st.mean(kVal)),
            {0, 0, -1}, {0, 0.3f * static_cast<float>(parts.size()), 2}));
      }
      copy.templates.push_back(learned(std::move(parts), rng));
    }
  }
  return store;
}

}  // namespace segcat::bench
