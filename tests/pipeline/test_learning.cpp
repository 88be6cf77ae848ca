// Learning from ground-truth labels (learnFromLabels) on short rendered sequences.
#include "objects/sfv_fixtures.hpp"
#include "segcat/config.hpp"
#include "segcat/learning.hpp"
#include "segcat/synth.hpp"

#include <gtest/gtest.h>

namespace segcat {
namespace {

constexpr int kFrames = 36;

// The cabinet-orbit scene circled for kFrames frames at 320 × 240: the file cabinet stays in
// view and away from the border the whole time.
synth::SynthSource cabinetOrbit(int frames = kFrames) {
  const synth::Scene scene = synth::makeScene("cabinet-orbit", 1);
  synth::SynthParams params;
  params.setResolution(320, 240);
  auto poses = synth::makeCameraPath(scene, synth::PathKind::orbit, frames, 1, params.path);
  return synth::SynthSource(scene, std::move(poses), params, 1);
}

LabelLearningResult learnCabinet(const Config& config,
                                 const InstanceMaskProvider& masks_override = {}) {
  synth::SynthSource source = cabinetOrbit();
  const InstanceMaskProvider truth = [&source](const RgbdFrame&) {
    return source.truth().instances;
  };
  return learnFromLabels(source, masks_override ? masks_override : truth, source.scene().objects,
                         {"file_cabinet"}, config, "cabinet-orbit");
}

TEST(LearnFromLabels, FollowsTheCabinetThroughTheOrbit) {
  Config config;
  const LabelLearningResult r = learnCabinet(config);
  EXPECT_EQ(r.frames, kFrames);
  ASSERT_EQ(r.categories.size(), 1u);
  const CategoryLearning& cat = r.categories[0];
  EXPECT_EQ(cat.name, "file_cabinet");
  ASSERT_FALSE(cat.runs.empty());
  ASSERT_FALSE(cat.templates.empty());
  EXPECT_EQ(cat.templates.size(), 1u);  // one cabinet: one template (its run with most samples)
  // The first selection waits for consistent segments (the tracker's warm-up, L = 3 frames).
  EXPECT_GE(r.runs[cat.runs[0]].selection_frame, 2);
  std::int64_t previous = cat.templates.front().samples();
  std::int64_t total = 0;
  for (const ObjectTemplate& t : cat.templates) {
    EXPECT_GE(t.samples(), config.label_learning.min_samples);
    EXPECT_LE(t.samples(), previous);  // most samples first
    previous = t.samples();
    EXPECT_GE(t.segmentCount(), 1);
    EXPECT_NE(t.source.find("cabinet-orbit frames "), std::string::npos) << t.source;
  }
  for (int i : cat.runs) {
    const LearningRun& run = r.runs[i];
    EXPECT_FALSE(run.stop_reason.empty());
    EXPECT_GE(run.last_frame, run.selection_frame);
    EXPECT_LE(run.samples, run.last_frame - run.selection_frame + 1);
    total += run.samples;
  }
  // The cabinet is in view the whole orbit: most frames give a sample.
  EXPECT_GE(total, kFrames / 2);
  EXPECT_LE(total, kFrames);
}

TEST(LearnFromLabels, IsDeterministic) {
  const Config config;
  const LabelLearningResult a = learnCabinet(config);
  const LabelLearningResult b = learnCabinet(config);
  TemplateStore sa, sb;
  addToStore(a, sa);
  addToStore(b, sb);
  EXPECT_EQ(templateStoreToJson(sa).dump(), templateStoreToJson(sb).dump());
  ASSERT_EQ(a.runs.size(), b.runs.size());
  for (std::size_t i = 0; i < a.runs.size(); ++i) {
    EXPECT_EQ(a.runs[i].stop_reason, b.runs[i].stop_reason);
  }
}

TEST(LearnFromLabels, RestartsAfterAStopAndKeepsOneTemplatePerObject) {
  Config config;
  config.learner.max_samples = 6;  // every run stops after 6 samples: several runs
  config.label_learning.min_samples = 6;
  config.label_learning.max_templates = 2;
  config.label_learning.restart_gap = 1;
  const LabelLearningResult r = learnCabinet(config);
  const CategoryLearning& cat = r.categories[0];
  ASSERT_GE(cat.runs.size(), 3u);
  int kept = 0;
  for (std::size_t k = 0; k < cat.runs.size(); ++k) {
    const LearningRun& run = r.runs[cat.runs[k]];
    kept += run.kept;
    if (k + 1 < cat.runs.size()) {
      EXPECT_EQ(run.stop_reason, "reached 6 samples");
      EXPECT_EQ(run.samples, 6);
      EXPECT_GT(r.runs[cat.runs[k + 1]].selection_frame, run.last_frame);  // a later frame
    }
  }
  // One cabinet: one template although two are allowed, from its best run; ties go to the
  // earlier selection.
  EXPECT_EQ(kept, 1);
  ASSERT_EQ(cat.templates.size(), 1u);
  EXPECT_EQ(cat.templates[0].samples(), 6);
  EXPECT_TRUE(r.runs[cat.runs[0]].kept);
  EXPECT_NE(cat.templates[0].source.find("frames " +
                                         std::to_string(r.runs[cat.runs[0]].selection_frame) + "-"),
            std::string::npos);
}

TEST(LearnFromLabels, StopsWhenTheFollowedSegmentsLeaveTheInstance) {
  Config config;
  config.label_learning.min_samples = 1;
  // From frame 20 on the ground truth says the cabinet is gone (its mask is empty).
  synth::SynthSource source = cabinetOrbit();
  const InstanceMaskProvider masks = [&source](const RgbdFrame& frame) {
    cv::Mat m = source.truth().instances.clone();
    if (frame.index >= 20) m.setTo(0);
    return m;
  };
  const LabelLearningResult r = learnFromLabels(source, masks, source.scene().objects,
                                                {"file_cabinet"}, config, "cabinet-orbit");
  const CategoryLearning& cat = r.categories[0];
  ASSERT_EQ(cat.runs.size(), 1u);  // no new selection once the instance is out of view
  const LearningRun& run = r.runs[cat.runs[0]];
  EXPECT_NE(run.stop_reason.find("left the ground-truth instance at frame 20"), std::string::npos)
      << run.stop_reason;
  EXPECT_EQ(run.last_frame, 20);
  // Frame 20's observation is not part of the template.
  EXPECT_LE(run.samples, 20 - run.selection_frame);
  EXPECT_EQ(cat.templates.at(0).samples(), run.samples);
}

TEST(LearnFromLabels, NoSelectionWhenTheInstanceIsTooSmallOrOnTheBorder) {
  Config config;
  config.label_learning.min_area_fraction = 0.9;  // the cabinet never covers 90 % of the image
  LabelLearningResult r = learnCabinet(config);
  EXPECT_TRUE(r.categories[0].runs.empty());
  EXPECT_TRUE(r.categories[0].templates.empty());
  EXPECT_EQ(r.categories[0].frames_well_in_view, 0);  // `learn`: "no instance was well in view"
  config = Config{};
  config.label_learning.border_margin = 200;  // 320 × 240: nothing is 200 px from every edge
  r = learnCabinet(config);
  EXPECT_TRUE(r.categories[0].runs.empty());
  EXPECT_EQ(r.categories[0].frames_well_in_view, 0);
}

// In view but nothing selectable is told apart from out of view (the `learn` report says which).
TEST(LearnFromLabels, CountsTheFramesInViewWhenNoSegmentWasSelectable) {
  Config config;
  config.learner.select_min_fraction = 1.0;  // no segment has more than all its pixels inside
  LabelLearningResult r = learnCabinet(config);
  EXPECT_TRUE(r.categories[0].runs.empty());
  EXPECT_EQ(r.categories[0].frames_well_in_view, kFrames);  // the whole orbit

  // With runs, only the frames in which the cabinet was idle count (a selection was tried).
  r = learnCabinet(Config{});
  ASSERT_FALSE(r.categories[0].runs.empty());
  EXPECT_GE(r.categories[0].frames_well_in_view, r.runs[r.categories[0].runs[0]].selection_frame);
  EXPECT_LT(r.categories[0].frames_well_in_view, kFrames);
}

TEST(LearnFromLabels, UnknownCategoriesAndBadMasksAreErrors) {
  const Config config;
  synth::SynthSource source = cabinetOrbit(2);
  const InstanceMaskProvider truth = [&source](const RgbdFrame&) {
    return source.truth().instances;
  };
  EXPECT_THROW(
      learnFromLabels(source, truth, source.scene().objects, {"sofa"}, config, "cabinet-orbit"),
      Error);
  const InstanceMaskProvider small = [](const RgbdFrame&) {
    return cv::Mat(cv::Size(4, 4), CV_16U, cv::Scalar(0));
  };
  EXPECT_THROW(learnFromLabels(source, small, source.scene().objects, {}, config, "cabinet-orbit"),
               Error);
}

TEST(LearnFromLabels, AllMeansEveryObjectCategoryOfTheScene) {
  const Config config;
  synth::SynthSource source = cabinetOrbit(1);
  const InstanceMaskProvider truth = [&source](const RgbdFrame&) {
    return source.truth().instances;
  };
  const LabelLearningResult r =
      learnFromLabels(source, truth, source.scene().objects, {}, config, "cabinet-orbit");
  std::vector<std::string> names;
  for (const auto& c : r.categories) names.push_back(c.name);
  EXPECT_EQ(names,
            (std::vector<std::string>{"door", "file_cabinet", "chair", "refrigerator", "paper"}));
}

// GroundTruthLearner on hand-made frames: instance 5 is covered by segments 1 (6000 px, track 10)
// and 2 (3000 px, track 11); segment 3 (track 12) is the wall. Segment 2 becomes consistent on
// frame 1.
struct HandMadeFrames {
  std::vector<std::vector<MatchCandidate>> candidates;
  std::vector<std::pair<int, std::int64_t>> on1{{5, 6000}}, on2{{5, 3000}}, on3{};
  std::vector<std::vector<std::pair<int, std::int64_t>>> overlap{on1, on2, on3};
  std::vector<InstanceView> views{{5, 9000, 9000, 9000, false}};

