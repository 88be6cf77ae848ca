// Table 6.3 scoring on hand-made masks and detections with known FP/FN counts.
#include "objects/sfv_fixtures.hpp"
#include "segcat/config.hpp"
#include "segcat/eval_detection.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

namespace segcat {
namespace {

// A 20×40 frame: door (instance 1) in columns 2..9, chair (instance 2) in columns 20..29.
cv::Mat twoObjects() {
  cv::Mat gt(20, 40, CV_16U, cv::Scalar(0));
  gt(cv::Rect(2, 2, 8, 16)).setTo(1);
  gt(cv::Rect(20, 5, 10, 10)).setTo(2);
  return gt;
}

std::vector<TruthObject> twoTruths(bool chair_in_view = true) {
  return {{1, "door", true}, {2, "chair", chair_in_view}};
}

TEST(DetectionScorer, CountsFramesAndObjectsWithThesisDefinitions) {
  DetectionScorer scorer;
  const cv::Mat gt = twoObjects();
  // Frame 1: the door detected exactly, the chair missed.
  cv::Mat objects(gt.size(), CV_16U, cv::Scalar(0));
  objects.setTo(1, gt == 1);
  scorer.addFrame(twoTruths(), gt, objects, {"door"});
  // Frame 2: a "door" on the chair (false) and the chair as chair (true).
  objects.setTo(0);
  objects(cv::Rect(20, 5, 10, 5)).setTo(1);
  objects(cv::Rect(20, 10, 10, 5)).setTo(2);
  scorer.addFrame(twoTruths(), gt, objects, {"door", "chair"});
  // Frame 3: the door detected with 60 % of the mask on it (true) plus a false door on empty
  // floor; the chair is out of view and not detected (not a miss).
  objects.setTo(0);
  objects(cv::Rect(2, 2, 8, 15)).setTo(1);   // 120 px on the door
  objects(cv::Rect(10, 2, 8, 10)).setTo(1);  // 80 px beside it: 60 % inside → true
  objects(cv::Rect(32, 0, 4, 4)).setTo(2);   // a second door on nothing: false
  scorer.addFrame(twoTruths(false), gt, objects, {"door", "door"});
  // Frame 4: a door with only 40 % of its mask inside the door: false, and the door is missed.
  objects.setTo(0);
  objects(cv::Rect(2, 2, 4, 10)).setTo(1);   // 40 px inside
  objects(cv::Rect(10, 2, 6, 10)).setTo(1);  // 60 px outside
  scorer.addFrame(twoTruths(false), gt, objects, {"door"});

  ASSERT_EQ(scorer.frames(), 4);
  const CategoryCounts& door = scorer.counts().at("door");
  EXPECT_EQ(door.frames_with_detection, 4);
  EXPECT_EQ(door.frames_with_false_detection, 3);  // frames 2, 3, 4
  EXPECT_EQ(door.objects_in_view, 4);
  EXPECT_EQ(door.objects_missed, 2);  // frames 2 and 4
  EXPECT_EQ(door.true_detections, 2);
  EXPECT_EQ(door.false_detections, 3);
  EXPECT_DOUBLE_EQ(door.fpRate(), 0.75);
  EXPECT_DOUBLE_EQ(door.fnRate(), 0.5);
  const CategoryCounts& chair = scorer.counts().at("chair");
  EXPECT_EQ(chair.frames_with_detection, 1);
  EXPECT_EQ(chair.frames_with_false_detection, 0);
  EXPECT_EQ(chair.objects_in_view, 2);
  EXPECT_EQ(chair.objects_missed, 1);  // frame 1
  EXPECT_DOUBLE_EQ(chair.fpRate(), 0.0);
  EXPECT_DOUBLE_EQ(chair.fnRate(), 0.5);
}

TEST(DetectionScorer, RatesAreNanWithoutDenominatorAndJsonSaysNull) {
  DetectionScorer scorer;
  scorer.addFrame({{1, "paper", false}}, std::vector<ScoredDetection>{});
  const CategoryCounts& paper = scorer.counts().at("paper");
  EXPECT_TRUE(std::isnan(paper.fpRate()));
  EXPECT_TRUE(std::isnan(paper.fnRate()));
  const nlohmann::json j = countsToJson(scorer.counts());
  EXPECT_TRUE(j["paper"]["fp"].is_null());
  EXPECT_TRUE(j["paper"]["fn"].is_null());
}

TEST(DetectionScorer, TwoInstancesOfOneCategoryAreMissedSeparately) {
  // Two chairs in view, one detected: 1 of 2 object-frames missed; a detection spread half and
  // half over both is true on neither (no single instance holds most of it).
  DetectionScorer scorer;
  const std::vector<TruthObject> truth = {{1, "chair", true}, {2, "chair", true}};
  scorer.addFrame(truth, {{"chair", 100, {{1, 90}}}});
  scorer.addFrame(truth, {{"chair", 100, {{1, 50}, {2, 50}}}});
  const CategoryCounts& c = scorer.counts().at("chair");
  EXPECT_EQ(c.objects_in_view, 4);
  EXPECT_EQ(c.objects_missed, 3);
  EXPECT_EQ(c.frames_with_false_detection, 1);
  EXPECT_EQ(c.frames_with_detection, 2);
}

TEST(DetectionScorer, MaskValueWithoutDetectionIsAnError) {
  DetectionScorer scorer;
  const cv::Mat gt = twoObjects();
  cv::Mat objects(gt.size(), CV_16U, cv::Scalar(3));
  EXPECT_THROW(scorer.addFrame(twoTruths(), gt, objects, {"door"}), Error);
  EXPECT_THROW(scorer.addFrame(twoTruths(), gt, cv::Mat(5, 5, CV_16U, cv::Scalar(0)), {}), Error);
}

TEST(BoxTruth, InViewOnlyWhenTheBoxIsInsideAndOffTheBorder) {
  const cv::Size image(640, 480);
  const FrameGroundTruth inside = boxTruth(cv::Rect(174, 23, 385, 373), image, "cabinet");
  ASSERT_EQ(inside.objects.size(), 1u);
  EXPECT_TRUE(inside.objects[0].in_view);
  EXPECT_EQ(cv::countNonZero(inside.instances), 385 * 373);
  EXPECT_FALSE(boxTruth(cv::Rect(0, 23, 100, 100), image, "cabinet").objects[0].in_view);
  EXPECT_FALSE(boxTruth(cv::Rect(600, 23, 40, 100), image, "cabinet").objects[0].in_view);
  const FrameGroundTruth cut = boxTruth(cv::Rect(600, 400, 100, 100), image, "cabinet");
  EXPECT_FALSE(cut.objects[0].in_view);
  EXPECT_EQ(cv::countNonZero(cut.instances), 40 * 80);
  EXPECT_FALSE(boxTruth(cv::Rect(), image, "cabinet").objects[0].in_view);
}

TEST(ReadCubeSlamBoxes, OneBasedCornersBecomeZeroBased) {
  test::TempDir dir;
  std::ofstream(dir / "0000.txt") << "175\t24\t385\t373\t0.42\n";
  std::ofstream(dir / "0002.txt") << "\n";
  std::ofstream(dir / "0003.txt") << "12 x\n";
  const std::string pattern = (dir.path() / "%04d.txt").string();
  const auto boxes = readCubeSlamBoxes(pattern, 3);
  ASSERT_EQ(boxes.size(), 3u);
  EXPECT_EQ(boxes[0], cv::Rect(174, 23, 385, 373));
  EXPECT_EQ(boxes[1], cv::Rect());  // missing file
  EXPECT_EQ(boxes[2], cv::Rect());  // empty file
  EXPECT_THROW(readCubeSlamBoxes(pattern, 4), Error);
}

TEST(SynthTruthObjects, InViewNeedsFovPixelsDepthAndNoBorder) {
  // A camera at the origin looking along +x (world z up); a 1 m cube 3 m ahead, one at 6 m,
  // one half out of the image.
  const Intrinsics k{100, 100, 49.5, 39.5, 100, 80};
  const Eigen::Isometry3d world_from_camera =
      synth::lookAt(Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 0, 1));
  std::vector<synth::SceneObject> objects(4);
  const int categories[4] = {synth::kDoor, synth::kChair, synth::kPaper, synth::kBackground};
  const double ahead[4] = {3.0, 6.0, 3.0, 8.0};
  const double side[4] = {0.0, 0.0, 1.5, 0.0};
  for (int i = 0; i < 4; ++i) {
    objects[i].category = categories[i];
    objects[i].instance_id = i + 1;
    objects[i].world_from_object = Eigen::Translation3d(ahead[i], side[i], 0.5);
    objects[i].bbox_min = Eigen::Vector3d(-0.25, -0.25, 0.0);
    objects[i].bbox_max = Eigen::Vector3d(0.25, 0.25, 0.5);
  }
  cv::Mat gt(80, 100, CV_16U, cv::Scalar(4));
  cv::Mat depth(80, 100, CV_32F, cv::Scalar(8.0f));
  gt(cv::Rect(40, 30, 20, 20)).setTo(1);  // the near cube, seen whole
  depth(cv::Rect(40, 30, 20, 20)).setTo(3.0f);
  gt(cv::Rect(70, 30, 6, 6)).setTo(2);  // the far cube: out of range, few pixels
  depth(cv::Rect(70, 30, 6, 6)).setTo(6.0f);
  gt(cv::Rect(0, 30, 10, 20)).setTo(3);  // cut by the left border
  depth(cv::Rect(0, 30, 10, 20)).setTo(3.0f);
  DetectionEvalParams p;
  p.min_pixels = 30;
  auto truth = synthTruthObjects(gt, depth, objects, world_from_camera, k, p);
  ASSERT_EQ(truth.size(), 3u);  // structure left out
  EXPECT_EQ(truth[0].category, "door");
  EXPECT_TRUE(truth[0].in_view);
  EXPECT_FALSE(truth[1].in_view);   // 36 px, and 6 m > max_range
  EXPECT_FALSE(truth[2].in_view);   // on the border (and its box leaves the image)
  EXPECT_EQ(truth[0].pixels, 400);  // pixels and box give the mask and box IoU of detections
  EXPECT_EQ(truth[0].box, cv::Rect(40, 30, 20, 20));
  EXPECT_EQ(truth[1].pixels, 36);
  // Half the near cube's pixels without depth: still ≥ 50 %; 60 % missing: out.
  depth(cv::Rect(40, 30, 10, 20)).setTo(0.0f);
  EXPECT_TRUE(synthTruthObjects(gt, depth, objects, world_from_camera, k, p)[0].in_view);
  depth(cv::Rect(40, 30, 12, 20)).setTo(0.0f);
  EXPECT_FALSE(synthTruthObjects(gt, depth, objects, world_from_camera, k, p)[0].in_view);
  // The far cube comes in range but has too few pixels.
  depth.setTo(3.0f);
  p.max_range = 7.0;
  p.min_pixels = 40;
  truth = synthTruthObjects(gt, depth, objects, world_from_camera, k, p);
  EXPECT_FALSE(truth[1].in_view);  // 36 px
  gt(cv::Rect(70, 30, 6, 6)).setTo(4);
  gt(cv::Rect(70, 25, 7, 7)).setTo(2);  // 49 px
  EXPECT_TRUE(synthTruthObjects(gt, depth, objects, world_from_camera, k, p)[1].in_view);
}

TEST(DetectionScorer, ObjectMaskDetectionsHavePixelsBoxAndOverlap) {
  cv::Mat gt(20, 30, CV_16U, cv::Scalar(0)), objects(20, 30, CV_16U, cv::Scalar(0));
  gt(cv::Rect(2, 2, 10, 10)).setTo(5);
  objects(cv::Rect(4, 3, 10, 6)).setTo(1);  // 60 px, 48 of them on instance 5
  objects(cv::Rect(20, 10, 3, 4)).setTo(2);
  const auto found = overlapDetections(gt, objects, {"door", "paper"});
  ASSERT_EQ(found.size(), 2u);
  EXPECT_EQ(found[0].category, "door");
  EXPECT_EQ(found[0].pixels, 60);
  EXPECT_EQ(found[0].box, cv::Rect(4, 3, 10, 6));
  ASSERT_EQ(found[0].overlap.size(), 1u);
  EXPECT_EQ(found[0].overlap[0], std::make_pair(5, std::int64_t{48}));
  EXPECT_EQ(found[1].pixels, 12);
  EXPECT_EQ(found[1].box, cv::Rect(20, 10, 3, 4));
  EXPECT_TRUE(found[1].overlap.empty());
  // Scored against a door of 100 px in a 10×10 box: mask IoU 48 / 112, box IoU 48 / 112.
  DetectionScorer scorer;
  scorer.addFrame({{5, "door", true, 100, cv::Rect(2, 2, 10, 10)}}, found);
  const CategoryCounts& door = scorer.counts().at("door");
  EXPECT_EQ(door.true_detections, 1);
  EXPECT_DOUBLE_EQ(door.meanMaskIou(), 48.0 / 112.0);
  EXPECT_DOUBLE_EQ(door.meanBoxIou(), 48.0 / 112.0);
}

}  // namespace
}  // namespace segcat

