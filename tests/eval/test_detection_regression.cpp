// Detection regression (not timed): learn the file cabinet of a short synthetic cabinet-orbit
// sequence from its ground truth and detect it again on the same frames, keeping FN/FP under the
// values measured when this test was written plus a margin (docs/detection.md). In-sample on
// purpose: at this size (40 frames, 320×240, so that it runs in seconds also under ASan) the
// held-out seed 2 gave FN 100 % (k 16, global σ floors; docs/detection.md), so a held-out
// bound could not fail; this one guards the chain record → learn → match → score.
#include "segcat/config.hpp"
#include "segcat/eval_detection.hpp"

#include <gtest/gtest.h>

namespace segcat {
namespace {

std::vector<RecordedFrame> record(std::uint32_t seed, const DetectionEvalParams& eval) {
  synth::SynthParams params;
  params.setResolution(320, 240);
  params.path.orbit_period = 12.0;  // s per turn: 40 frames see the cabinet from ~40° of arc
  synth::Scene scene = synth::makeScene("cabinet-orbit", seed);
  auto poses = synth::makeCameraPath(scene, synth::PathKind::orbit, 40, seed, params.path);
  synth::SynthSource source(std::move(scene), std::move(poses), params, seed);
  Pipeline pipeline{Config{}};
  return recordSequence(source, pipeline, synthSourceTruth(source, eval));
}

TEST(DetectionRegression, CabinetOrbitLearnedFromTruthIsFoundAgain) {
  DetectionEvalParams eval;
  eval.min_pixels = 100;  // 400 px at 640×480
  const Config config;    // the one learner from ground truth, as `learn --from-labels`
  const auto frames = record(1, eval);
  const auto runs = learnFromTruth(frames, {"file_cabinet"}, config.label_learning, config.learner,
                                   config.matcher.sigma, "cabinet-orbit seed 1");
  const TemplateStore store = storeFromRuns(runs, config.label_learning.min_samples, 1);
  ASSERT_FALSE(store.categories.empty()) << "no learning run gave a template";
  ASSERT_EQ(store.templateCount(), 1u);
  const MatcherParams matcher;  // the σ chosen on the training tours (docs/detection.md)
  const auto counts = scoreRecorded(frames, store, matcher, eval);
  ASSERT_TRUE(counts.count("file_cabinet"));
  const CategoryCounts& c = counts.at("file_cabinet");
  // Measured with the defaults (segmenter k 32 with the crease filter continued to the outline,
  // the file cabinet's own σ, motion auto = the poses, the tracker scoring colour and centroid,
  // the one learner from ground truth): 40 in view, 37 trackable, 5 missed (FN 0.125), 35 frames
  // with a detection, none false. (Without the continuation 3 missed: at 320×240 the crease
  // between the cabinet's front and side also breaks in mid-height in some frames, so its faces
  // are one segment in those and two in the others.)
  EXPECT_EQ(c.objects_in_view, 40);
  EXPECT_EQ(c.objects_trackable, 37);
  EXPECT_EQ(c.objects_missed, 5);
  EXPECT_EQ(c.frames_with_detection, 35);
  EXPECT_EQ(c.frames_with_false_detection, 0);
  EXPECT_LE(c.fnRate(), 0.25);
  EXPECT_LE(c.fpRate(), 0.10);
}

}  // namespace
}  // namespace segcat