  explicit HandMadeFrames(int frames) {
    for (int f = 0; f < frames; ++f) {
      std::vector<MatchCandidate> c(3);
      const float x = 0.01f * f;
      c[0] = {1, test::panelSfv(1.2f, 0.5f, {x, 0, 3}, 20, 80, 120), 6000, true, false, 10, {}};
      c[1] = {2, test::panelSfv(0.6f, 0.5f, {x + 0.6f, 0, 3}, 20, 80, 120), 3000, f >= 1, false, 11,
              {}};
      c[2] = {3, test::panelSfv(3.0f, 2.5f, {x, 0, 4}, 40, 20, 200), 60000, true, true, 12, {}};
      candidates.push_back(std::move(c));
    }
  }
  LabelFrame frame(int f) const {
    return {candidates[static_cast<std::size_t>(f)], overlap,     views, cv::Size(320, 240),
            Eigen::Isometry3d::Identity(),           std::nullopt};
  }
};

std::vector<LearningRun> learnHandMade(const LabelLearningParams& params, int frames = 6,
                                       float second_width = 0.5f) {
  HandMadeFrames data(frames);
  for (auto& c : data.candidates) {
    c[1].sfv.width = second_width;
    c[1].sfv.area = c[1].sfv.length * second_width;
  }
  GroundTruthLearner learner({{5, "file_cabinet", "cabinet"}}, "hand-made", params, {}, {});
  for (int f = 0; f < frames; ++f) learner.addFrame(data.frame(f));
  EXPECT_EQ(learner.frames(), frames);
  return learner.finish();
}

TEST(GroundTruthLearner, SelectsTheConsistentSegmentsOnceTheyCoverEnoughOfTheObject) {
  LabelLearningParams p;
  p.min_selected_share = 0.8;  // segment 1 alone covers 6000 / 9000: wait for segment 2
  std::vector<LearningRun> runs = learnHandMade(p);
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0].selection_frame, 1);
  EXPECT_EQ(runs[0].labels, (std::vector<int>{1, 2}));
  EXPECT_EQ(runs[0].samples, 5);  // frames 1-5
  EXPECT_EQ(runs[0].learned.segmentCount(), 2);
  EXPECT_EQ(runs[0].stop_reason, "end of the sequence");
  EXPECT_EQ(runs[0].learned.source, "hand-made frames 1-5, ground-truth instance 5 (cabinet)");