namespace segcat {
namespace {

MatchCandidate onObject(int label, const SegmentFeatureVector& sfv, bool consistent = true) {
  return test::matchCandidate(label, sfv, 100, consistent);
}

// One frame: the candidates, each lying entirely on GT instance `instance` (in view).
RecordedFrame frameOn(int instance, const std::string& category,
                      std::vector<MatchCandidate> candidates) {
  RecordedFrame f;
  f.truth = {{instance, category, true}};
  for (const MatchCandidate& c : candidates) f.label_overlap.push_back({{instance, c.pixels}});
  f.candidates = std::move(candidates);
  return f;
}

// scoreRecorded says why a trackable object was missed: no segment passing SegmentMatch (and
// which feature kept the best one out), or a segment that passed without a detection following.
TEST(ScoreRecorded, ExplainsWhyTrackableObjectsWereMissed) {
  const SegmentFeatureVector door = test::panelSfv(2.0f, 0.9f, {0, 0, 3}, 20, 80, 160);
  const SegmentFeatureVector seat =
      test::panelSfv(0.45f, 0.42f, {0, 0.3f, 2}, 170, 80, 160, {0, -1, 0});
  const SegmentFeatureVector back = test::panelSfv(0.5f, 0.4f, {0, 0, 2.2f}, 170, 80, 160);
  TemplateStore store;
  ObjectTemplate d(1), c(2);
  d.addSample(std::vector<SegmentFeatureVector>{door});
  c.addSample(std::vector<SegmentFeatureVector>{seat, back});
  store.category("door").templates.push_back(d);
  store.category("chair").templates.push_back(c);
  SegmentFeatureVector other_hue = door;
  other_hue.hue = 120;  // 100 hue units from the template: far beyond the 10-unit floor
  const std::vector<RecordedFrame> frames = {
      frameOn(1, "door", {onObject(1, door)}),         // detected
      frameOn(1, "door", {onObject(1, other_hue)}),    // missed: hue
      frameOn(1, "door", {onObject(1, door, false)}),  // missed, not trackable
      frameOn(2, "chair", {onObject(1, seat)}),        // the seat alone: |O| − 1 = 1 edge
  };
  const auto counts = scoreRecorded(frames, store, test::unitMatcherParams());
  const CategoryCounts& dc = counts.at("door");
  EXPECT_EQ(dc.objects_in_view, 3);
  EXPECT_EQ(dc.objects_missed, 2);
  EXPECT_EQ(dc.objects_trackable, 2);
  EXPECT_EQ(dc.missed_trackable, 1);
  EXPECT_EQ(dc.missed_no_segment_match, 1);
  EXPECT_EQ(dc.missed_limited_by[kHue], 1);
  EXPECT_EQ(dc.missed_segment_matched, 0);
  const CategoryCounts& cc = counts.at("chair");
  EXPECT_EQ(cc.objects_missed, 1);
  EXPECT_EQ(cc.missed_trackable, 1);
  EXPECT_EQ(cc.missed_no_segment_match, 0);
  EXPECT_EQ(cc.missed_segment_matched, 1);
  const nlohmann::json j = countsToJson(counts);
  EXPECT_EQ(j["door"]["missed_trackable"]["limited_by"]["hue"], 1);
}

}  // namespace
}  // namespace segcat

