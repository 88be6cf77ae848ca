// Learning from ground-truth labels (learnFromLabels) on short rendered sequences.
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
  EXPECT_LE(cat.templates.size(), static_cast<std::size_t>(config.label_learning.max_templates));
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

TEST(LearnFromLabels, RestartsAfterAStopAndKeepsTheLongestRuns) {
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
  EXPECT_EQ(kept, 2);
  ASSERT_EQ(cat.templates.size(), 2u);
  EXPECT_EQ(cat.templates[0].samples(), 6);
  // Ties go to the earlier selection.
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
  config = Config{};
  config.label_learning.border_margin = 200;  // 320 × 240: nothing is 200 px from every edge
  r = learnCabinet(config);
  EXPECT_TRUE(r.categories[0].runs.empty());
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

}  // namespace
}  // namespace segcat
