#include "segcat/objects.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>

namespace segcat {
namespace {

SegmentFeatureVector sfv(float length, float width, float area, std::uint8_t hue = 0) {
  SegmentFeatureVector s;
  s.length = length;
  s.width = width;
  s.area = area;
  s.flatness = 0.002f;
  s.elongation = width / length;
  s.hue = hue;
  s.sat = 100;
  s.val = 150;
  return s;
}

TEST(RunningStats, MeanAndPopulationStdOfKnownSamples) {
  RunningStats s;
  for (double x : {1.0, 2.0, 3.0, 4.0}) s.add(x);
  EXPECT_EQ(s.count(), 4);
  EXPECT_DOUBLE_EQ(s.mean(), 2.5);
  EXPECT_DOUBLE_EQ(s.variance(), 1.25);
  EXPECT_DOUBLE_EQ(s.stddev(), std::sqrt(1.25));
}

TEST(RunningStats, OneSampleHasZeroSpread) {
  RunningStats s;
  s.add(0.7);
  EXPECT_DOUBLE_EQ(s.mean(), 0.7);
  EXPECT_DOUBLE_EQ(s.stddev(), 0.0);
}

TEST(RunningStats, StableWithALargeOffset) {
  // The naive Σx² − n·mean² formula loses every digit here.
  RunningStats s;
  for (double x : {1e9 + 4.0, 1e9 + 7.0, 1e9 + 13.0, 1e9 + 16.0}) s.add(x);
  EXPECT_DOUBLE_EQ(s.mean(), 1e9 + 10.0);
  EXPECT_NEAR(s.variance(), 22.5, 1e-6);
}

TEST(RunningStats, MergeEqualsAddingEverything) {
  RunningStats all, a, b;
  const double xs[] = {0.3, 1.7, 2.2, 5.0, -1.0, 0.4, 8.8};
  for (int i = 0; i < 7; ++i) {
    all.add(xs[i]);
    (i < 3 ? a : b).add(xs[i]);
  }
  a.merge(b);
  EXPECT_EQ(a.count(), 7);
  EXPECT_NEAR(a.mean(), all.mean(), 1e-12);
  EXPECT_NEAR(a.stddev(), all.stddev(), 1e-12);
  RunningStats empty;
  empty.merge(all);
  EXPECT_DOUBLE_EQ(empty.mean(), all.mean());
}

TEST(RunningStats, FromSummaryRestoresTheAccumulator) {
  RunningStats s;
  for (double x : {2.0, 4.0, 9.0}) s.add(x);
  RunningStats r = RunningStats::fromSummary(s.count(), s.mean(), s.stddev());
  EXPECT_EQ(r.count(), 3);
  EXPECT_NEAR(r.mean(), s.mean(), 1e-12);
  EXPECT_NEAR(r.stddev(), s.stddev(), 1e-12);
  r.add(1.0);
  s.add(1.0);
  EXPECT_NEAR(r.stddev(), s.stddev(), 1e-12);
}

TEST(CircularStats, HueMeanWrapsAroundZero) {
  CircularStats h;
  h.add(250.0);  // −6
  h.add(6.0);    // +6
  EXPECT_NEAR(std::min(h.mean(), 256.0 - h.mean()), 0.0, 1e-9);
  // Two samples at ±θ: R = cos θ, circular std sqrt(−2 ln cos θ) ≈ θ.
  const double theta = 6.0 * 2.0 * std::numbers::pi / 256.0;
  const double expected =
      std::sqrt(-2.0 * std::log(std::cos(theta))) * 256.0 / (2.0 * std::numbers::pi);
  EXPECT_NEAR(h.stddev(), expected, 1e-9);
  EXPECT_NEAR(h.stddev(), 6.0, 0.05);  // a linear mean of 250 and 6 would be 128
}

TEST(CircularStats, IdenticalSamplesAndRoundTrip) {
  CircularStats h;
  for (int i = 0; i < 5; ++i) h.add(100.0);
  EXPECT_NEAR(h.mean(), 100.0, 1e-9);
  EXPECT_NEAR(h.stddev(), 0.0, 1e-5);
  CircularStats one;
  one.add(0.0);  // resultant length exactly 1: the spread is +0, not −0 ("± -0.000" in a listing)
  EXPECT_EQ(one.stddev(), 0.0);
  EXPECT_FALSE(std::signbit(one.stddev()));
  CircularStats g;
  for (double x : {10.0, 14.0, 20.0}) g.add(x);
  const CircularStats r = CircularStats::fromSummary(g.count(), g.mean(), g.stddev());
  EXPECT_NEAR(r.mean(), g.mean(), 1e-9);
  EXPECT_NEAR(r.stddev(), g.stddev(), 1e-9);
}

TEST(HueDistance, IsCircular) {
  EXPECT_DOUBLE_EQ(hueDistance(250, 6), 12.0);
  EXPECT_DOUBLE_EQ(hueDistance(6, 250), 12.0);
  EXPECT_DOUBLE_EQ(hueDistance(0, 128), 128.0);
  EXPECT_DOUBLE_EQ(hueDistance(40, 60), 20.0);
}

TEST(SegmentTemplate, StatisticsPerFeature) {
  SegmentTemplate st;
  st.add(sfv(1.0f, 0.5f, 0.5f, 250));
  st.add(sfv(2.0f, 0.5f, 1.0f, 6));
  EXPECT_EQ(st.samples(), 2);
  EXPECT_NEAR(st.mean(kLength), 1.5, 1e-7);
  EXPECT_NEAR(st.stddev(kLength), 0.5, 1e-7);
  EXPECT_NEAR(st.mean(kWidth), 0.5, 1e-7);
  EXPECT_NEAR(st.stddev(kWidth), 0.0, 1e-7);
  EXPECT_NEAR(st.mean(kArea), 0.75, 1e-7);
  EXPECT_NEAR(st.mean(kElongation), 0.375, 1e-7);
  EXPECT_NEAR(st.stddev(kElongation), 0.125, 1e-7);
  EXPECT_NEAR(hueDistance(st.mean(kHue), 0.0), 0.0, 1e-9);
  EXPECT_NEAR(st.stddev(kHue), 6.0, 0.05);
  EXPECT_DOUBLE_EQ(st.mean(kSat), 100.0);
  EXPECT_DOUBLE_EQ(st.mean(kVal), 150.0);
}

TEST(ObjectTemplate, EdgeIndexIsABijectionOnPairs) {
  for (int n = 2; n <= 6; ++n) {
    std::set<int> seen;
    for (int a = 0; a < n; ++a) {
      for (int b = a + 1; b < n; ++b) {
        const int e = ObjectTemplate::edgeIndex(a, b, n);
        EXPECT_EQ(e, ObjectTemplate::edgeIndex(b, a, n));
        EXPECT_GE(e, 0);
        EXPECT_LT(e, n * (n - 1) / 2);
        seen.insert(e);
      }
    }
    EXPECT_EQ(static_cast<int>(seen.size()), n * (n - 1) / 2);
  }
}

TEST(ObjectTemplate, SamplesFillSegmentAndEdgeTemplates) {
  ObjectTemplate t(3);
  EXPECT_EQ(t.edges.size(), 3u);
  for (int k = 0; k < 2; ++k) {
    SegmentFeatureVector a = sfv(0.5f, 0.4f, 0.2f), b = sfv(0.6f, 0.4f, 0.24f),
                         c = sfv(0.7f, 0.4f, 0.28f);
    a.normal = {0, 0, -1};
    b.normal = {0, 0, -1};
    c.normal = {0, -1, 0};
    a.centroid = {0, 0, 2};
    b.centroid = {0, 0.3f + 0.1f * k, 2};  // distance 0.3 then 0.4
    c.centroid = {0.4f, 0, 2};
    const SegmentFeatureVector frame[] = {a, b, c};
    t.addSample(frame);
  }
  EXPECT_EQ(t.samples(), 2);
  EXPECT_NEAR(t.edge(0, 1).mean(kDistance), 0.35, 1e-6);
  EXPECT_NEAR(t.edge(0, 1).stddev(kDistance), 0.05, 1e-6);
  EXPECT_NEAR(t.edge(1, 0).mean(kNormalDot), 1.0, 1e-6);
  EXPECT_NEAR(t.edge(0, 2).mean(kDistance), 0.4, 1e-6);
  EXPECT_NEAR(t.edge(0, 2).mean(kNormalDot), 0.0, 1e-6);
  EXPECT_NEAR(t.segments[2].mean(kLength), 0.7, 1e-6);
  const SegmentFeatureVector wrong[] = {sfv(1, 1, 1)};
  EXPECT_THROW(t.addSample(wrong), Error);
  ObjectTemplate other(2);
  EXPECT_THROW(t.merge(other), Error);
}

}  // namespace
}  // namespace segcat