  p.min_selected_share = 0.5;  // segment 1 suffices on frame 0 (segment 2 is not consistent)
  runs = learnHandMade(p);
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0].selection_frame, 0);
  EXPECT_EQ(runs[0].labels, (std::vector<int>{1}));
  EXPECT_EQ(runs[0].samples, 6);

  p.min_selected_share = 0.8;
  p.max_segments = 1;  // the largest segment alone never covers 80 %
  EXPECT_TRUE(learnHandMade(p).empty());
}

TEST(GroundTruthLearner, StripsNarrowerThanMinSegmentWidthAreNotSelected) {
  LabelLearningParams p;
  p.min_selected_share = 0.8;  // needs both segments
  EXPECT_EQ(p.min_segment_width, 0.1);
  EXPECT_TRUE(learnHandMade(p, 6, 0.08f).empty());  // segment 2 is an 8 cm strip
  p.min_selected_share = 0.5;
  std::vector<LearningRun> runs = learnHandMade(p, 6, 0.08f);
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0].labels, (std::vector<int>{1}));
  p.min_selected_share = 0.8;
  p.min_segment_width = 0.05;
  runs = learnHandMade(p, 6, 0.08f);
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0].labels, (std::vector<int>{1, 2}));
}

TEST(GroundTruthLearner, MaxFramesEndsARunAndTheObjectIsSelectedAgain) {
  LabelLearningParams p;
  p.min_selected_share = 0.8;  // selections on frame 1 and later
  p.max_frames = 3;
  p.restart_gap = 1;
  const std::vector<LearningRun> runs = learnHandMade(p, 7);
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0].selection_frame, 1);
  EXPECT_EQ(runs[0].last_frame, 3);
  EXPECT_EQ(runs[0].stop_reason, "reached 3 frames");
  EXPECT_EQ(runs[0].samples, 3);
  EXPECT_EQ(runs[1].selection_frame, 4);
  EXPECT_EQ(runs[1].last_frame, 6);
  const TemplateStore store = storeFromRuns(runs, 3, 0);
  ASSERT_EQ(store.templateCount(), 1u);  // one object: its best run (tie: the earlier one)
  EXPECT_EQ(store.categories[0].templates[0].source,
            "hand-made frames 1-3, ground-truth instance 5 (cabinet)");
}

