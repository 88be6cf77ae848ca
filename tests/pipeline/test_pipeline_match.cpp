// The match stage of the Pipeline: learn a file cabinet from a rendered orbit with TemplateLearner,
// then detect it in later frames of the same orbit.
#include "segcat/learning.hpp"
#include "segcat/pipeline.hpp"
#include "segcat/result_copy.hpp"
#include "segcat/synth.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>

namespace segcat {
namespace {

struct Rendered {
  RgbdFrame frame;
  cv::Mat instances;  // CV_16U ground-truth instance ids
};

// A short orbit around the cabinet of the cabinet-orbit preset, 320 × 240 (fast to render), without
// the sensor model (exact frames: the test is about the match stage, not the tracker under noise).
std::vector<Rendered> renderOrbit(int frames, int& cabinet_instance) {
  const synth::Scene scene = synth::makeScene("cabinet-orbit", 3);
  cabinet_instance = 0;
  for (const synth::SceneObject& o : scene.objects) {
    if (o.category == synth::kFileCabinet) cabinet_instance = o.instance_id;
  }
  synth::SynthParams params;
  params.setResolution(320, 240);
  params.sensor.enabled = false;
  auto poses = synth::makeCameraPath(scene, synth::PathKind::orbit, frames, 3, params.path);
  synth::SynthSource source(scene, poses, params, 3);
  std::vector<Rendered> out;
  RgbdFrame frame;
  while (source.next(frame)) {
    Rendered r;
    r.frame = frame;
    r.frame.color = frame.color.clone();
    r.frame.depth = frame.depth.clone();
    r.instances = source.truth().instances.clone();
    out.push_back(std::move(r));
  }
  return out;
}

class PipelineMatch : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { frames_ = new std::vector<Rendered>(renderOrbit(36, cabinet_)); }
  static void TearDownTestSuite() {
    delete frames_;
    frames_ = nullptr;
  }
  static std::vector<Rendered>* frames_;
  static int cabinet_;
};
std::vector<Rendered>* PipelineMatch::frames_ = nullptr;
int PipelineMatch::cabinet_ = 0;

// The first `count` pre-rendered frames as a stream.
class RenderedSource : public FrameSource {
 public:
  RenderedSource(const std::vector<Rendered>& frames, std::size_t count)
      : frames_(frames), count_(std::min(count, frames.size())) {}
  bool next(RgbdFrame& frame) override {
    if (next_ >= count_) return false;
    frame = frames_[next_++].frame;
    return true;
  }
  std::optional<std::size_t> size() const override { return count_ - next_; }
  std::string name() const override { return "cabinet orbit"; }
  std::string format() const override { return "synth"; }

