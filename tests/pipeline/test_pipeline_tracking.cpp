// Pipeline segment → features → track on rendered synthetic frames: stable IDs on a static scene,
// the timing fields, empty frames.
#include "segcat/pipeline.hpp"
#include "segcat/synth.hpp"

#include <gtest/gtest.h>

#include <map>
#include <set>

namespace segcat {
namespace {

// A static camera on the synthetic tabletop, 160x120 (fast), sensor noise on.
synth::SynthSource staticTabletop(int frames) {
  synth::SynthParams params;
  params.setResolution(160, 120);
  const synth::Scene scene = synth::makeScene("tabletop-static", 2);
  return synth::SynthSource(
      scene, synth::makeCameraPath(scene, synth::PathKind::still, frames, 2, params.path), params,
      2);
}

TEST(PipelineTracking, StaticSequenceKeepsTheIdsOfLargeSegments) {
  constexpr int kFrames = 10;
  synth::SynthSource source = staticTabletop(kFrames);
  Pipeline pipeline;
  RgbdFrame frame;
  std::map<std::int64_t, int> frames_per_large_id;  // segments of ≥ 300 px (2 % of the image)
  std::int64_t large_pixels_last = 0, large_consistent_pixels_last = 0;
  for (int i = 0; source.next(frame); ++i) {
    const PipelineResult& r = pipeline.process(frame);
    ASSERT_GT(r.segmentation.count(), 0);
    ASSERT_EQ(r.sfvs.size(), static_cast<std::size_t>(r.segmentation.count()));
    ASSERT_EQ(r.tracked.segments.size(), r.sfvs.size());
    EXPECT_EQ(r.tracked.frame, i);
    std::set<std::int64_t> ids;
    for (std::size_t s = 0; s < r.tracked.segments.size(); ++s) {
      const TrackedSegment& t = r.tracked.segments[s];
      EXPECT_EQ(t.label, static_cast<int>(s) + 1);
      EXPECT_TRUE(ids.insert(t.id).second) << "ID " << t.id << " given twice in frame " << i;
      // Lifetimes are 1, 2, 3 in frames 0..2: nobody is consistent (> L = 3) before frame 3.
      if (i < 3) {
        EXPECT_FALSE(t.consistent) << "frame " << i;
      }
      const int pixels = r.segmentation.segments[s].pixels;
      if (pixels >= 300) {
        ++frames_per_large_id[t.id];
        if (i == kFrames - 1) {
          large_pixels_last += pixels;
          if (t.consistent) large_consistent_pixels_last += pixels;
        }
      }
    }
    // Timing: every stage ran and the total covers them.
    EXPECT_GT(r.timing_ms.segment, 0.0);
    EXPECT_GT(r.timing_ms.features, 0.0);
    EXPECT_GT(r.timing_ms.track, 0.0);
    EXPECT_GE(r.timing_ms.total,
              r.timing_ms.segment + r.timing_ms.features + r.timing_ms.track - 1e-6);
  }
  // The large surfaces (table, walls, the bigger objects) keep one ID over the whole sequence and
  // are consistent at its end; a new ID for one of them would show up as an ID seen less often.
  int kept = 0;
  for (const auto& [id, n] : frames_per_large_id) kept += n == kFrames;
  EXPECT_GE(kept, 3);
  ASSERT_GT(large_pixels_last, 0);
  EXPECT_GT(static_cast<double>(large_consistent_pixels_last) / large_pixels_last, 0.9);
}

TEST(PipelineTracking, SameFramesGiveTheSameIdsAfterReset) {
  synth::SynthSource source = staticTabletop(5);
  std::vector<RgbdFrame> frames;
  for (RgbdFrame f; source.next(f);) {
    f.color = f.color.clone();
    f.depth = f.depth.clone();
    frames.push_back(f);
  }
  Pipeline pipeline;
  std::vector<std::vector<std::int64_t>> first;
  for (const RgbdFrame& f : frames) {
    std::vector<std::int64_t> ids;
    for (const TrackedSegment& t : pipeline.process(f).tracked.segments) ids.push_back(t.id);
    first.push_back(ids);
  }
  // After reset() the tracker starts over: new IDs (they keep counting up), the same association.
  pipeline.reset();
  std::int64_t offset = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const PipelineResult& r = pipeline.process(frames[i]);
    ASSERT_EQ(r.tracked.segments.size(), first[i].size());
    if (i == 0) offset = r.tracked.segments[0].id - first[0][0];
    EXPECT_GT(offset, 0);
    for (std::size_t s = 0; s < first[i].size(); ++s) {
      EXPECT_EQ(r.tracked.segments[s].id, first[i][s] + offset) << "frame " << i;
    }
  }
}

TEST(PipelineTracking, EmptyFramesGiveNoSegments) {
  synth::SynthSource source = staticTabletop(3);
  Pipeline pipeline;
  RgbdFrame frame;
  ASSERT_TRUE(source.next(frame));
  pipeline.process(frame);
  // No depth anywhere: no segments, nothing tracked, the timing still filled in.
  RgbdFrame dark = frame;
  dark.depth = cv::Mat::zeros(frame.depth.size(), CV_32F);
  dark.color = frame.color.clone();
  const PipelineResult& r = pipeline.process(dark);
  EXPECT_EQ(r.segmentation.count(), 0);
  EXPECT_TRUE(r.sfvs.empty());
  EXPECT_TRUE(r.tracked.segments.empty());
  EXPECT_GE(r.timing_ms.total, 0.0);
  // A frame without images at all.
  const PipelineResult& e = pipeline.process(RgbdFrame{});
  EXPECT_EQ(e.segmentation.count(), 0);
  EXPECT_TRUE(e.tracked.segments.empty());
  // The pipeline goes on with the next real frame.
  ASSERT_TRUE(source.next(frame));
  const PipelineResult& next = pipeline.process(frame);
  EXPECT_GT(next.segmentation.count(), 0);
  EXPECT_EQ(next.tracked.segments.size(), static_cast<std::size_t>(next.segmentation.count()));
  // Mismatched sizes are an error, not a crash.
  RgbdFrame bad = frame;
  bad.depth = cv::Mat::zeros(10, 10, CV_32F);
  EXPECT_THROW(pipeline.process(bad), Error);
}

}  // namespace
}  // namespace segcat