namespace segcat {
namespace {

// Instance ids are per sequence: the same id in two training sequences is two objects, while two
// runs on one object of one sequence give one template (the run with more samples).
TEST(StoreFromRuns, KeepsOneTemplatePerObjectOfEverySequence) {
  const SegmentFeatureVector door = test::panelSfv(2.0f, 0.9f, {0, 0, 3}, 20, 80, 160);
  auto run = [&](const std::string& sequence, int instance, int samples) {
    LearningRun r;
    r.category = "door";
    r.sequence = sequence;
    r.instance = instance;
    r.learned = ObjectTemplate(1);
    for (int i = 0; i < samples; ++i) r.learned.addSample(std::vector<SegmentFeatureVector>{door});
    r.samples = samples;
    return r;
  };
  const std::vector<LearningRun> runs = {run("seed 1", 5, 10), run("seed 1", 5, 30),
                                         run("seed 2", 5, 20), run("seed 2", 7, 5),
                                         run("seed 2", 8, 4)};
  const TemplateStore several = storeFromRuns(runs, 5, 0);
  ASSERT_EQ(several.categories.size(), 1u);
  const auto& templates = several.categories[0].templates;
  // seed 1 #5 (best of two runs), seed 2 #5, seed 2 #7; seed 2 #8 has fewer than 5 samples
  ASSERT_EQ(templates.size(), 3u);
  EXPECT_EQ(templates[0].samples(), 30);
  EXPECT_EQ(templates[1].samples(), 20);
  EXPECT_EQ(templates[2].samples(), 5);
  EXPECT_EQ(storeFromRuns(runs, 5, 1).categories[0].templates.front().samples(), 30);
  EXPECT_EQ(storeFromRuns(runs, 5, 2).categories[0].templates.size(), 2u);
  EXPECT_EQ(chooseRuns(runs, "door", 5, 0), (std::vector<int>{1, 2, 3}));
  EXPECT_TRUE(chooseRuns(runs, "chair", 5, 0).empty());
}

}  // namespace
}  // namespace segcat