 private:
  const std::vector<Rendered>& frames_;
  std::size_t count_;
  std::size_t next_ = 0;
};

// Learns the cabinet from the ground truth of the first `learn_frames` frames (learnFromLabels,
// as `segcat learn --from-labels`).
ObjectTemplate learnCabinet(const std::vector<Rendered>& frames, int learn_frames) {
  RenderedSource source(frames, static_cast<std::size_t>(learn_frames));
  const LabelLearningResult learned = learnFromLabels(
      source,
      [&](const RgbdFrame& frame) {
        return frames[static_cast<std::size_t>(frame.index)].instances;
      },
      synth::makeScene("cabinet-orbit", 3).objects, {"file_cabinet"}, Config{}, "orbit");
  if (learned.categories.empty() || learned.categories[0].templates.empty()) return {};
  return learned.categories[0].templates[0];
}

TEST_F(PipelineMatch, DetectsTheLearnedCabinetInsideItsGroundTruth) {
  ASSERT_GT(cabinet_, 0);
  const int learn_frames = 16;
  const ObjectTemplate learned = learnCabinet(*frames_, learn_frames);
  ASSERT_GE(learned.segmentCount(), 1);
  ASSERT_GE(learned.samples(), 3) << "the cabinet was not followed long enough to learn";
  TemplateStore store;
  store.category("file_cabinet").templates.push_back(learned);
  store.category("door");  // a category without templates detects nothing and must not disturb

  Pipeline pipeline;
  pipeline.setTemplates(store);
  ASSERT_NE(pipeline.matcher(), nullptr);
  int frames_with_detection = 0, later_frames = 0;
  for (std::size_t i = 0; i < frames_->size(); ++i) {
    const Rendered& f = (*frames_)[i];
    const PipelineResult& r = pipeline.process(f.frame);
    ASSERT_EQ(r.objects.type(), CV_16U);
    ASSERT_EQ(r.objects.size(), f.frame.depth.size());
    ASSERT_EQ(r.candidates.size(), r.segmentation.segments.size());
    EXPECT_GE(r.timing_ms.match, 0.0);
    // The mask holds exactly the detections' instance numbers.
    double lo = 0, hi = 0;
    cv::minMaxLoc(r.objects, &lo, &hi);
    EXPECT_EQ(static_cast<std::size_t>(hi), r.detections.size());
    if (static_cast<int>(i) < learn_frames) continue;
    ++later_frames;
    bool found = false;
    for (const Detection& d : r.detections) {
      EXPECT_EQ(d.category, "file_cabinet");
      ASSERT_TRUE(d.world.has_value()) << "synthetic frames have poses";
      const cv::Mat mine = r.objects == d.instance;
      const int pixels = cv::countNonZero(mine);
      const int inside = cv::countNonZero(mine & (f.instances == cabinet_));
      ASSERT_GT(pixels, 0);
      EXPECT_GT(inside, 0.8 * pixels) << "frame " << i << ": detection mostly off the cabinet";
      found = found || inside > 0.8 * pixels;
    }
    frames_with_detection += found;
  }
  std::printf("cabinet detected in %d of %d later frames\n", frames_with_detection, later_frames);
  EXPECT_GE(frames_with_detection, later_frames * 3 / 4);
}

// The stream runner's copy of a result stays what it was while the Pipeline goes on, and equals
// the result member by member (labels, objects, detections, segments, tracking).
TEST_F(PipelineMatch, ACopiedResultSurvivesTheNextFrame) {
  const ObjectTemplate learned = learnCabinet(*frames_, 16);
  ASSERT_GE(learned.segmentCount(), 1);
  TemplateStore store;
  store.category("file_cabinet").templates.push_back(learned);
  Pipeline pipeline;
  pipeline.setTemplates(store);
  PipelineResult copy;
  std::vector<Detection> detections;
  int compared = 0, with_detections = 0;
  for (std::size_t i = 16; i < frames_->size(); ++i) {
    const PipelineResult& r = pipeline.process((*frames_)[i].frame);
    copyPipelineResult(r, copy, detections);
    const cv::Mat labels = r.segmentation.labels.clone();
    const cv::Mat objects = r.objects.clone();
    const std::vector<Detection> expected(r.detections.begin(), r.detections.end());
    const std::size_t segments = r.segmentation.segments.size();
    if (i + 1 < frames_->size()) pipeline.process((*frames_)[i + 1].frame);  // overwrites r
    EXPECT_EQ(cv::countNonZero(copy.segmentation.labels != labels), 0);
    EXPECT_EQ(cv::countNonZero(copy.objects != objects), 0);
    EXPECT_EQ(copy.segmentation.segments.size(), segments);
    EXPECT_EQ(copy.tracked.segments.size(), segments);
    EXPECT_EQ(copy.candidates.size(), segments);
    EXPECT_EQ(copy.sfvs.size(), segments);
    ASSERT_EQ(copy.detections.size(), expected.size());
    EXPECT_EQ(copy.detections.data(), detections.data());
    for (std::size_t d = 0; d < expected.size(); ++d) {
      EXPECT_EQ(copy.detections[d].category, expected[d].category);
      EXPECT_EQ(copy.detections[d].instance, expected[d].instance);
      EXPECT_EQ(copy.detections[d].labels, expected[d].labels);
      EXPECT_EQ(copy.detections[d].score, expected[d].score);
    }
    with_detections += expected.empty() ? 0 : 1;
    ++compared;
  }
  EXPECT_EQ(compared, 20);
  EXPECT_GE(with_detections, 10);  // the copy of detections was exercised
}

TEST_F(PipelineMatch, AnEmptyStoreOrNoStoreDetectsNothing) {
  Pipeline with_empty;
  with_empty.setTemplates(TemplateStore{});
  Pipeline without;
  for (std::size_t i = 0; i < 8; ++i) {
    const PipelineResult& a = with_empty.process((*frames_)[i].frame);
    EXPECT_TRUE(a.detections.empty());
    EXPECT_EQ(a.candidates.size(), a.segmentation.segments.size());
    EXPECT_EQ(cv::countNonZero(a.objects), 0);
    const PipelineResult& b = without.process((*frames_)[i].frame);
    EXPECT_TRUE(b.detections.empty());
    EXPECT_TRUE(b.candidates.empty());
    EXPECT_EQ(b.objects.type(), CV_16U);
    EXPECT_EQ(cv::countNonZero(b.objects), 0);
    EXPECT_EQ(b.timing_ms.match, 0.0);
  }
  without.clearTemplates();
  EXPECT_EQ(without.matcher(), nullptr);
}

TEST_F(PipelineMatch, DetectionJsonAndOverlay) {
  const ObjectTemplate learned = learnCabinet(*frames_, 16);
  TemplateStore store;
  store.category("file_cabinet").templates.push_back(learned);
  Pipeline pipeline;
  pipeline.setTemplates(store);
  const PipelineResult* hit = nullptr;
  std::size_t index = 0;
  for (std::size_t i = 0; i < frames_->size() && hit == nullptr; ++i) {
    const PipelineResult& r = pipeline.process((*frames_)[i].frame);
    if (i >= 16 && !r.detections.empty()) {
      hit = &r;
      index = i;
    }
  }
  ASSERT_NE(hit, nullptr);
  const nlohmann::json j = detectionsToJson(*hit);
  ASSERT_EQ(j.size(), hit->detections.size());
  EXPECT_EQ(j[0]["category"], "file_cabinet");
  EXPECT_EQ(j[0]["instance"], 1);
  EXPECT_EQ(j[0]["pixels"].get<int>(), cv::countNonZero(hit->objects == 1));
  EXPECT_EQ(j[0]["world"].size(), 3u);
  const nlohmann::json timing = timingToJson(hit->timing_ms, true);
  EXPECT_TRUE(timing.contains("match"));
  EXPECT_FALSE(timingToJson(hit->timing_ms, false).contains("match"));

  cv::Mat overlay;
  const cv::Mat& color = (*frames_)[index].frame.color;
  drawDetectionOverlay(color, *hit, overlay);
  ASSERT_EQ(overlay.size(), color.size());
  // Pixels of the detection change colour; background pixels far from it keep theirs.
  cv::Mat diff;
  cv::absdiff(overlay, color, diff);
  cv::Mat changed;
  cv::cvtColor(diff, changed, cv::COLOR_BGR2GRAY);
  const cv::Mat inside = hit->objects == 1;
  EXPECT_GT(cv::countNonZero((changed > 0) & inside), 0.9 * cv::countNonZero(inside));
  EXPECT_EQ(detectionColor("file_cabinet"), synth::categoryColor(synth::kFileCabinet));
  EXPECT_EQ(detectionColor("mug"), detectionColor("mug"));
  EXPECT_NE(detectionColor("mug"), detectionColor("lamp"));
}

}  // namespace
}  // namespace segcat
