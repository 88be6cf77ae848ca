#include "segcat/objects.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include "sfv_fixtures.hpp"

#include <algorithm>
#include <cmath>

namespace segcat {
namespace {

using test::unitFloors;
using test::unitMatcherParams;

SegmentFeatureVector makeSfv(float length, float width, std::uint8_t hue, Eigen::Vector3f normal,
                             Eigen::Vector3f centroid) {
  return test::panelSfv(length, width, centroid, hue, 80, 160, normal);
}

MatchCandidate candidate(int label, const SegmentFeatureVector& s, int pixels = 1000) {
  return test::matchCandidate(label, s, pixels);
}

// A template learned from one frame of `parts` (all features at the samples' values).
ObjectTemplate learnFrom(const std::vector<SegmentFeatureVector>& parts) {
  ObjectTemplate t(static_cast<int>(parts.size()));
  t.addSample(parts);
  t.addSample(parts);
  return t;
}

const Eigen::Vector3f kFacing{0, 0, -1};
const Eigen::Vector3f kUp{0, -1, 0};

SegmentFeatureVector paper(Eigen::Vector3f at) {
  return makeSfv(0.28f, 0.216f, 40, kFacing, at);
}
SegmentFeatureVector seat(Eigen::Vector3f at) {
  return makeSfv(0.45f, 0.42f, 170, kUp, at);
}
SegmentFeatureVector back(Eigen::Vector3f at) {
  return makeSfv(0.50f, 0.40f, 170, kFacing, at);
}
SegmentFeatureVector door(Eigen::Vector3f at) {
  return makeSfv(2.0f, 0.9f, 20, kFacing, at);
}

TemplateStore paperAndChair() {
  TemplateStore store;
  store.category("paper").templates.push_back(learnFrom({paper({0, 0, 1.5f})}));
  store.category("chair").templates.push_back(
      learnFrom({seat({0, 0.3f, 2.0f}), back({0, 0.0f, 2.2f})}));  // distance ≈ 0.36 m
  return store;
}

TEST(SegmentMatchScore, IsTheProductOfErfcTerms) {
  ObjectTemplate t = learnFrom({paper({0, 0, 1})});
  TemplateParams p = unitFloors();
  SegmentFeatureVector s = paper({0, 0, 1});
  EXPECT_DOUBLE_EQ(segmentMatchScore(t.segments[0], s, p), 1.0);
  // Length off by exactly one effective σ (floor: max(0.04, 0.1·0.28) = 0.04 m).
  s.length += 0.04f;
  const double expected = std::erfc(1.0 / std::sqrt(2.0));
  EXPECT_NEAR(segmentMatchScore(t.segments[0], s, p), expected, 1e-5);
  // Hue is circular: 40 → 40 − 256.
  SegmentFeatureVector wrapped = paper({0, 0, 1});
  ObjectTemplate red = learnFrom({makeSfv(0.28f, 0.216f, 2, kFacing, {0, 0, 1})});
  wrapped.hue = 252;  // 6 steps away across 0
  EXPECT_NEAR(segmentMatchScore(red.segments[0], wrapped, p),
              std::erfc(6.0 / (p.hue_floor * std::sqrt(2.0))), 1e-5);
  p.use_hue = false;
  EXPECT_NEAR(segmentMatchScore(red.segments[0], wrapped, p), 1.0, 1e-12);
}

SegmentFeatureVector at(SegmentFeatureVector s, float height) {
  s.height = height;
  return s;
}

SegmentFeatureVector tilted(SegmentFeatureVector s, float tilt) {
  s.tilt = tilt;
  return s;
}

// The features known only with gravity: the height above the floor (σ = max(learned 0,
// height_floor 0.1, height_length_share 0.5 × length 0.5) = 0.25 m; a panel at a door's top, 1.9
// m, is no chair back) and the tilt from the horizontal (σ = tilt_floor, 15° here; an upright
// panel, 88°, is no level seat).
struct GravityFeatureCase {
  const char* name;
  int feature;
  float learned;     // the template's value
  float one_sigma;   // one effective σ from it
  float far;         // another object's value
  double far_score;  // the score stays below this there
};

class GravityFeatureMatch : public testing::TestWithParam<GravityFeatureCase> {
 protected:
  SegmentFeatureVector with(SegmentFeatureVector s, float value) const {
    return GetParam().feature == kHeight ? at(s, value) : tilted(s, value);
  }
};

TEST_P(GravityFeatureMatch, TakesPartWhereTemplateAndSegmentHaveIt) {
  const GravityFeatureCase& c = GetParam();
  TemplateParams p = unitFloors();
  p.tilt_floor = 15.0;
  const SegmentFeatureVector panel = back({0, 0, 2});
  const ObjectTemplate t = learnFrom({with(panel, c.learned)});
  ASSERT_TRUE(t.segments[0].has(c.feature));
  EXPECT_NEAR(t.segments[0].mean(c.feature), c.learned, 1e-6);
  EXPECT_DOUBLE_EQ(segmentMatchScore(t.segments[0], with(panel, c.learned), p), 1.0);
  EXPECT_NEAR(segmentMatchScore(t.segments[0], with(panel, c.one_sigma), p),
              std::erfc(1.0 / std::sqrt(2.0)), 1e-5);
  EXPECT_LT(segmentMatchScore(t.segments[0], with(panel, c.far), p), c.far_score);
  const auto factors = segmentMatchFactors(t.segments[0], with(panel, c.far), p);
  EXPECT_EQ(factors[c.feature], *std::min_element(factors.begin(), factors.end()));
  // Unknown on either side, or switched off: the other features alone.
  EXPECT_DOUBLE_EQ(segmentMatchScore(t.segments[0], panel, p), 1.0);
  const ObjectTemplate without = learnFrom({panel});
  EXPECT_FALSE(without.segments[0].has(c.feature));
  EXPECT_TRUE(std::isnan(without.segments[0].mean(c.feature)));
  EXPECT_DOUBLE_EQ(segmentMatchScore(without.segments[0], with(panel, c.far), p), 1.0);
  TemplateParams off = p;
  (c.feature == kHeight ? off.use_height : off.use_tilt) = false;
  EXPECT_DOUBLE_EQ(segmentMatchScore(t.segments[0], with(panel, c.far), off), 1.0);
}

TEST_P(GravityFeatureMatch, AValueOffTheTemplatesRejectsTheSegmentUnlessItIsUnknown) {
  const GravityFeatureCase& c = GetParam();
  TemplateStore store;
  store.category("chair").templates.push_back(learnFrom({with(back({0, 0, 2}), c.learned)}));
  Matcher matcher(store, unitMatcherParams());
  const std::vector<MatchCandidate> frame = {candidate(1, with(back({-1, 0, 3}), c.far)),
                                             candidate(2, with(back({1, 0, 3}), c.learned))};
  const auto found = matcher.match(frame, std::nullopt);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].labels, std::vector<int>{2});
  const std::vector<MatchCandidate> unknown = {candidate(1, back({-1, 0, 3}))};
  EXPECT_EQ(matcher.match(unknown, std::nullopt).size(), 1u);
}