TEST(GroundTruthLearner, RecordsHowLongTheObjectStayedInViewAfterEachSelection) {
  // Runs end after 2 frames; the object reaches the image border from frame 5 on.
  LabelLearningParams p;
  p.min_selected_share = 0.8;  // selections on frame 1 and later
  p.max_frames = 2;
  const HandMadeFrames data(7);
  const std::vector<InstanceView> at_border{{5, 9000, 9000, 9000, true}};
  GroundTruthLearner learner({{5, "file_cabinet", "cabinet"}}, "hand-made", p, {}, {});
  for (int f = 0; f < 7; ++f) {
    LabelFrame frame = data.frame(f);
    if (f >= 5) frame.views = at_border;
    learner.addFrame(frame);
  }
  const std::vector<LearningRun> runs = learner.finish();
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0].selection_frame, 1);
  EXPECT_EQ(runs[0].last_frame, 2);
  EXPECT_EQ(runs[0].in_view_last, 4);  // still in view after its run ended
  EXPECT_EQ(runs[1].selection_frame, 3);
  EXPECT_EQ(runs[1].last_frame, 4);
  EXPECT_EQ(runs[1].in_view_last, 4);
  const int both[] = {0, 1};
  const FollowSummary s = followSummary(runs, both);
  EXPECT_EQ(s.runs, 2);
  EXPECT_EQ(s.runs_followed, 1);
  EXPECT_EQ(s.frames_in_view, 4 + 2);
  EXPECT_EQ(s.frames_followed, 2 + 2);
}

