// The learner end to end (issue 16): rendered frames through the Pipeline, a selection made the
// way `segcat learn --select-mask` makes it (selectMaskToLearn on the selection frame's
// segmentation), then TemplateLearner frame by frame as in apps/segcat/cmd_learn.cpp
// runScripted. The scene: a file cabinet against a wall and a chair between it and the camera's
// path, which hides the cabinet for three keyframes; and the same run with a keyframe dropped.
#include "segcat/config.hpp"
#include "segcat/learning.hpp"
#include "segcat/objects.hpp"
#include "segcat/pipeline.hpp"
#include "segcat/synth.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

namespace segcat {
namespace {

constexpr int kFrames = 25;
constexpr int kFirstHidden = 9;  // frames 9, 10, 11: no pixel of the cabinet is visible
constexpr int kLastHidden = 11;

// cabinet-orbit seed 9 supplies a 0.44 × 0.68 × 1.03 m file cabinet (beige, three drawers), a
// grey office chair (0.60 m wide, backrest top at 1.04 m), the room and its lights. The cabinet
// stands against the north wall (face y = 3.5), its front to −y; the chair stands 1.1 m in front
// of it with its backrest to the camera.
struct OcclusionScene {
  synth::Scene scene;
  int cabinet = 0;  // ground-truth instance ids
  int chair = 0;
  int cabinet_body = 0;  // part id of the cabinet's carcass (its side and top faces)
};

OcclusionScene makeOcclusionScene() {
  const synth::Scene preset = synth::makeScene("cabinet-orbit", 9);
  OcclusionScene s;
  s.scene.name = "cabinet-behind-chair";
  s.scene.seed = preset.seed;
  s.scene.ambient = preset.ambient;
  s.scene.lights = preset.lights;
  for (synth::SceneObject o : preset.objects) {
    if (o.category == synth::kFileCabinet) {
      const double depth = o.bbox_max.y() - o.bbox_min.y();
      o.world_from_object = Eigen::Translation3d(0, 3.5 - depth / 2 - 0.02, 0) *
                            Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitZ());
      s.cabinet = o.instance_id;
      for (const synth::Part& p : o.parts) {
        if (p.name == "body") s.cabinet_body = p.part_id;
      }
    } else if (o.category == synth::kChair) {
      o.world_from_object = Eigen::Isometry3d(Eigen::Translation3d(0, 1.72, 0));
      s.chair = o.instance_id;
    } else if (o.category != synth::kBackground) {
      continue;  // no door, refrigerator, paper or poster
    }
    s.scene.objects.push_back(std::move(o));
  }
  s.scene.finalize(s.scene.name);
  return s;
}

// Keyframes 0.2 m apart (a camera at 1 m/s, keyframes at 5 Hz) on a straight line 2.2 m in
// front of the cabinet, x from −2.0 to +2.8 m, 1 m high, always looking at the cabinet: the
// chair, 1.1 m from the line, sweeps across the cabinet and hides it on frames 9–11.
// At `fps` other than 5 the same line at the same 1 m/s, with (kFrames − 1)·fps/5 + 1 frames.
std::vector<Eigen::Isometry3d> pastTheChair(int fps = 5) {
  std::vector<Eigen::Isometry3d> poses;
  const int frames = (kFrames - 1) * fps / 5 + 1;
  for (int i = 0; i < frames; ++i) {
    poses.push_back(synth::lookAt({-2.0 + 1.0 / fps * i, 0.6, 1.0}, {0.0, 3.5, 0.3}));
  }
  return poses;
}

// What one learning run did, per source frame.
struct Followed {
  std::vector<int> cabinet_pixels;  // per frame: visible pixels of the cabinet (ground truth)
  std::vector<int> sample_frames;   // frames whose observation became a sample
  std::vector<int> waited_frames;   // frames where a selected segment was missing, not fatal
  int stop_frame = -1;              // frame on which learning stopped; -1 = the end of the input
  std::string stop_reason;
  int reassociations = 0;
  std::vector<std::int64_t> track_ids;  // per frame: the followed track ID (-1: none)
  double min_share_on_cabinet = 1.0;    // of the followed segments' pixels on sampled frames
  ObjectTemplate learned;
};

// The cabinet's front selected on frame 0, as `learn --frame 0 --select-mask` with its ground-truth
// mask (the carcass left out: its side face turns out of view within the first frames), then
// followed, with the frame times as `learn` passes them. `dropped`: a source frame the pipeline
// never sees (a dropped frame). `fps`: 5 (keyframes 0.2 s apart) or a video rate.
Followed learnPastTheChair(const Config& config, std::optional<int> dropped = std::nullopt,
                           int fps = 5) {
  const OcclusionScene s = makeOcclusionScene();
  synth::SynthParams params;
  params.setResolution(320, 240);
  params.path.fps = fps;
  synth::SynthSource source(s.scene, pastTheChair(fps), params, 1);
  Pipeline pipeline(config);
  std::vector<MatchCandidate> candidates;
  std::optional<TemplateLearner> learner;
  Followed out;
  RgbdFrame frame;
  while (source.next(frame)) {
    const int f = frame.index;
    const cv::Mat& instances = source.truth().instances;
    out.cabinet_pixels.push_back(cv::countNonZero(instances == s.cabinet));
    out.track_ids.push_back(-1);
    if (dropped && f == *dropped) continue;
    const PipelineResult& r = pipeline.process(frame);
    matchCandidates(r, candidates);
    const std::int64_t before = learner ? learner->samples() : 0;
    if (!learner) {
      cv::Mat front = instances == s.cabinet;
      front.setTo(0, source.truth().parts == s.cabinet_body);
      const std::vector<int> labels =
          selectMaskToLearn(r.segmentation, front, config, "cabinet-behind-chair");
      learner.emplace(candidates, labels, frame.world_from_camera, config.learner,
                      config.matcher.sigma, frame.timestamp);
    } else {
      learner->addFrame(candidates, frame.world_from_camera, frame.timestamp);
    }
    if (learner->status() == TemplateLearner::Status::kStopped) {
      out.stop_frame = f;
      out.stop_reason = learner->stopReason();
      break;
    }
    const std::vector<int>& current = learner->currentLabels();
    out.track_ids.back() = learner->trackIds().front();
    if (std::count(current.begin(), current.end(), 0) > 0) out.waited_frames.push_back(f);
    if (learner->samples() > before) {
      out.sample_frames.push_back(f);
      for (int l : current) {
        const cv::Mat segment = r.segmentation.labels == l;
        const double on = cv::countNonZero(segment & (instances == s.cabinet));
        out.min_share_on_cabinet =
            std::min(out.min_share_on_cabinet, on / std::max(1, cv::countNonZero(segment)));
      }
    }
  }
  out.reassociations = learner->reassociations();
  out.learned = learner->objectTemplate();
  return out;
}

int countFrom(const std::vector<int>& frames, int first) {
  return static_cast<int>(
      std::count_if(frames.begin(), frames.end(), [first](int f) { return f >= first; }));
}

TEST(LearnPastAnOccluder, TheSceneHidesTheCabinetOnFramesNineToEleven) {
  const Followed run = learnPastTheChair(Config{});
  ASSERT_EQ(run.cabinet_pixels.size(), static_cast<std::size_t>(kFrames));
  for (int f = 0; f < kFrames; ++f) {
    if (f >= kFirstHidden && f <= kLastHidden) {
      EXPECT_EQ(run.cabinet_pixels[f], 0) << "frame " << f;
    } else {
      EXPECT_GT(run.cabinet_pixels[f], 0) << "frame " << f;
    }
  }
  // Unoccluded on the first and last frames: 5252 and 3967 of 76800 px (measured).
  EXPECT_GT(run.cabinet_pixels.front(), 3000);
  EXPECT_GT(run.cabinet_pixels.back(), 3000);
}

// Measured (default parameters): one segment selected (the front), samples on frames 4–7, then
// the chair comes in; the segment is missing on frames 9–11 (waited: max_missing_frames 3),
// re-associated on frame 12 (a new track ID on the cabinet's reappearing half) and on frame 13
// (the tracker changes that ID once more), consistent again from frame 17: samples on frames
// 17–24, 12 in all, to the last frame.
TEST(LearnPastAnOccluder, FollowsTheCabinetAcrossTheChair) {
  const Config config;
  const Followed run = learnPastTheChair(config);
  EXPECT_EQ(run.stop_frame, -1) << run.stop_reason;  // followed to the last frame
  EXPECT_EQ(run.learned.segmentCount(), 1);
  EXPECT_EQ(run.learned.samples(), static_cast<std::int64_t>(run.sample_frames.size()));
  EXPECT_GE(static_cast<int>(run.sample_frames.size()) - countFrom(run.sample_frames, kFirstHidden),
            3)
      << "samples before the chair";
  EXPECT_GE(countFrom(run.sample_frames, kLastHidden + 1), 6) << "samples after the chair";
  EXPECT_GE(countFrom(run.sample_frames, kFrames - 4), 4) << "samples on frames 21-24";
  // No sample while the cabinet is hidden; every hidden frame was waited for.
  for (int f = kFirstHidden; f <= kLastHidden; ++f) {
    EXPECT_EQ(std::count(run.sample_frames.begin(), run.sample_frames.end(), f), 0) << f;
    EXPECT_EQ(std::count(run.waited_frames.begin(), run.waited_frames.end(), f), 1) << f;
  }
  EXPECT_LE(run.waited_frames.size(), 5u);
  // The cabinet came back under a new track ID: the learner re-associated it.
  EXPECT_GE(run.reassociations, 1);
  EXPECT_NE(run.track_ids.back(), run.track_ids.front());
  // The template describes the cabinet: on every sampled frame the followed segment lies on the
  // cabinet's ground-truth instance (measured ≥ 99.7 % of its pixels).
  EXPECT_GE(run.min_share_on_cabinet, 0.95);
}

// Without the mechanism the run ends at the chair: with neither waiting nor re-association (the
// thesis's rule) on the first hidden frame; with either alone by frame 12 (waiting alone: the
// cabinet comes back under a new ID; re-association alone: nothing to re-associate on frame 9).
TEST(LearnPastAnOccluder, WithoutWaitingAndReassociationTheRunEndsAtTheChair) {
  struct Variant {
    bool reassociate;
    int max_missing_frames;
  };
  for (const Variant v : {Variant{false, 0}, Variant{false, 3}, Variant{true, 0}}) {
    Config config;
    config.learner.reassociate = v.reassociate;
    config.learner.max_missing_frames = v.max_missing_frames;
    config.learner.max_missing_seconds = 0.0;  // the wait in frames only
    const Followed run = learnPastTheChair(config);
    SCOPED_TRACE("reassociate " + std::to_string(v.reassociate) + ", max_missing_frames " +
                 std::to_string(v.max_missing_frames));
    EXPECT_GE(run.stop_frame, kFirstHidden - 1);
    EXPECT_LE(run.stop_frame, kLastHidden + 1);
    EXPECT_NE(run.stop_reason.find("was lost"), std::string::npos) << run.stop_reason;
    EXPECT_EQ(countFrom(run.sample_frames, kFirstHidden), 0);
    if (!v.reassociate && v.max_missing_frames == 0) {
      EXPECT_EQ(run.stop_frame, kFirstHidden);
    }
  }
}

// The same pass as video at 30 Hz: the cabinet is hidden for 13 frames, and its segment is gone
// for longer (partly hidden, it splits before it vanishes). Waiting 3 frames (0.1 s) loses it;
// the wait of max_missing_seconds (1 s) since it was last seen carries the run past the chair.
TEST(LearnPastAnOccluder, AtThirtyHertzTheWaitInSecondsCarriesTheRunPastTheChair) {
  const int last_hidden = (kLastHidden + 1) * 6;  // frame 72: the cabinet is back by then
  Config config;
  const Followed run = learnPastTheChair(config, std::nullopt, 30);
  EXPECT_EQ(run.stop_frame, -1) << run.stop_reason;
  EXPECT_GT(run.waited_frames.size(), 3u);
  EXPECT_GE(countFrom(run.sample_frames, last_hidden), 20) << "samples after the chair";
  EXPECT_GE(run.min_share_on_cabinet, 0.95);
  config.learner.max_missing_seconds = 0.0;
  const Followed frames_only = learnPastTheChair(config, std::nullopt, 30);
  EXPECT_GE(frames_only.stop_frame, kFirstHidden * 6 - 6);
  EXPECT_LE(frames_only.stop_frame, last_hidden);
  EXPECT_EQ(countFrom(frames_only.sample_frames, last_hidden), 0);
}

// A dropped keyframe: the pipeline never sees source frame 19 (or 6), so the camera moves 0.4 m
// between two delivered frames. The followed track ID survives the jump (the tracker's motion
// compensation uses the poses) and sampling goes on to the last frame.
TEST(LearnPastAnOccluder, ContinuesAcrossADroppedFrame) {
  const Config config;
  const Followed reference = learnPastTheChair(config);
  for (const int dropped : {19, 6}) {
    SCOPED_TRACE("frame " + std::to_string(dropped) + " dropped");
    const Followed run = learnPastTheChair(config, dropped);
    EXPECT_EQ(run.stop_frame, -1) << run.stop_reason;
    EXPECT_EQ(std::count(run.sample_frames.begin(), run.sample_frames.end(), dropped), 0);
    EXPECT_EQ(std::count(run.waited_frames.begin(), run.waited_frames.end(), dropped), 0);
    // The same ID on both sides of the gap, not a re-association.
    EXPECT_EQ(run.track_ids[dropped - 1], run.track_ids[dropped + 1]);
    EXPECT_GE(run.track_ids[dropped + 1], 0);
    EXPECT_EQ(run.reassociations, reference.reassociations);
    EXPECT_GE(countFrom(run.sample_frames, dropped + 1), 4) << "samples after the gap";
    EXPECT_GE(run.min_share_on_cabinet, 0.95);
  }
}

}  // namespace
}  // namespace segcat