INSTANTIATE_TEST_SUITE_P(
    Matcher, GravityFeatureMatch,
    testing::Values(GravityFeatureCase{"Height", kHeight, 0.82f, 1.07f, 1.9f, 1e-4},  // 4.3 σ
                    GravityFeatureCase{"Tilt", kTilt, 2.0f, 17.0f, 88.0f, 1e-8}),     // 5.7 σ
    [](const auto& info) { return std::string(info.param.name); });

TEST(SegmentMatchScore, FactorsNameTheFeatureThatFails) {
  ObjectTemplate t = learnFrom({paper({0, 0, 1})});
  TemplateParams p = unitFloors();
  p.use_sat = false;
  SegmentFeatureVector s = paper({0, 0, 1});
  s.length += 0.08f;  // two effective σ (floor 0.04 m)
  s.sat = 0;          // unused: factor 1 however far off
  const auto factors = segmentMatchFactors(t.segments[0], s, p);
  EXPECT_NEAR(factors[kLength], std::erfc(2.0 / std::sqrt(2.0)), 1e-5);
  EXPECT_DOUBLE_EQ(factors[kSat], 1.0);
  EXPECT_DOUBLE_EQ(factors[kHue], 1.0);
  double product = 1.0;
  for (double f : factors) product *= f;
  EXPECT_DOUBLE_EQ(product, segmentMatchScore(t.segments[0], s, p));
  EXPECT_EQ(std::min_element(factors.begin(), factors.end()) - factors.begin(), kLength);
}

TEST(Matcher, PerCategorySigmaReplacesTheGlobalOneForThatCategoryOnly) {
  // A sheet of paper with a hue 30 units off: outside the global 10-unit hue floor, inside a
  // paper-only σ that ignores hue. The chair keeps the global σ.
  MatcherParams p = unitMatcherParams();
  TemplateParams paper_sigma = unitFloors();
  paper_sigma.use_hue = false;
  p.category_sigma["paper"] = paper_sigma;
  EXPECT_FALSE(p.sigmaFor("paper").use_hue);
  EXPECT_TRUE(p.sigmaFor("chair").use_hue);
  SegmentFeatureVector off_hue = paper({0, 0, 1.5f});
  off_hue.hue = 70;
  SegmentFeatureVector off_seat = seat({0, 0.3f, 2.0f});
  off_seat.hue = 200;
  const std::vector<MatchCandidate> frame = {candidate(1, off_hue), candidate(2, off_seat),
                                             candidate(3, back({0, 0.0f, 2.2f}))};
  Matcher per_category(paperAndChair(), p);
  const auto found = per_category.match(frame, std::nullopt);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].category, "paper");
  Matcher global(paperAndChair(), unitMatcherParams());
  EXPECT_TRUE(global.match(frame, std::nullopt).empty());
  // The config round trip keeps the map.
  const MatcherParams back_again = nlohmann::json(p).get<MatcherParams>();
  ASSERT_EQ(back_again.category_sigma.count("paper"), 1u);
  EXPECT_FALSE(back_again.sigmaFor("paper").use_hue);
}

TEST(Matcher, SingleSegmentObject) {
  Matcher matcher(paperAndChair(), unitMatcherParams());
  const std::vector<MatchCandidate> frame = {
      candidate(1, door({1, 0, 4})), candidate(2, paper({0.2f, 0.1f, 1.2f})),
      candidate(3, makeSfv(0.1f, 0.05f, 100, kFacing, {0, 0, 1}))};
  const auto found = matcher.match(frame, std::nullopt);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].category, "paper");
  EXPECT_EQ(found[0].category_index, 0);
  EXPECT_EQ(found[0].template_index, 0);
  EXPECT_EQ(found[0].instance, 1);
  EXPECT_EQ(found[0].labels, std::vector<int>{2});
  EXPECT_NEAR(found[0].score, 1.0, 1e-6);
  EXPECT_NEAR(found[0].centroid.x(), 0.2, 1e-6);
  EXPECT_FALSE(found[0].world.has_value());
}

TEST(Matcher, InconsistentSegmentsAreNotCandidates) {
  Matcher matcher(paperAndChair(), unitMatcherParams());
  std::vector<MatchCandidate> frame = {candidate(4, paper({0, 0, 1.2f}))};
  frame[0].consistent = false;
  EXPECT_TRUE(matcher.match(frame, std::nullopt).empty());
  frame[0].consistent = true;
  EXPECT_EQ(matcher.match(frame, std::nullopt).size(), 1u);
}

// The part of a sheet of paper (0.28 × 0.216 m) that the image shows: `share` of its length, as
// track 7.
MatchCandidate cutPaper(int label, float share, bool touches_border) {
  const float cut = 0.28f * share;  // length and width are the larger and smaller extent
  MatchCandidate c = test::matchCandidate(
      label, makeSfv(std::max(cut, 0.216f), std::min(cut, 0.216f), 40, kFacing, {0, 0, 1.2f}), 1000,
      true, 7, touches_border);
  return c;
}