// A segment whose area jumps between frames (a seat's neighbour that the segmenter splits and
// merges differently) stands for different surfaces: it is left out of the template.
TEST(GroundTruthLearner, LeavesUnsteadySegmentsOutOfTheTemplate) {
  HandMadeFrames data(6);
  for (int f = 0; f < 6; ++f) {  // segment 2: 0.6 × 0.5 m, then 0.6 × 0.05 m, alternating
    SegmentFeatureVector& s = data.candidates[static_cast<std::size_t>(f)][1].sfv;
    if (f % 2 == 0) s = test::panelSfv(0.6f, 0.05f, s.centroid, 20, 80, 120);
  }
  LabelLearningParams p;
  p.min_selected_share = 0.8;  // selected on frame 1 with both segments
  auto learn = [&](const LabelLearningParams& params) {
    GroundTruthLearner learner({{5, "file_cabinet", "cabinet"}}, "hand-made", params, {}, {});
    for (int f = 0; f < 6; ++f) learner.addFrame(data.frame(f));
    return learner.finish();
  };
  std::vector<LearningRun> runs = learn(p);
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0].labels, (std::vector<int>{1, 2}));
  EXPECT_EQ(runs[0].samples, 5);
  EXPECT_EQ(runs[0].dropped_segments, 1);
  ASSERT_EQ(runs[0].learned.segmentCount(), 1);
  EXPECT_TRUE(runs[0].learned.edges.empty());
  EXPECT_NEAR(runs[0].learned.segments[0].mean(kLength), 1.2, 1e-6);  // the steady panel
  EXPECT_EQ(runs[0].learned.samples(), 5);

  p.max_area_spread = 0.0;  // off: both STs stay
  runs = learn(p);
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0].dropped_segments, 0);
  EXPECT_EQ(runs[0].learned.segmentCount(), 2);
}

TEST(UnstableSegments, DropsTheUnsteadyStsAndTheirEdgesOnly) {
  ObjectTemplate t(3);
  for (int k = 0; k < 4; ++k) {
    const float w = k % 2 == 0 ? 0.5f : 0.05f;  // ST 1's area alternates 0.3 / 0.03 m²
    const std::vector<SegmentFeatureVector> frame = {
        test::panelSfv(1.0f, 0.5f, {0, 0, 3}, 20, 80, 120),
        test::panelSfv(0.6f, w, {0.6f, 0, 3}, 20, 80, 120),
        test::panelSfv(0.4f, 0.4f, {0, 0.8f, 3}, 20, 80, 120)};
    t.addSample(frame);
  }
  EXPECT_EQ(unstableSegments(t, 0.5), std::vector<int>{1});  // std/mean = 0.82
  EXPECT_TRUE(unstableSegments(t, 0.9).empty());
  EXPECT_TRUE(unstableSegments(t, 0.0).empty());  // off
  const ObjectTemplate kept = withoutSegments(t, {1});
  ASSERT_EQ(kept.segmentCount(), 2);
  ASSERT_EQ(kept.edges.size(), 1u);
  EXPECT_NEAR(kept.segments[1].mean(kLength), 0.4, 1e-6);
  EXPECT_NEAR(kept.edge(0, 1).mean(kDistance), 0.8, 1e-6);  // the ET of STs 0 and 2
  EXPECT_EQ(kept.samples(), 4);

  ObjectTemplate all(1);  // every ST unsteady: the template is kept whole
  for (float w : {0.5f, 0.05f}) {
    const std::vector<SegmentFeatureVector> frame = {
        test::panelSfv(0.6f, w, {0, 0, 3}, 20, 80, 120)};
    all.addSample(frame);
  }
  EXPECT_TRUE(unstableSegments(all, 0.5).empty());
}

}  // namespace
}  // namespace segcat