namespace segcat {
namespace {

// A true detection adds its mask IoU and bounding-box IoU with the GT instance it hits; a false
// one adds nothing; unknown GT pixels give no IoU.
TEST(DetectionScorer, SumsMaskAndBoxIouOfTrueDetections) {
  DetectionScorer scorer;
  const std::vector<TruthObject> truth = {{1, "door", true, 200, cv::Rect(0, 0, 10, 20)}};
  ScoredDetection hit{"door", 150, {{1, 100}}, cv::Rect(0, 0, 10, 15)};
  ScoredDetection wrong{"door", 100, {{1, 10}}, cv::Rect(30, 0, 10, 10)};
  scorer.addFrame(truth, {hit, wrong});
  const CategoryCounts& c = scorer.counts().at("door");
  EXPECT_EQ(c.iou_detections, 1);
  EXPECT_DOUBLE_EQ(c.meanMaskIou(), 100.0 / (150 + 200 - 100));
  EXPECT_EQ(c.box_iou_detections, 1);
  EXPECT_DOUBLE_EQ(c.meanBoxIou(), 150.0 / 200.0);
  const nlohmann::json j = countsToJson(scorer.counts());
  EXPECT_EQ(j["door"]["mean_mask_iou"], 0.4);
  EXPECT_EQ(j["door"]["mean_box_iou"], 0.75);
  DetectionScorer unknown;
  unknown.addFrame({{1, "door", true}}, {hit});
  EXPECT_EQ(unknown.counts().at("door").iou_detections, 0);
  EXPECT_TRUE(std::isnan(unknown.counts().at("door").meanMaskIou()));
  const FrameGroundTruth box = boxTruth(cv::Rect(600, 400, 100, 100), cv::Size(640, 480), "c");
  EXPECT_EQ(box.objects[0].pixels, 40 * 80);
  EXPECT_EQ(box.objects[0].box, cv::Rect(600, 400, 40, 80));
}

// A record of `n` frames in which one door segment (label 1, track 7) is always consistent and
// lies on GT instance 1 (known pixels and box) — except frame `unlabelled`, which has no box.
std::vector<RecordedFrame> doorRecord(int n, int unlabelled) {
  const SegmentFeatureVector door = test::panelSfv(2.0f, 0.9f, {0, 0, 3}, 20, 80, 160);
  std::vector<RecordedFrame> frames;
  for (int i = 0; i < n; ++i) {
    RecordedFrame f = frameOn(1, "door", {test::matchCandidate(1, door, 100, true, 7)});
    if (i == unlabelled) {  // as boxTruth without a box: nothing in view, no pixel on it
      f.truth[0].in_view = false;
      f.label_overlap = {{}};
    } else {
      f.truth[0].pixels = 200;
      f.truth[0].box = cv::Rect(0, 0, 10, 20);
    }
    f.label_boxes = {cv::Rect(0, 0, 10, 10)};
    frames.push_back(std::move(f));
  }
  return frames;
}

Config unitConfig() {
  Config config;
  config.matcher = test::unitMatcherParams();
  config.learner.max_missing_frames = 0;
  return config;
}

// learnFromSelection follows the selection with one TemplateLearner up to `last_frame` only.
TEST(LearnFromSelection, FollowsTheSelectionUpToTheLastFrame) {
  const std::vector<RecordedFrame> frames = doorRecord(6, -1);
  const std::vector<int> labels = {1};
  const LearningRun run = learnFromSelection(frames, 1, labels, 3, "door", unitConfig(), "rec");
  EXPECT_EQ(run.selection_frame, 1);
  EXPECT_EQ(run.last_frame, 3);
  EXPECT_EQ(run.samples, 3);  // frames 1, 2, 3: consistent from the selection on
  EXPECT_EQ(run.learned.samples(), 3);
  EXPECT_EQ(run.learned.segmentCount(), 1);
  EXPECT_EQ(run.stop_reason, "end of the frames");
  EXPECT_EQ(run.learned.source, "rec frames 1-3");
  EXPECT_EQ(learnFromSelection(frames, 0, labels, -1, "door", unitConfig(), "rec").last_frame, 5);
  EXPECT_THROW(learnFromSelection(frames, 6, labels, -1, "door", unitConfig(), "rec"), Error);
}

// evaluateSelection learns on frames 0..learn_frames-1 and scores only later, labelled frames.
TEST(EvaluateSelection, ScoresOnlyHeldOutLabelledFrames) {
  const std::vector<RecordedFrame> frames = doorRecord(6, 4);
  const std::vector<int> labels = {1};
  SelectionEvalParams p;
  p.learn_frames = 3;
  const SelectionEval e = evaluateSelection(frames, labels, "door", unitConfig(), p, {}, "rec");
  ASSERT_TRUE(e.learned);
  EXPECT_EQ(e.run.last_frame, 2);
  EXPECT_EQ(e.run.samples, 3);
  EXPECT_EQ(e.first_test, 3);
  EXPECT_EQ(e.last_test, 5);
  EXPECT_EQ(e.unlabelled, std::vector<int>{4});
  const CategoryCounts& c = e.counts.at("door");
  EXPECT_EQ(c.objects_in_view, 2);  // frames 3 and 5
  EXPECT_EQ(c.objects_missed, 0);
  EXPECT_EQ(c.frames_with_detection, 2);
  EXPECT_EQ(c.frames_with_false_detection, 0);
  EXPECT_DOUBLE_EQ(c.meanMaskIou(), 0.5);  // 100 of the 200 box pixels
  EXPECT_DOUBLE_EQ(c.meanBoxIou(), 0.5);
  p.score_unlabelled = true;  // frame 4: its detection has no instance to lie on
  const SelectionEval all = evaluateSelection(frames, labels, "door", unitConfig(), p, {}, "rec");
  EXPECT_TRUE(all.unlabelled.empty());
  EXPECT_EQ(all.counts.at("door").frames_with_false_detection, 1);
  p.learn_frames = 6;  // nothing left to test on
  EXPECT_THROW(evaluateSelection(frames, labels, "door", unitConfig(), p, {}, "rec"), Error);
}

}  // namespace
}  // namespace segcat