TEST(Matcher, ARecognisedTrackIsMatchedWhenTheBorderCutsIt) {
  Matcher matcher(paperAndChair(), unitMatcherParams());
  // 60 % of the sheet at the border, never seen whole: nothing to go on.
  std::vector<MatchCandidate> frame = {cutPaper(4, 0.6f, true)};
  EXPECT_TRUE(matcher.match(frame, std::nullopt).empty());
  // Seen whole in border_min_sightings (3) frames, then cut: its size may now be smaller than the
  // template's. Two whole views are not enough.
  const std::vector<MatchCandidate> whole = {cutPaper(4, 1.0f, false)};
  const std::vector<MatchCandidate> cut = {cutPaper(5, 0.6f, true)};
  for (int seen = 1; seen <= 3; ++seen) {
    if (seen == 3) {
      EXPECT_TRUE(matcher.match(cut, std::nullopt).empty());
    }
    const auto found = matcher.match(whole, std::nullopt);
    ASSERT_EQ(found.size(), 1u);
    EXPECT_FALSE(found[0].partial);
  }
  frame = cut;
  auto found = matcher.match(frame, std::nullopt);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].category, "paper");
  EXPECT_EQ(found[0].labels, std::vector<int>{5});
  EXPECT_TRUE(found[0].partial);
  // The same segment away from the border is a smaller sheet, not paper.
  frame[0].touches_border = false;
  EXPECT_TRUE(matcher.match(frame, std::nullopt).empty());
  // Another track at the border is not the recognised sheet.
  frame = {cutPaper(5, 0.6f, true)};
  frame[0].track_id = 8;
  EXPECT_TRUE(matcher.match(frame, std::nullopt).empty());
  // Less than border_min_area_fraction (0.5) of the sheet's area is too little to tell.
  frame = {cutPaper(5, 0.45f, true)};
  EXPECT_TRUE(matcher.match(frame, std::nullopt).empty());
  // More than the template at the border is no part of it: the track is now a door-sized plane.
  frame = {test::matchCandidate(5, door({0, 0, 2}), 1000, true, 7, true)};
  EXPECT_TRUE(matcher.match(frame, std::nullopt).empty());
}

TEST(Matcher, ASegmentPartlyHiddenByANearerSurfaceIsACutViewWithoutRecall) {
  Matcher matcher(paperAndChair(), unitMatcherParams());
  // 60 % of the sheet, a tenth of its outline on a nearer surface, never seen whole before.
  std::vector<MatchCandidate> frame = {cutPaper(4, 0.6f, false)};
  frame[0].occluded = 0.1f;
  auto found = matcher.match(frame, std::nullopt);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].category, "paper");
  EXPECT_FALSE(found[0].partial);  // partial says the image border cut it
  // Less of its outline hidden: a whole, smaller sheet, which is no paper.
  frame[0].occluded = 0.09f;
  EXPECT_TRUE(matcher.match(frame, std::nullopt).empty());
  // Too little of the sheet left, or more than the template: not the sheet.
  frame = {cutPaper(4, 0.45f, false)};
  frame[0].occluded = 0.5f;
  EXPECT_TRUE(matcher.match(frame, std::nullopt).empty());
  frame = {test::matchCandidate(5, door({0, 0, 2}), 1000, true, 7, false)};
  frame[0].occluded = 0.5f;
  EXPECT_TRUE(matcher.match(frame, std::nullopt).empty());
  // occluded_min_share 0: scored as a whole view.
  MatcherParams off = unitMatcherParams();
  off.occluded_min_share = 0.0;
  frame = {cutPaper(4, 0.6f, false)};
  frame[0].occluded = 0.5f;
  EXPECT_TRUE(Matcher(paperAndChair(), off).match(frame, std::nullopt).empty());
}

TEST(Matcher, ATrackIsForgottenAfterBorderMemoryFramesAndOnReset) {
  MatcherParams params = unitMatcherParams();
  params.border_memory_frames = 3;
  params.border_min_sightings = 1;
  Matcher matcher(paperAndChair(), params);
  const std::vector<MatchCandidate> whole = {cutPaper(4, 1.0f, false)};
  const std::vector<MatchCandidate> cut = {cutPaper(4, 0.6f, true)};
  const std::vector<MatchCandidate> none;
  ASSERT_EQ(matcher.match(whole, std::nullopt).size(), 1u);
  for (int gap = 0; gap < 2; ++gap) EXPECT_TRUE(matcher.match(none, std::nullopt).empty());
  EXPECT_EQ(matcher.match(cut, std::nullopt).size(), 1u);  // 3 frames after its detection
  // A partial detection renews the memory; 3 empty frames later it is gone.
  for (int gap = 0; gap < 3; ++gap) EXPECT_TRUE(matcher.match(none, std::nullopt).empty());
  EXPECT_TRUE(matcher.match(cut, std::nullopt).empty());
  ASSERT_EQ(matcher.match(whole, std::nullopt).size(), 1u);
  matcher.reset();
  EXPECT_TRUE(matcher.match(cut, std::nullopt).empty());
  // The thesis: no segment touching the border is matched, whatever was seen before.
  params.match_border_segments = false;
  Matcher thesis(paperAndChair(), params);
  ASSERT_EQ(thesis.match(whole, std::nullopt).size(), 1u);
  EXPECT_TRUE(thesis.match(cut, std::nullopt).empty());
}

TEST(Matcher, AnEdgeToABorderSegmentAllowsForItsShiftedCentroid) {
  Matcher matcher(paperAndChair(), unitMatcherParams());
  std::vector<MatchCandidate> frame = {candidate(10, seat({-1, 0.3f, 2.5f})),
                                       candidate(11, back({-1, 0.0f, 2.7f}))};
  for (int seen = 0; seen < 3; ++seen) ASSERT_EQ(matcher.match(frame, std::nullopt).size(), 1u);
  // The back (0.5 × 0.4 m, centre 0.3 m above the seat's) cut by the top of the image to its
  // lower 0.3 m: the visible centroid lies 0.1 m lower, the distance 0.28 m instead of 0.36.
  frame[1].sfv = makeSfv(0.40f, 0.30f, 170, kFacing, {-1, 0.1f, 2.7f});
  frame[1].touches_border = true;
  const auto found = matcher.match(frame, std::nullopt);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].category, "chair");
  EXPECT_EQ(found[0].labels, (std::vector<int>{10, 11}));
  EXPECT_TRUE(found[0].partial);
  // Away from the border the same short back is too far off in length and distance.
  frame[1].touches_border = false;
  EXPECT_TRUE(matcher.match(frame, std::nullopt).empty());
}

TEST(Matcher, TwoSegmentObjectNeedsItsMatchingEdge) {
  Matcher matcher(paperAndChair(), unitMatcherParams());
  // Chair A: seat and back at the learned distance. Chair B's parts are 1.5 m apart.
  const std::vector<MatchCandidate> frame = {
      candidate(10, seat({-1, 0.3f, 2.5f})), candidate(11, back({-1, 0.0f, 2.7f})),
      candidate(20, seat({1.0f, 0.3f, 2.5f})), candidate(21, back({1.0f, 0.0f, 4.0f}))};
  const auto found = matcher.match(frame, std::nullopt);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].category, "chair");
  EXPECT_EQ(found[0].labels, (std::vector<int>{10, 11}));
  // The parts alone are no chair: one segment of a two-segment object has no edge.
  const std::vector<MatchCandidate> only_seat = {candidate(10, seat({-1, 0.3f, 2.5f}))};
  EXPECT_TRUE(matcher.match(only_seat, std::nullopt).empty());
  // A wrong normal (seat turned to face the camera) breaks the edge as well.
  const std::vector<MatchCandidate> turned = {
      candidate(10, makeSfv(0.45f, 0.42f, 170, kFacing, {-1, 0.3f, 2.5f})),
      candidate(11, back({-1, 0.0f, 2.7f}))};
  EXPECT_TRUE(matcher.match(turned, std::nullopt).empty());
}

