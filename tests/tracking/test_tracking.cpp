#include "label_fixtures.hpp"
#include "segcat/features.hpp"
#include "segcat/tracking.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cstring>
#include <set>

namespace segcat {
namespace {

using test::segmentationFromLabels;

// A synthetic scene: fronto-parallel rectangles at different depths and colours, rendered
// into a frame, its labels and its SFVs. `shift` moves the whole image right by that many px.
struct Scene {
  struct Rect {
    cv::Rect box;  // px
    float depth;   // m
    cv::Vec3b bgr;
  };
  std::vector<Rect> rects;
};

struct Frame {
  RgbdFrame rgbd;
  Segmentation seg;
  std::vector<SegmentFeatureVector> sfvs;
};

Frame render(const Scene& scene, int shift = 0, int width = 640, int height = 480) {
  Frame f;
  f.rgbd.intrinsics = Intrinsics{}.scaled(width, height);
  f.rgbd.depth = cv::Mat::zeros(height, width, CV_32F);
  f.rgbd.color = cv::Mat::zeros(height, width, CV_8UC3);
  cv::Mat labels = cv::Mat::zeros(height, width, CV_32S);
  int label = 0;
  for (const Scene::Rect& r : scene.rects) {
    const cv::Rect box = (r.box + cv::Point(shift, 0)) & cv::Rect(0, 0, width, height);
    ++label;
    if (box.empty()) continue;
    f.rgbd.depth(box).setTo(r.depth);
    f.rgbd.color(box).setTo(cv::Scalar(r.bgr[0], r.bgr[1], r.bgr[2]));
    labels(box).setTo(label);
  }
  // Compact labels 1..S over the rectangles that are visible.
  std::vector<int> compact(scene.rects.size() + 1, 0);
  int next = 0;
  for (int v = 0; v < height; ++v) {
    int* row = labels.ptr<int>(v);
    for (int u = 0; u < width; ++u) {
      if (row[u] == 0) continue;
      int& c = compact[static_cast<std::size_t>(row[u])];
      if (c == 0) c = ++next;
      row[u] = c;
    }
  }
  f.seg = segmentationFromLabels(labels);
  FeatureExtractor extractor;
  extractor.extract(f.rgbd, f.seg, f.sfvs);
  return f;
}

Scene office() {
  return Scene{{
      {{0, 0, 640, 200}, 3.0f, {200, 200, 190}},    // wall
      {{0, 200, 640, 280}, 2.0f, {60, 80, 100}},    // floor-ish
      {{100, 60, 120, 300}, 2.6f, {30, 30, 160}},   // door
      {{380, 150, 160, 200}, 2.2f, {150, 60, 20}},  // cabinet
      {{300, 260, 40, 30}, 1.8f, {20, 200, 20}},    // small box
      {{560, 20, 60, 40}, 2.9f, {240, 240, 240}},   // sheet of paper
  }};
}

TrackedFrame trackOne(ParticleTracker& tracker, const Frame& f) {
  TrackedFrame out;
  tracker.track(f.seg, f.sfvs, out);
  EXPECT_EQ(out.segments.size(), f.sfvs.size());
  return out;
}

TEST(PairScore, IsOneForEqualAndFallsWithTheDifference) {
  const Frame f = render(office());
  const TrackerParams params = withThesisFeatures();  // length takes part
  const SegmentFeatureVector& a = f.sfvs[2];
  SegmentFeatureVector longer = a;
  longer.length *= 2.0f;
  EXPECT_EQ(pairScore(a, longer, TrackerParams{}), 1.0);  // the defaults leave the shape out
  EXPECT_DOUBLE_EQ(pairScore(a, a, params), 1.0);
  SegmentFeatureVector b = a;
  double last = 1.0;
  for (float d : {0.01f, 0.05f, 0.2f, 0.5f}) {
    b.length = a.length + d;
    const double s = pairScore(a, b, params);
    EXPECT_LT(s, last);
    last = s;
  }
  // σ = β·|μ|: a length 5 % off is one σ, erfc(1/√2) = 0.3173.
  b = a;
  b.length = a.length * 1.05f;
  EXPECT_NEAR(pairScore(a, b, params), 0.3173, 0.002);
  // Hue wraps around: 250 and 5 are 11 steps apart.
  b = a;
  SegmentFeatureVector c = a;
  b.hue = 250;
  c.hue = 5;
  b.sat = c.sat = 255;
  EXPECT_NEAR(pairScore(b, c, params), std::erfc(11.0 / (8.0 * std::sqrt(2.0))), 1e-6);
  // Only the features that take part count.
  TrackerParams shape_only = params;
  shape_only.use_color = false;
  shape_only.use_centroid = false;
  b = a;
  b.hue = static_cast<std::uint8_t>(a.hue + 100);
  b.centroid.x() += 1.0f;
  EXPECT_DOUBLE_EQ(pairScore(a, b, shape_only), 1.0);
  EXPECT_LT(pairScore(a, b, params), 1e-6);
}

TEST(ParticleTracker, StaticSequenceKeepsEveryIdAndBecomesConsistentAfterL) {
  const Frame f = render(office());
  ParticleTracker tracker;
  const TrackedFrame first = trackOne(tracker, f);
  std::set<std::int64_t> ids;
  for (const TrackedSegment& t : first.segments) {
    ids.insert(t.id);
    EXPECT_FALSE(t.consistent);
    EXPECT_EQ(t.mean_lifetime, 1.0f);
  }
  EXPECT_EQ(ids.size(), first.segments.size());
  TrackedFrame t;
  for (int i = 1; i < 12; ++i) {
    t = trackOne(tracker, f);
    for (std::size_t s = 0; s < t.segments.size(); ++s) {
      EXPECT_EQ(t.segments[s].id, first.segments[s].id) << "frame " << i << " segment " << s;
      EXPECT_EQ(t.segments[s].label, static_cast<int>(s) + 1);
      // Lifetime i + 1 on particles whose cell lies inside one segment; a particle of a cell on a
      // boundary restarts at 1 whenever it lands on the other side.
      EXPECT_LE(t.segments[s].mean_lifetime, static_cast<float>(i + 1));
      if (i + 1 <= 3) {
        EXPECT_FALSE(t.segments[s].consistent) << "frame " << i;
      }
    }
    // The wall's cells (rows 0..199, columns 0..99) all lie inside it: exactly i + 1 there, so
    // consistent from the (L+1)-th frame on.
    EXPECT_EQ(t.segments[0].consistent, i + 1 > 3);
  }
  for (const TrackedSegment& s : t.segments) EXPECT_TRUE(s.consistent) << "segment " << s.label;
  EXPECT_GT(t.segments[0].mean_lifetime, 10.0f);
}

TEST(ParticleTracker, MovingSequenceKeepsTheIdsOfLargeSurfaces) {
  // The image pans 4 px per frame for 40 frames (the small box and the paper leave the view).
  Scene scene = office();
  ParticleTracker tracker;
  const Frame f0 = render(scene, 0);
  const TrackedFrame t0 = trackOne(tracker, f0);
  TrackedFrame t;
  for (int i = 1; i <= 40; ++i) {
    const Frame f = render(scene, -4 * i);
    t = trackOne(tracker, f);
    // The large surfaces keep their label order here (wall 1, floor 2, door 3, cabinet 4).
    for (int s = 0; s < 4; ++s) {
      ASSERT_EQ(t.segments[static_cast<std::size_t>(s)].id,
                t0.segments[static_cast<std::size_t>(s)].id)
          << "frame " << i << " segment " << s;
    }
  }
  for (int s = 0; s < 4; ++s) EXPECT_TRUE(t.segments[static_cast<std::size_t>(s)].consistent);
}

TEST(ParticleTracker, SceneCutGivesNewIds) {
  ParticleTracker tracker;
  const Frame a = render(office());
  TrackedFrame before;
  for (int i = 0; i < 6; ++i) before = trackOne(tracker, a);
  const Frame b = render(Scene{{
      {{0, 0, 320, 480}, 1.2f, {10, 10, 250}},
      {{320, 0, 320, 240}, 4.5f, {250, 10, 250}},
      {{320, 240, 320, 240}, 0.8f, {10, 250, 250}},
  }});
  const TrackedFrame after = trackOne(tracker, b);
  std::set<std::int64_t> old_ids;
  for (const TrackedSegment& t : before.segments) old_ids.insert(t.id);
  for (const TrackedSegment& t : after.segments) {
    EXPECT_EQ(old_ids.count(t.id), 0u) << "segment " << t.label << " kept an old ID";
    EXPECT_FALSE(t.consistent);
    EXPECT_EQ(t.mean_lifetime, 1.0f);
  }
}

TEST(ParticleTracker, SplitSegmentGivesTheSmallerPartANewId) {
  // One ID must not bleed into two segments: a strip splits off the wall, the wall (larger) keeps
  // its ID, the strip's particles also vote for it but find it taken.
  ParticleTracker tracker;
  const Frame whole = render(Scene{{{{0, 0, 640, 480}, 2.0f, {100, 100, 100}}}});
  TrackedFrame t0;
  for (int i = 0; i < 5; ++i) t0 = trackOne(tracker, whole);
  const Frame split = render(Scene{
      {{{0, 0, 608, 480}, 2.0f, {100, 100, 100}}, {{608, 0, 32, 480}, 2.0f, {100, 100, 100}}}});
  const TrackedFrame t1 = trackOne(tracker, split);
  ASSERT_EQ(t1.segments.size(), 2u);
  EXPECT_EQ(t1.segments[0].id, t0.segments[0].id);
  EXPECT_NE(t1.segments[1].id, t0.segments[0].id);
  EXPECT_TRUE(t1.segments[0].consistent);
  EXPECT_FALSE(t1.segments[1].consistent);
}

TEST(ParticleTracker, SameSeedGivesTheSameIdsAndLifetimes) {
  auto run = [](std::uint32_t seed) {
    TrackerParams params;
    params.seed = seed;
    ParticleTracker tracker(params);
    std::vector<float> lifetimes;
    std::vector<std::int64_t> ids;
    for (int i = 0; i < 15; ++i) {
      // Thin strips (narrower than a cell) make the result depend on where particles land.
      Scene scene = office();
      for (int k = 0; k < 8; ++k) {
        scene.rects.push_back(
            {{20 + 70 * k, 420, 3, 50}, 1.5f, {static_cast<unsigned char>(30 * k), 90, 200}});
      }
      const TrackedFrame t = trackOne(tracker, render(scene, -3 * i));
      for (const TrackedSegment& s : t.segments) {
        lifetimes.push_back(s.mean_lifetime);
        ids.push_back(s.id);
      }
    }
    return std::make_pair(lifetimes, ids);
  };
  EXPECT_EQ(run(7), run(7));
  EXPECT_NE(run(7).first, run(8).first);
}

TEST(ParticleTracker, ZeroOneAndParticleFreeSegments) {
  ParticleTracker tracker;
  // No segment at all.
  const Frame empty = render(Scene{});
  TrackedFrame t = trackOne(tracker, empty);
  EXPECT_TRUE(t.segments.empty());
  // One segment covering everything.
  const Frame one = render(Scene{{{{0, 0, 640, 480}, 2.0f, {50, 60, 70}}}});
  for (int i = 0; i < 5; ++i) t = trackOne(tracker, one);
  ASSERT_EQ(t.segments.size(), 1u);
  EXPECT_TRUE(t.segments[0].consistent);
  EXPECT_EQ(t.segments[0].particles, 80 * 60);
  // Segments of 1 and 2 px (smaller than a cell, so usually without a particle): an ID, unique,
  // never consistent.
  Scene tiny = office();
  tiny.rects.push_back({{5, 470, 1, 1}, 1.0f, {0, 0, 255}});
  tiny.rects.push_back({{633, 5, 2, 1}, 1.0f, {0, 255, 0}});
  std::set<std::int64_t> seen;
  for (int i = 0; i < 10; ++i) {
    const Frame f = render(tiny);
    t = trackOne(tracker, f);
    std::set<std::int64_t> ids;
    for (const TrackedSegment& s : t.segments) {
      EXPECT_GE(s.id, 1);
      ids.insert(s.id);
      if (s.particles == 0) {
        EXPECT_FALSE(s.consistent);
        EXPECT_EQ(s.mean_lifetime, 0.0f);
      }
    }
    EXPECT_EQ(ids.size(), t.segments.size());
    int tiny_segments = 0;
    for (const TrackedSegment& s : t.segments) {
      if (f.seg.segments[static_cast<std::size_t>(s.label - 1)].pixels > 2) continue;
      ++tiny_segments;
      EXPECT_FALSE(s.consistent);
    }
    EXPECT_EQ(tiny_segments, 2);
  }
}

TEST(ParticleTracker, OtherResolutionsAndBadInput) {
  ParticleTracker tracker;
  const Frame small = render(Scene{{{{0, 0, 320, 240}, 2.0f, {50, 60, 70}}}}, 0, 320, 240);
  TrackedFrame t;
  for (int i = 0; i < 5; ++i) t = trackOne(tracker, small);
  EXPECT_EQ(t.segments[0].particles, 40 * 30);  // one per 8x8 cell at any resolution
  EXPECT_TRUE(t.segments[0].consistent);
  const Frame odd = render(Scene{{{{0, 0, 100, 75}, 2.0f, {50, 60, 70}}}}, 0, 100, 75);
  t = trackOne(tracker, odd);
  EXPECT_EQ(t.segments[0].particles, 13 * 10);  // partial cells at the right and bottom
  // A resolution change starts over.
  t = trackOne(tracker, render(office()));
  EXPECT_FALSE(t.segments[0].consistent);
  Frame f = render(office());
  f.sfvs.pop_back();
  EXPECT_THROW(tracker.track(f.seg, f.sfvs, t), Error);
  f = render(office());
  f.seg.labels.setTo(99);
  EXPECT_THROW(tracker.track(f.seg, f.sfvs, t), Error);
  TrackerParams bad;
  bad.cell_size = 0;
  EXPECT_THROW(ParticleTracker{bad}, Error);
}

// Today's image-space tracker (thesis 5.1.1, no depth or motion passed) on a fixed moving sequence
// with thin strips, hashed over every segment's ID, lifetime, consistency and particle count. The
// hash was recorded with the tracker before motion compensation existed: `none` stays bit for bit.
TEST(ParticleTracker, ImageSpacePathReproducesTheRecordedResultBitForBit) {
  ParticleTracker tracker;
  std::uint64_t hash = 1469598103934665603ull;  // FNV-1a
  auto mix = [&hash](std::uint64_t v) {
    for (int b = 0; b < 8; ++b) {
      hash ^= (v >> (8 * b)) & 0xffu;
      hash *= 1099511628211ull;
    }
  };
  for (int i = 0; i < 30; ++i) {
    Scene scene = office();
    for (int k = 0; k < 8; ++k) {
      scene.rects.push_back(
          {{20 + 70 * k, 420, 3, 50}, 1.5f, {static_cast<unsigned char>(30 * k), 90, 200}});
    }
    // Pans 5 px per frame, jumping back 60 px after frame 19.
    const TrackedFrame t = trackOne(tracker, render(scene, i < 20 ? -5 * i : 60 - 5 * i));
    for (const TrackedSegment& s : t.segments) {
      float lifetime = s.mean_lifetime;
      std::uint32_t bits = 0;
      std::memcpy(&bits, &lifetime, sizeof bits);
      mix(static_cast<std::uint64_t>(s.label));
      mix(static_cast<std::uint64_t>(s.id));
      mix(bits);
      mix(s.consistent ? 1u : 0u);
      mix(static_cast<std::uint64_t>(s.particles));
    }
  }
  EXPECT_EQ(hash, 7069180604964593957ull);
}

}  // namespace
}  // namespace segcat