// A cabinet of three different drawers stacked 0.3 m apart: edges (0,1), (1,2) of 0.3 m, (0,2) 0.6.
TemplateStore cabinetStore() {
  TemplateStore store;
  store.category("file_cabinet")
      .templates.push_back(learnFrom({makeSfv(0.40f, 0.25f, 90, kFacing, {0, 0.0f, 2}),
                                      makeSfv(0.60f, 0.25f, 90, kFacing, {0, 0.3f, 2}),
                                      makeSfv(0.90f, 0.25f, 90, kFacing, {0, 0.6f, 2})}));
  return store;
}

TEST(Matcher, ThreeSegmentObjectIsFoundWithTwoOfThreeEdges) {
  Matcher matcher(cabinetStore(), unitMatcherParams());
  // Drawer 2 moved sideways: 0.3 m from drawer 1 (matches), 0.42 m from drawer 0 (does not).
  const std::vector<MatchCandidate> frame = {
      candidate(1, makeSfv(0.40f, 0.25f, 90, kFacing, {0, 0.0f, 2})),
      candidate(2, makeSfv(0.60f, 0.25f, 90, kFacing, {0, 0.3f, 2})),
      candidate(3, makeSfv(0.90f, 0.25f, 90, kFacing, {0.3f, 0.3f, 2}))};
  const auto found = matcher.match(frame, std::nullopt);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].labels, (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(found[0].category, "file_cabinet");
}

TEST(Matcher, ThreeSegmentObjectWithOneEdgeIsNotFound) {
  Matcher matcher(cabinetStore(), unitMatcherParams());
  // Only (0,1) matches: counter 1 < |O| − 1 = 2.
  const std::vector<MatchCandidate> frame = {
      candidate(1, makeSfv(0.40f, 0.25f, 90, kFacing, {0, 0.0f, 2})),
      candidate(2, makeSfv(0.60f, 0.25f, 90, kFacing, {0, 0.3f, 2})),
      candidate(3, makeSfv(0.90f, 0.25f, 90, kFacing, {1.5f, 0.3f, 2}))};
  EXPECT_TRUE(matcher.match(frame, std::nullopt).empty());
  // Two drawers alone are not enough either.
  const std::vector<MatchCandidate> two(frame.begin(), frame.begin() + 2);
  EXPECT_TRUE(matcher.match(two, std::nullopt).empty());
}

TEST(Matcher, TwoInstancesGiveTwoDetections) {
  Matcher matcher(paperAndChair(), unitMatcherParams());
  const std::vector<MatchCandidate> frame = {
      candidate(1, seat({-1, 0.3f, 2.5f})),   candidate(2, back({-1, 0.0f, 2.7f})),
      candidate(3, seat({1.2f, 0.3f, 2.5f})), candidate(4, back({1.2f, 0.0f, 2.7f})),
      candidate(5, paper({0, -0.5f, 3.0f})),  candidate(6, paper({0.5f, -0.5f, 3.0f}))};
  const auto found = matcher.match(frame, std::nullopt);
  ASSERT_EQ(found.size(), 4u);
  std::vector<std::vector<int>> chairs, papers;
  for (const Detection& d : found) (d.category == "chair" ? chairs : papers).push_back(d.labels);
  EXPECT_EQ(chairs, (std::vector<std::vector<int>>{{1, 2}, {3, 4}}));
  ASSERT_EQ(papers.size(), 2u);
  for (std::size_t i = 0; i < found.size(); ++i)
    EXPECT_EQ(found[i].instance, static_cast<int>(i) + 1);
}

// A refrigerator's front and side face both match its one-ST template: one object, one detection
// (same_object_fraction × the template's length); a second refrigerator 2 m away stays apart.
TEST(Matcher, InstancesOfOneObjectJoinIntoOneDetection) {
  TemplateStore store;
  const SegmentFeatureVector face = makeSfv(1.6f, 0.65f, 128, kFacing, {0, 0, 2.6f});
  store.category("refrigerator").templates.push_back(learnFrom({face}));
  SegmentFeatureVector front = face, side = face, other = face;
  front.centroid = {-0.1f, 0.33f, 2.60f};
  side.centroid = {-0.54f, 0.14f, 2.63f};  // 0.48 m from the front, within 0.5 × 1.6 m
  other.centroid = {2.0f, 0.3f, 2.6f};
  const std::vector<MatchCandidate> frame = {candidate(1, front, 3000), candidate(2, side, 1000),
                                             candidate(3, other, 1000)};
  MatcherParams params = unitMatcherParams();
  Matcher matcher(store, params);
  const auto found = matcher.match(frame, std::nullopt);
  ASSERT_EQ(found.size(), 2u);
  EXPECT_EQ(found[0].labels, (std::vector<int>{1, 2}));
  EXPECT_EQ(found[0].instance, 1);
  EXPECT_NEAR(found[0].centroid.x(), (3000 * -0.1 + 1000 * -0.54) / 4000.0, 1e-6);
  EXPECT_EQ(found[1].labels, std::vector<int>{3});
  EXPECT_EQ(found[1].instance, 2);

  params.same_object_fraction = 0.0;  // the thesis: every matching segment its own instance
  Matcher plain(store, params);
  EXPECT_EQ(plain.match(frame, std::nullopt).size(), 3u);
}

// A chair's seat and back, each matched by a one-ST template, 0.36 m apart: beyond 0.5 × the
// longest ST (0.5 m), so two detections, until the store also holds a two-ST chair (a green one,
// which matches nothing here) whose seat and back reach 0.36 + (0.45 + 0.5) / 2 m: the category's
// extent, within which the two join. A second chair 1.5 m away stays apart.
TEST(Matcher, TheCategorysLargestTemplateSetsHowFarPartsOfOneObjectMayLie) {
  TemplateStore store;
  Category& chair = store.category("chair");
  chair.templates.push_back(learnFrom({seat({0, 0.3f, 2.0f})}));
  chair.templates.push_back(learnFrom({back({0, 0.0f, 2.2f})}));
  const std::vector<MatchCandidate> frame = {
      candidate(1, seat({0, 0.3f, 2.0f})), candidate(2, back({0, 0.0f, 2.2f})),
      candidate(3, seat({1.5f, 0.3f, 2.0f})), candidate(4, back({1.5f, 0.0f, 2.2f}))};
  const auto labelsFound = [&frame](const TemplateStore& s) {
    Matcher matcher(s, unitMatcherParams());
    std::vector<std::vector<int>> out;
    for (const Detection& d : matcher.match(frame, std::nullopt)) out.push_back(d.labels);
    std::sort(out.begin(), out.end());
    return out;
  };
  EXPECT_EQ(labelsFound(store), (std::vector<std::vector<int>>{{1}, {2}, {3}, {4}}));
  SegmentFeatureVector green_seat = seat({0, 0.3f, 2.0f}), green_back = back({0, 0.0f, 2.2f});
  green_seat.hue = green_back.hue = 60;
  chair.templates.push_back(learnFrom({green_seat, green_back}));
  EXPECT_EQ(labelsFound(store), (std::vector<std::vector<int>>{{1, 2}, {3, 4}}));
}

// The candidate of `label` in a label image: its pixels, box and whether it touches the border.
MatchCandidate candidateIn(const cv::Mat& labels, int label, const SegmentFeatureVector& sfv) {
  MatchCandidate c = test::matchCandidate(label, sfv, cv::countNonZero(labels == label));
  c.box = cv::boundingRect(labels == label);
  c.touches_border =
      c.box.x == 0 || c.box.y == 0 || c.box.br().x == labels.cols || c.box.br().y == labels.rows;
  return c;
}

// A chair whose seat alone matches (a one-ST template; a two-ST one, matching nothing here, makes
// the category's extent 0.83 m): the post under the back touches the seat and joins in the first
// step, the back touches only the post and joins in the second. The floor (larger than the chair)
// and a bin that touches the seat in the image but stands 1 m behind it stay out.
TEST(Matcher, PartsTouchingADetectionInTheImageAndIn3DJoinItStepByStep) {
  TemplateStore store;
  Category& chair = store.category("chair");
  chair.templates.push_back(learnFrom({seat({0, 0.3f, 2.0f})}));
  SegmentFeatureVector green_seat = seat({0, 0.3f, 2.0f}), green_back = back({0, 0.0f, 2.2f});
  green_seat.hue = green_back.hue = 60;
  chair.templates.push_back(learnFrom({green_seat, green_back}));
  cv::Mat labels(60, 60, CV_32S, cv::Scalar(4));  // 4: the floor
  labels(cv::Rect(10, 30, 30, 10)).setTo(1);      // 1: the seat
  labels(cv::Rect(38, 20, 2, 10)).setTo(2);       // 2: the post, on the seat
  labels(cv::Rect(30, 5, 10, 15)).setTo(3);       // 3: the back, on the post
  labels(cv::Rect(0, 30, 10, 10)).setTo(5);       // 5: the bin, left of the seat
  const std::vector<MatchCandidate> frame = {
      candidateIn(labels, 1, seat({0, 0.3f, 2.0f})),
      candidateIn(labels, 2, makeSfv(0.2f, 0.05f, 100, kFacing, {0.2f, 0.15f, 2.1f})),
      candidateIn(labels, 3, makeSfv(0.3f, 0.25f, 100, kFacing, {0, 0.05f, 2.15f})),
      candidateIn(labels, 4, makeSfv(2.0f, 1.0f, 90, kUp, {0, 0.6f, 2.0f})),
      candidateIn(labels, 5, makeSfv(0.3f, 0.3f, 0, kFacing, {-0.5f, 0.3f, 3.0f}))};
  const auto labelsOfTheChair = [&](int steps) {
    MatcherParams params = unitMatcherParams();
    params.part_max_steps = steps;
    Matcher matcher(store, params);
    const auto found = matcher.match(frame, std::nullopt, &labels);
    return found.size() == 1 ? found[0].labels : std::vector<int>{};
  };
  EXPECT_EQ(labelsOfTheChair(3), (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(labelsOfTheChair(1), (std::vector<int>{1, 2}));
  EXPECT_EQ(labelsOfTheChair(0), std::vector<int>{1});
}

// A cabinet 2 m in front of the camera (y down): its front face, its top seen from above, the
// floor in front of it and the wall behind it.
SegmentFeatureVector cabinetFront(float x = 0.0f) {
  return makeSfv(0.8f, 0.6f, 30, kFacing, {x, 0.6f, 2.0f});
}
SegmentFeatureVector cabinetTop(float x = 0.0f) {
  return makeSfv(0.8f, 0.5f, 30, kUp, {x, 0.3f, 2.25f});
}
SegmentFeatureVector floorInFront() {
  return makeSfv(2.0f, 1.0f, 90, kUp, {0, 0.9f, 1.5f});
}
SegmentFeatureVector wallBehind() {
  return makeSfv(3.0f, 2.0f, 90, kFacing, {0, 0.4f, 2.5f});
}

TEST(MeetAtConvexCrease, HoldsForTwoFacesOfABoxOnly) {
  const MatcherParams p;
  EXPECT_TRUE(meetAtConvexCrease(cabinetFront(), cabinetTop(), p));
  EXPECT_TRUE(meetAtConvexCrease(cabinetTop(), cabinetFront(), p));  // symmetric
  // Concave: the face and the floor it stands on, the top and the wall behind it.
  EXPECT_FALSE(meetAtConvexCrease(cabinetFront(), floorInFront(), p));
  EXPECT_FALSE(meetAtConvexCrease(cabinetTop(), wallBehind(), p));
  // Parallel: the front and the wall, two cabinets side by side, two chair seats.
  EXPECT_FALSE(meetAtConvexCrease(cabinetFront(), wallBehind(), p));
  EXPECT_FALSE(meetAtConvexCrease(cabinetFront(0.0f), cabinetFront(0.85f), p));
  EXPECT_FALSE(meetAtConvexCrease(seat({0, 0.3f, 2.0f}), seat({0.6f, 0.3f, 2.0f}), p));
  // A chair's seat and back meet at a concave crease seen from the front.
  EXPECT_FALSE(meetAtConvexCrease(seat({0, 0.3f, 2.0f}), back({0, 0.0f, 2.2f}), p));
  // The top of another cabinet 1 m further right cannot touch this front.
  EXPECT_FALSE(meetAtConvexCrease(cabinetFront(0.0f), cabinetTop(1.0f), p));
  // The tolerance: the top 0.24 m further back lies 0.49 m behind the front, beyond its half
  // diagonal (0.47 m) but within crease_tolerance 0.05; 0.3 m further back it does not.
  SegmentFeatureVector back_a_little = cabinetTop();
  back_a_little.centroid.z() += 0.24f;
  EXPECT_TRUE(meetAtConvexCrease(cabinetFront(), back_a_little, p));
  MatcherParams exact = p;
  exact.crease_tolerance = 0.0;
  EXPECT_FALSE(meetAtConvexCrease(cabinetFront(), back_a_little, exact));
  SegmentFeatureVector far_back = cabinetTop();
  far_back.centroid.z() += 0.3f;
  EXPECT_FALSE(meetAtConvexCrease(cabinetFront(), far_back, p));
  // The angle: faces at 30° (|n·n| 0.87) are no crease under the default 0.7.
  SegmentFeatureVector shallow = cabinetTop();
  shallow.normal = Eigen::Vector3f(0, -0.5f, -0.866f).normalized();
  EXPECT_FALSE(meetAtConvexCrease(cabinetFront(), shallow, p));
}

// A one-ST template of the cabinet's front: the unmatched top (inconsistent, on the border: any
// segment may be a face) joins the detection, the floor and the wall do not; a second cabinet
// keeps its own top.
TEST(Matcher, FacesMeetingAMatchedSegmentAtAConvexCreaseJoinItsDetection) {
  TemplateStore store;
  store.category("file_cabinet").templates.push_back(learnFrom({cabinetFront()}));
  const std::vector<MatchCandidate> frame = {
      candidate(1, cabinetFront(), 3000),
      test::matchCandidate(2, cabinetTop(), 1000, /*consistent=*/false, -1, /*border=*/true),
      candidate(3, floorInFront(), 20000),
      candidate(4, wallBehind(), 30000),
      candidate(5, cabinetFront(1.5f), 3000),
      candidate(6, cabinetTop(1.5f), 1000)};
  MatcherParams params = unitMatcherParams();
  Matcher matcher(store, params);
  const auto found = matcher.match(frame, std::nullopt);
  ASSERT_EQ(found.size(), 2u);
  EXPECT_EQ(found[0].labels, (std::vector<int>{1, 2}));
  EXPECT_EQ(found[1].labels, (std::vector<int>{5, 6}));
  EXPECT_NEAR(found[0].centroid.y(), (3000 * 0.6 + 1000 * 0.3) / 4000.0, 1e-6);
  EXPECT_NEAR(found[0].centroid.z(), (3000 * 2.0 + 1000 * 2.25) / 4000.0, 1e-6);
  cv::Mat labels(1, 6, CV_32S);
  for (int l = 1; l <= 6; ++l) labels.at<int>(0, l - 1) = l;
  cv::Mat mask;
  matcher.drawObjectMask(labels, mask);
  EXPECT_EQ(mask.at<std::uint16_t>(0, 1), 1);  // the top is painted as the cabinet
  EXPECT_EQ(mask.at<std::uint16_t>(0, 2), 0);  // the floor is not

  // With the frame's adjacency the faces must also touch in the image: labels 1..6 side by side
  // in one row, each touching the next, keep both joins; without the pair (1, 2) the first
  // cabinet's top stays out, whatever its geometry.
  EXPECT_EQ(matcher.match(frame, std::nullopt, &labels)[0].labels, (std::vector<int>{1, 2}));
  const std::vector<std::uint64_t> apart = {std::uint64_t{2} << 32 | 3, std::uint64_t{5} << 32 | 6};
  const auto untouched = matcher.match(frame, std::nullopt, apart);
  ASSERT_EQ(untouched.size(), 2u);
  EXPECT_EQ(untouched[0].labels, std::vector<int>{1});
  EXPECT_EQ(untouched[1].labels, (std::vector<int>{5, 6}));

  params.join_convex_faces = false;  // the thesis: the matched segments only
  Matcher plain(store, params);
  const auto alone = plain.match(frame, std::nullopt);
  ASSERT_EQ(alone.size(), 2u);
  EXPECT_EQ(alone[0].labels, std::vector<int>{1});
  EXPECT_EQ(alone[1].labels, std::vector<int>{5});
}

// Two faces that each match the template and meet at a convex crease are one object, however far
// apart their centroids are (same_object_fraction 0 here).
TEST(Matcher, InstancesMeetingAtAConvexCreaseAreOneDetection) {
  TemplateStore store;
  store.category("file_cabinet").templates.push_back(learnFrom({cabinetFront()}));
  SegmentFeatureVector top = cabinetTop();
  top.length = 0.8f;  // as the front: the top matches the template too
  top.width = 0.6f;
  top.area = 0.48f;
  top.elongation = 0.75f;
  MatcherParams params = unitMatcherParams();
  params.same_object_fraction = 0.0;
  Matcher matcher(store, params);
  const std::vector<MatchCandidate> frame = {candidate(1, cabinetFront(), 3000),
                                             candidate(2, top, 1000)};
  const auto found = matcher.match(frame, std::nullopt);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].labels, (std::vector<int>{1, 2}));

  params.join_convex_faces = false;
  Matcher plain(store, params);
  EXPECT_EQ(plain.match(frame, std::nullopt).size(), 2u);
}

// A door panel matched, in a 100×110 label image: its frame (a ⊓ strip on the panel's plane)
// joins; the wall around (coplanar, but its box reaches beyond the panel's), a coplanar strip
// running off along the wall, and the handle (8 cm in front of the plane) do not as rims (the
// part join, off here, would take the handle and the strip).
TEST(Matcher, CoplanarRimsAroundAMatchedSegmentJoinItsDetection) {
  TemplateStore store;
  store.category("door").templates.push_back(learnFrom({door({0, 0, 3})}));
  cv::Mat labels(110, 100, CV_32S, cv::Scalar(3));  // 3: the wall
  labels(cv::Rect(26, 6, 4, 94)).setTo(2);          // 2: the frame's left jamb
  labels(cv::Rect(26, 6, 44, 4)).setTo(2);          // and its head
  labels(cv::Rect(30, 10, 40, 90)).setTo(1);        // 1: the panel, x 30..69, y 10..99
  labels(cv::Rect(70, 50, 30, 4)).setTo(4);         // 4: a strip along the wall
  labels(cv::Rect(60, 50, 4, 6)).setTo(5);          // 5: the handle
  const std::vector<MatchCandidate> frame = {
      candidateIn(labels, 1, door({0, 0, 3})),
      candidateIn(labels, 2, makeSfv(2.1f, 0.1f, 20, kFacing, {-0.45f, -0.05f, 3.0f})),
      candidateIn(labels, 3, makeSfv(4.0f, 3.0f, 90, kFacing, {0, 0, 3.02f})),
      candidateIn(labels, 4, makeSfv(0.6f, 0.05f, 90, kFacing, {0.75f, 0, 3.0f})),
      candidateIn(labels, 5, makeSfv(0.1f, 0.05f, 0, kFacing, {0.35f, 0, 2.92f}))};
  MatcherParams params = unitMatcherParams();
  params.part_max_steps = 0;  // the strip and the handle would join as parts
  const auto labelsOfTheDoor = [&](const MatcherParams& p) {
    Matcher matcher(store, p);
    const auto found = matcher.match(frame, std::nullopt, &labels);
    return found.size() == 1 ? found[0].labels : std::vector<int>{};
  };
  EXPECT_EQ(labelsOfTheDoor(params), (std::vector<int>{1, 2}));
  // Counted as a larger rim (pixel ratio 0), the frame must lie within the panel's box grown by
  // rim_box_slack: it reaches 4 px beyond it on the left and at the top.
  params.rim_max_pixel_ratio = 0.0;
  EXPECT_EQ(labelsOfTheDoor(params), (std::vector<int>{1, 2}));
  params.rim_box_slack = 3;
  EXPECT_EQ(labelsOfTheDoor(params), std::vector<int>{1});
  params.rim_box_slack = 4;
  params.rim_max_pixel_ratio = 0.6;
  params.join_convex_faces = false;  // rims do not depend on the convex-face join
  EXPECT_EQ(labelsOfTheDoor(params), (std::vector<int>{1, 2}));
  params.join_coplanar_rims = false;
  EXPECT_EQ(labelsOfTheDoor(params), std::vector<int>{1});
}

// Right and lower neighbours with different labels, 0 (no depth) in no pair; sorted, unique.
TEST(AdjacentLabelPairs, ListsEveryTouchingPairOnce) {
  const cv::Mat labels = (cv::Mat_<int>(3, 4) << 1, 1, 2, 2,  //
                          1, 0, 2, 3,                         //
                          4, 4, 4, 3);
  std::vector<std::uint64_t> pairs = {99};  // replaced
  adjacentLabelPairs(labels, pairs);
  auto key = [](std::uint64_t a, std::uint64_t b) { return a << 32 | b; };
  EXPECT_EQ(pairs,
            (std::vector<std::uint64_t>{key(1, 2), key(1, 4), key(2, 3), key(2, 4), key(3, 4)}));
  adjacentLabelPairs(cv::Mat(2, 2, CV_32S, cv::Scalar(5)), pairs);
  EXPECT_TRUE(pairs.empty());
}

TEST(Matcher, CentroidIsPixelWeightedAndWorldUsesThePose) {
  Matcher matcher(paperAndChair(), unitMatcherParams());
  const std::vector<MatchCandidate> frame = {candidate(1, seat({0, 0.3f, 2.0f}), 3000),
                                             candidate(2, back({0, 0.0f, 2.2f}), 1000)};
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(10, 20, 30);
  const auto found = matcher.match(frame, pose);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_NEAR(found[0].centroid.y(), 0.225, 1e-6);
  EXPECT_NEAR(found[0].centroid.z(), 2.05, 1e-6);
  ASSERT_TRUE(found[0].world.has_value());
  EXPECT_NEAR(found[0].world->x(), 10.0, 1e-6);
  EXPECT_NEAR(found[0].world->y(), 20.225, 1e-6);
  EXPECT_NEAR(found[0].world->z(), 32.05, 1e-6);
}

TEST(Matcher, ASegmentClaimedByTwoCategoriesGoesToTheHigherScore) {
  TemplateStore store;
  // "poster" is a slightly larger sheet: the observed sheet matches both, paper better.
  store.category("poster").templates.push_back(
      learnFrom({makeSfv(0.30f, 0.23f, 40, kFacing, {0, 0, 1})}));
  store.category("paper").templates.push_back(learnFrom({paper({0, 0, 1})}));
  Matcher matcher(store, unitMatcherParams());
  const std::vector<MatchCandidate> frame = {candidate(7, paper({0, 0, 1.4f}))};
  const auto found = matcher.match(frame, std::nullopt);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].category, "paper");
  EXPECT_EQ(found[0].category_index, 1);
  // The poster-sized sheet goes to poster.
  const std::vector<MatchCandidate> big = {
      candidate(7, makeSfv(0.30f, 0.23f, 40, kFacing, {0, 0, 1}))};
  const auto found_big = matcher.match(big, std::nullopt);
  ASSERT_EQ(found_big.size(), 1u);
  EXPECT_EQ(found_big[0].category, "poster");
}

TEST(Matcher, ThresholdsComeFromTheParams) {
  MatcherParams strict = unitMatcherParams();
  strict.segment_match_threshold = 0.9;
  Matcher matcher(paperAndChair(), strict);
  SegmentFeatureVector s = paper({0, 0, 1});
  s.length += 0.02f;  // half a σ: erfc(0.5/√2) ≈ 0.617 < 0.9
  const std::vector<MatchCandidate> frame = {candidate(1, s)};
  EXPECT_TRUE(matcher.match(frame, std::nullopt).empty());
  Matcher lenient(paperAndChair(), unitMatcherParams());
  EXPECT_EQ(lenient.match(frame, std::nullopt).size(), 1u);
}

// Away from the image border (the only place a remembered track counts).
TEST(Matcher, ResultsDoNotDependOnPreviousFrames) {
  Matcher matcher(paperAndChair(), unitMatcherParams());
  const std::vector<MatchCandidate> big = {
      candidate(1, seat({-1, 0.3f, 2.5f})), candidate(2, back({-1, 0.0f, 2.7f})),
      candidate(3, paper({0, -0.5f, 3.0f})), candidate(4, paper({0.5f, -0.5f, 3.0f}))};
  const std::vector<MatchCandidate> small = {candidate(9, paper({0, 0, 2}))};
  ASSERT_EQ(matcher.match(big, std::nullopt).size(), 3u);
  const auto found = matcher.match(small, std::nullopt);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].labels, std::vector<int>{9});
  EXPECT_EQ(matcher.match(big, std::nullopt).size(), 3u);
  EXPECT_TRUE(matcher.match({}, std::nullopt).empty());
}

TEST(MatcherParams, JsonRoundTrip) {
  MatcherParams p;
  p.edge_match_threshold = 0.6;
  p.same_object_fraction = 0.25;
  p.sigma.hue_floor = 3.0;
  p.sigma.use_val = false;
  const nlohmann::json j = p;
  const MatcherParams q = j.get<MatcherParams>();
  EXPECT_DOUBLE_EQ(q.edge_match_threshold, 0.6);
  EXPECT_DOUBLE_EQ(q.same_object_fraction, 0.25);
  EXPECT_DOUBLE_EQ(q.sigma.hue_floor, 3.0);
  EXPECT_FALSE(q.sigma.use_val);
  EXPECT_DOUBLE_EQ(q.segment_match_threshold, 0.25);
  EXPECT_TRUE(q.fill_enclosed);
  EXPECT_TRUE(q.join_convex_faces);
  EXPECT_DOUBLE_EQ(q.crease_max_normal_dot, 0.7);
  EXPECT_FALSE(
      nlohmann::json({{"join_convex_faces", false}}).get<MatcherParams>().join_convex_faces);
  EXPECT_FALSE(nlohmann::json({{"fill_enclosed", false}}).get<MatcherParams>().fill_enclosed);
  const MatcherParams parts =
      nlohmann::json({{"part_max_steps", 1}, {"part_reach_fraction", 0.5}, {"rim_box_slack", 2}})
          .get<MatcherParams>();
  EXPECT_EQ(parts.part_max_steps, 1);
  EXPECT_DOUBLE_EQ(parts.part_reach_fraction, 0.5);
  EXPECT_DOUBLE_EQ(parts.part_max_pixel_ratio, 0.6);
  EXPECT_EQ(parts.rim_box_slack, 2);
  EXPECT_TRUE(parts.join_coplanar_rims);
}

}  // namespace
}  // namespace segcat

namespace segcat {
namespace {

TEST(Matcher, ObjectMaskHoldsInstanceNumbers) {
  Matcher matcher(paperAndChair(), unitMatcherParams());
  const std::vector<MatchCandidate> frame = {
      candidate(1, seat({-1, 0.3f, 2.5f})), candidate(2, back({-1, 0.0f, 2.7f})),
      candidate(3, door({1, 0, 4})), candidate(4, paper({0, -0.5f, 3.0f}))};
  const auto found = matcher.match(frame, std::nullopt);
  ASSERT_EQ(found.size(), 2u);
  cv::Mat labels(2, 4, CV_32S);
  for (int x = 0; x < 4; ++x) {
    labels.at<int>(0, x) = x + 1;
    labels.at<int>(1, x) = x == 0 ? 0 : 7;  // 0: no depth, 7: a label the matcher never saw
  }
  cv::Mat mask;
  matcher.drawObjectMask(labels, mask);
  ASSERT_EQ(mask.type(), CV_16U);
  const int chair = found[0].category == "chair" ? found[0].instance : found[1].instance;
  const int sheet = found[0].category == "paper" ? found[0].instance : found[1].instance;
  EXPECT_EQ(mask.at<std::uint16_t>(0, 0), chair);
  EXPECT_EQ(mask.at<std::uint16_t>(0, 1), chair);
  EXPECT_EQ(mask.at<std::uint16_t>(0, 2), 0);
  EXPECT_EQ(mask.at<std::uint16_t>(0, 3), sheet);
  for (int x = 0; x < 4; ++x) EXPECT_EQ(mask.at<std::uint16_t>(1, x), 0);
  matcher.match({}, std::nullopt);
  matcher.drawObjectMask(labels, mask);
  EXPECT_EQ(cv::countNonZero(mask), 0);
}

// A sheet (label 4) drawn as a 6×6 ring on unmatched background (6); inside it a pixel without
// depth (0), an unmatched fragment (5), background pixels (6) and the chair's seat and back (1, 2).
cv::Mat ringOfPaperAroundAChair(bool gap) {
  cv::Mat labels(8, 10, CV_32S, cv::Scalar(6));
  labels(cv::Rect(1, 1, 6, 6)).setTo(4);
  labels(cv::Rect(2, 2, 4, 4)).setTo(6);
  labels.at<int>(2, 2) = 0;
  labels.at<int>(2, 3) = 5;
  labels.at<int>(3, 3) = 1;
  labels.at<int>(3, 4) = 2;
  if (gap) labels.at<int>(1, 4) = 6;  // the ring opens to the outside
  return labels;
}

TEST(Matcher, ObjectMaskTakesWhatADetectionEnclosesButNoOtherDetection) {
  Matcher matcher(paperAndChair(), unitMatcherParams());
  const std::vector<MatchCandidate> frame = {candidate(1, seat({-1, 0.3f, 2.5f})),
                                             candidate(2, back({-1, 0.0f, 2.7f})),
                                             candidate(4, paper({0, -0.5f, 3.0f}))};
  const auto found = matcher.match(frame, std::nullopt);
  ASSERT_EQ(found.size(), 2u);
  const int chair = found[0].category == "chair" ? found[0].instance : found[1].instance;
  const int sheet = found[0].category == "paper" ? found[0].instance : found[1].instance;
  const cv::Mat labels = ringOfPaperAroundAChair(false);
  cv::Mat mask;
  matcher.drawObjectMask(labels, mask);
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x) {
      const bool inside_ring = x >= 1 && x <= 6 && y >= 1 && y <= 6;
      const int l = labels.at<int>(y, x);
      const int expected = l == 1 || l == 2 ? chair : inside_ring ? sheet : 0;
      EXPECT_EQ(mask.at<std::uint16_t>(y, x), expected) << "x " << x << " y " << y;
    }
  }
}

TEST(Matcher, ObjectMaskLeavesWhatReachesTheOutsideAndFillingCanBeOff) {
  MatcherParams params = unitMatcherParams();
  for (bool fill : {true, false}) {
    params.fill_enclosed = fill;
    Matcher matcher(paperAndChair(), params);
    const std::vector<MatchCandidate> frame = {candidate(1, seat({-1, 0.3f, 2.5f})),
                                               candidate(2, back({-1, 0.0f, 2.7f})),
                                               candidate(4, paper({0, -0.5f, 3.0f}))};
    ASSERT_EQ(matcher.match(frame, std::nullopt).size(), 2u);
    // With the gap, the ring's inside is the outside; without filling, nothing is taken.
    const cv::Mat labels = ringOfPaperAroundAChair(fill);
    cv::Mat mask;
    matcher.drawObjectMask(labels, mask);
    cv::Mat covered = (labels == 1) | (labels == 2) | (labels == 4);
    EXPECT_EQ(cv::countNonZero(mask), cv::countNonZero(covered)) << "fill " << fill;
    EXPECT_EQ(cv::countNonZero((mask != 0) & (covered == 0)), 0);
  }
}

}  // namespace
}  // namespace segcat
