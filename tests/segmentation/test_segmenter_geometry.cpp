// Exact geometric cases for the stages that bring depth into the segmentation
// (docs/segmentation.md, "Geometry"): gap filling, the slope-aware contour filter, the crease
// filter and region merging.
#include "segcat/io.hpp"
#include "segcat/segmentation.hpp"
#include "segcat/synth.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <map>
#include <random>

namespace segcat {
namespace {

constexpr double kPi = 3.14159265358979;

// Depth of the plane n·X = d seen by a pinhole camera at pixel (u, v); 0 behind the camera.
float planeDepth(const Intrinsics& in, const Eigen::Vector3d& n, double d, int u, int v) {
  const Eigen::Vector3d ray((u - in.cx) / in.fx, (v - in.cy) / in.fy, 1.0);
  const double t = d / n.dot(ray);
  return t > 0 ? static_cast<float>(t) : 0.0f;
}

// A 640×480 frame of a plane through (0, 0, distance) whose normal is tilted by `incidence`
// degrees from the optical axis about the image x axis, in one grey with ±3 colour noise.
RgbdFrame slantedPlane(double incidence_deg, double distance, int grey) {
  RgbdFrame f;
  f.intrinsics = Intrinsics{};
  const double a = incidence_deg * kPi / 180.0;
  const Eigen::Vector3d n(0.0, std::sin(a), -std::cos(a));
  const double d = n.dot(Eigen::Vector3d(0, 0, distance));
  f.color.create(480, 640, CV_8UC3);
  f.depth.create(480, 640, CV_32F);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> noise(-3, 3);
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const float z = planeDepth(f.intrinsics, n, d, u, v);
      f.depth.at<float>(v, u) = z > 0.3f && z < 8.0f ? z : 0.0f;
      const int g = grey + noise(rng);
      f.color.at<cv::Vec3b>(v, u) = cv::Vec3b(g, g, g + 10);
    }
  }
  return f;
}

// Pixels per label inside `mask` (or everywhere with an empty mask), label 0 left out.
std::map<int, int> histogram(const cv::Mat& labels, const cv::Mat& mask = {}) {
  std::map<int, int> h;
  for (int y = 0; y < labels.rows; ++y) {
    for (int x = 0; x < labels.cols; ++x) {
      if (!mask.empty() && !mask.at<std::uint8_t>(y, x)) continue;
      const int l = labels.at<int>(y, x);
      if (l) ++h[l];
    }
  }
  return h;
}

// The most frequent label inside `mask` and its share of the mask's labelled pixels.
std::pair<int, double> dominant(const cv::Mat& labels, const cv::Mat& mask) {
  int best = 0, best_count = 0, total = 0;
  for (const auto& [l, c] : histogram(labels, mask)) {
    total += c;
    if (c > best_count) {
      best = l;
      best_count = c;
    }
  }
  return {best, total ? static_cast<double>(best_count) / total : 0.0};
}

// A table-like plane 2 m away tilted by 30°, textured by `texture(u, v)` (a grey level), with a
// uniform white sheet of paper (120×90 px) lying on it; returns the frame and the paper's mask.
template <class Texture>
std::pair<RgbdFrame, cv::Mat> texturedPlaneWithPaper(Texture texture) {
  RgbdFrame f = slantedPlane(30.0, 2.0, 0);
  cv::Mat paper(480, 640, CV_8U, cv::Scalar(0));
  paper(cv::Rect(260, 200, 120, 90)).setTo(255);
  std::mt19937 rng(9);
  std::uniform_int_distribution<int> noise(-3, 3);
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const int g = paper.at<std::uint8_t>(v, u) ? 235 + noise(rng) : texture(u, v) + noise(rng);
      f.color.at<cv::Vec3b>(v, u) = cv::Vec3b(g, g, g);
    }
  }
  return {f, paper};
}

// The dominant labels inside `mask` and outside it each hold more than `share` of their pixels,
// and differ.
void expectSeparate(const Segmentation& s, const cv::Mat& mask, double share) {
  cv::Mat rest = mask == 0;
  const auto [outside_label, outside_share] = dominant(s.labels, rest);
  const auto [inside_label, inside_share] = dominant(s.labels, mask);
  EXPECT_GT(outside_share, share) << s.count() << " segments";
  EXPECT_GT(inside_share, share);
  EXPECT_NE(outside_label, inside_label);
}

void expectOnePlaneAndSeparatePaper(const RgbdFrame& f, const cv::Mat& paper) {
  Segmenter segmenter;
  Segmentation s;
  segmenter.segment(f, s);
  expectSeparate(s, paper, 0.97);
}

TEST(SegmenterGeometry, ThinColourStripesOnAPlaneAreOneSegmentPaperOnItIsNot) {
  // Stripes 3 px wide alternating between two greys 60 levels apart (a striped carpet).
  auto [f, paper] = texturedPlaneWithPaper([](int, int v) { return (v / 3) % 2 ? 70 : 130; });
  // Without region merging the stripes stay apart (the colour-only segmentation of the thesis).
  SegmenterParams thesis;
  thesis.merge_k = 0.0f;
  Segmenter plain(thesis);
  Segmentation s;
  plain.segment(f, s);
  EXPECT_GT(s.count(), 50);
  expectOnePlaneAndSeparatePaper(f, paper);
}

TEST(SegmenterGeometry, CompressionBlocksOnAPlaneAreOneSegmentPaperOnItIsNot) {
  // 8×8 blocks, each offset by up to ±8 grey levels from 120 (JPEG blocks on a uniform floor).
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> offset(-8, 8);
  cv::Mat blocks(60, 80, CV_32S);
  for (int i = 0; i < blocks.rows * blocks.cols; ++i) blocks.at<int>(i) = 120 + offset(rng);
  auto [f, paper] =
      texturedPlaneWithPaper([&](int u, int v) { return blocks.at<int>(v / 8, u / 8); });
  expectOnePlaneAndSeparatePaper(f, paper);
}

// A wall 2 m away in grey 200 with `patch` 40 levels brighter; `mask` marks the patch.
RgbdFrame wallWithBrighterPatch(const cv::Rect& patch, cv::Mat& mask) {
  RgbdFrame f = slantedPlane(0.0, 2.0, 200);
  mask = cv::Mat(480, 640, CV_8U, cv::Scalar(0));
  mask(patch).setTo(255);
  f.color.setTo(cv::Scalar(240, 240, 250), mask);
  return f;
}

// Whether the segmenter gives the pixels inside and outside `mask` one dominant segment.
bool mergedWithItsSurroundings(Segmenter& segmenter, const RgbdFrame& f, const cv::Mat& mask) {
  Segmentation s;
  segmenter.segment(f, s);
  return dominant(s.labels, mask).first == dominant(s.labels, mask == 0).first;
}

TEST(SegmenterGeometry, AStepEdgeKeepsASheetOfPaperOffItsWallWhateverTheMergeThreshold) {
  // A sheet of 100×140 px; merge_k so large that the colour test alone would accept any two
  // coplanar regions.
  cv::Mat paper;
  const RgbdFrame f = wallWithBrighterPatch(cv::Rect(300, 150, 100, 140), paper);
  SegmenterParams p;
  p.merge_k = 1000.0f;
  p.merge_edge_veto = 0.0f;
  Segmenter no_veto(p);
  EXPECT_TRUE(mergedWithItsSurroundings(no_veto, f, paper));
  p.merge_edge_veto = SegmenterParams{}.merge_edge_veto;
  Segmenter veto(p);
  Segmentation s;
  veto.segment(f, s);
  expectSeparate(s, paper, 0.97);
  // A strip of that colour (5 px wide) is texture: it still merges.
  cv::Mat strip;
  EXPECT_TRUE(mergedWithItsSurroundings(
      veto, wallWithBrighterPatch(cv::Rect(300, 150, 5, 140), strip), strip));
  // Two parts side by side with that step (a refrigerator's two doors) lie on nothing: they
  // merge as without the veto.
  cv::Mat left;
  EXPECT_TRUE(
      mergedWithItsSurroundings(veto, wallWithBrighterPatch(cv::Rect(0, 0, 320, 480), left), left));
  // ... and so do a sheet and a part that touches both it and the wall (a frame leaning on the
  // sheet, 30 px tall across its lower edge).
  RgbdFrame touching = f;
  touching.color(cv::Rect(250, 280, 200, 30)).setTo(cv::Scalar(60, 60, 180));
  EXPECT_TRUE(mergedWithItsSurroundings(veto, touching, paper));
  // With merge_enclosure_share 0.6 the sheet lies on its wall still: the frame takes 100 of its
  // 480 boundary pixel edges.
  p.merge_enclosure_share = 0.6f;
  Segmenter mostly(p);
  mostly.segment(touching, s);
  expectSeparate(s, paper, 0.9);
}

// A wall 2 m away, grey 180 with sensor noise (uniform ±3 levels), and on it a sheet `step`
// levels brighter with the same noise.
RgbdFrame noisyWallWithSheet(const cv::Rect& sheet, int step, cv::Mat& mask) {
  RgbdFrame f = slantedPlane(0.0, 2.0, 180);
  mask = cv::Mat(480, 640, CV_8U, cv::Scalar(0));
  mask(sheet).setTo(255);
  cv::add(f.color, cv::Scalar(step, step, step), f.color, mask);
  return f;
}

TEST(SegmenterGeometry, AFaintSheetsColourStepAcrossItsOutlineKeepsItOffItsWall) {
  // A sheet 16 levels brighter: its outline's mean pixel-edge weight stays below merge_edge_veto
  // (the noise's share of each edge's weight), but the mean of the signed steps across it is the
  // step itself. merge_k so large that the colour rule alone would merge any two regions.
  cv::Mat sheet;
  const RgbdFrame f = noisyWallWithSheet(cv::Rect(300, 150, 60, 80), 16, sheet);
  SegmenterParams p;
  p.merge_k = 1000.0f;
  Segmenter edge_weights(p);
  EXPECT_TRUE(mergedWithItsSurroundings(edge_weights, f, sheet));
  p.merge_edge_contrast = 0.01f;
  Segmenter steps(p);
  Segmentation s;
  steps.segment(f, s);
  expectSeparate(s, sheet, 0.95);
  // Two halves of the wall, 16 levels apart but with a ramp across 60 px between them (a lighting
  // gradient): the step across their boundary is a small share of their mean-colour distance.
  RgbdFrame ramp = noisyWallWithSheet(cv::Rect(300, 150, 60, 80), 0, sheet);
  for (int y = 0; y < ramp.color.rows; ++y) {
    for (int x = 0; x < ramp.color.cols; ++x) {
      const int add = std::clamp((x - 290) * 16 / 60, 0, 16);
      cv::Vec3b& c = ramp.color.at<cv::Vec3b>(y, x);
      for (int k = 0; k < 3; ++k) c[k] = cv::saturate_cast<std::uint8_t>(c[k] + add);
    }
  }
  steps.segment(ramp, s);
  EXPECT_GT(dominant(s.labels, ramp.depth > 0.0f).second, 0.97) << s.count() << " segments";
}

class SlantedPlane : public ::testing::TestWithParam<double> {};

TEST_P(SlantedPlane, IsOneSegmentAtAnyIncidence) {
  // 0.8 m away: at 80° the depth step between neighbours (~2 cm) is above the 1 cm cut.
  const RgbdFrame f = slantedPlane(GetParam(), 0.8, 120);
  Segmenter segmenter;
  Segmentation s;
  segmenter.segment(f, s);
  cv::Mat valid = f.depth > 0.0f;
  EXPECT_GT(dominant(s.labels, valid).second, 0.99) << s.count() << " segments";
}

INSTANTIATE_TEST_SUITE_P(Incidence, SlantedPlane, ::testing::Values(20.0, 40.0, 60.0, 80.0));

TEST(SegmenterGeometry, SlopeTestIsWhatKeepsAGrazingPlaneWhole) {
  const RgbdFrame f = slantedPlane(80.0, 0.8, 120);
  SegmenterParams p;
  p.depth_slope = false;
  p.merge_k = 0.0f;
  Segmenter segmenter(p);
  Segmentation s;
  segmenter.segment(f, s);
  cv::Mat valid = f.depth > 0.0f;
  EXPECT_LT(dominant(s.labels, valid).second, 0.9);
}

TEST(SegmenterGeometry, BoxInFrontOfAWallIsCutOffAndItsTwoFacesAreSeparate) {
  // A wall 3 m away; a box whose front face (1.8 m) and side face (a plane at 60° to it, meeting
  // it along a vertical crease) are in front of it, all of one colour shaded per face.
  RgbdFrame f;
  f.intrinsics = Intrinsics{};
  f.color.create(480, 640, CV_8UC3);
  f.depth.create(480, 640, CV_32F);
  const Intrinsics& in = f.intrinsics;
  const Eigen::Vector3d front_n(0, 0, -1),
      side_n(-std::sin(60 * kPi / 180), 0, -std::cos(60 * kPi / 180));
  const Eigen::Vector3d crease(0.0, 0.0, 1.8);  // a point on the crease, x = 0
  cv::Mat front(480, 640, CV_8U, cv::Scalar(0)), side = front.clone(), wall = front.clone();
  std::mt19937 rng(4);
  std::uniform_int_distribution<int> noise(-3, 3);
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const bool box_rows = v >= 120 && v < 360;
      float z = 3.0f;
      int grey = 150;
      cv::Mat* mask = &wall;
      if (box_rows && u >= 200 && u < in.cx) {
        z = 1.8f;  // front face, left of the crease
        grey = 110;
        mask = &front;
      } else if (box_rows && u >= in.cx) {
        const float zs = planeDepth(in, side_n, side_n.dot(crease), u, v);
        if (zs > 0 && zs < 2.6f) {
          z = zs;
          grey = 80;
          mask = &side;
        }
      }
      f.depth.at<float>(v, u) = z;
      const int g = grey + noise(rng);
      f.color.at<cv::Vec3b>(v, u) = cv::Vec3b(g, g, g);
      mask->at<std::uint8_t>(v, u) = 255;
    }
  }
  ASSERT_GT(cv::countNonZero(side), 5000);
  Segmenter segmenter;
  Segmentation s;
  segmenter.segment(f, s);
  const auto [wall_label, wall_share] = dominant(s.labels, wall);
  const auto [front_label, front_share] = dominant(s.labels, front);
  const auto [side_label, side_share] = dominant(s.labels, side);
  EXPECT_GT(wall_share, 0.97);
  EXPECT_GT(front_share, 0.97);
  EXPECT_GT(side_share, 0.97);
  EXPECT_NE(wall_label, front_label);
  EXPECT_NE(wall_label, side_label);
  EXPECT_NE(front_label, side_label);
}

// Adds Gaussian depth noise of σ = coeff·z² (Kinect-like: ~3 mm at 1 m for coeff 0.003).
void addDepthNoise(cv::Mat& depth, double coeff, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> unit(0.0f, 1.0f);
  for (int y = 0; y < depth.rows; ++y) {
    for (int x = 0; x < depth.cols; ++x) {
      float& z = depth.at<float>(y, x);
      if (z > 0.0f) z += static_cast<float>(coeff) * z * z * unit(rng);
    }
  }
}

// A room corner 2.5 m away: two walls at 90° to each other meeting along the image's vertical
// centre line, both of one grey (no colour edge, no depth step), with depth noise 1 mm·z².
std::pair<RgbdFrame, cv::Mat> roomCorner() {
  RgbdFrame f;
  f.intrinsics = Intrinsics{};
  f.color.create(480, 640, CV_8UC3);
  f.depth.create(480, 640, CV_32F);
  const double s45 = std::sin(kPi / 4);
  const Eigen::Vector3d left_n(s45, 0, -s45), right_n(-s45, 0, -s45), crease(0, 0, 2.5);
  cv::Mat left(480, 640, CV_8U, cv::Scalar(0));
  std::mt19937 rng(6);
  std::uniform_int_distribution<int> noise(-3, 3);
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const bool is_left = u < f.intrinsics.cx;
      const Eigen::Vector3d& n = is_left ? left_n : right_n;
      f.depth.at<float>(v, u) = planeDepth(f.intrinsics, n, n.dot(crease), u, v);
      const int g = 140 + noise(rng);
      f.color.at<cv::Vec3b>(v, u) = cv::Vec3b(g, g, g);
      if (is_left) left.at<std::uint8_t>(v, u) = 255;
    }
  }
  addDepthNoise(f.depth, 0.001, 8);
  return {f, left};
}

TEST(SegmenterGeometry, TwoWallsOfOneColourMeetingInACornerAreTwoSegments) {
  auto [f, left] = roomCorner();
  Segmentation s;
  Segmenter().segment(f, s);
  expectSeparate(s, left, 0.95);
  // Without the crease filter nothing separates them: one segment covers both walls.
  SegmenterParams no_creases;
  no_creases.crease_deg = 0.0f;
  Segmenter(no_creases).segment(f, s);
  cv::Mat right = left == 0;
  EXPECT_EQ(dominant(s.labels, left).first, dominant(s.labels, right).first);
}

TEST(SegmenterGeometry, ACreaseIsContinuedToTheOutlineItEndsShortOf) {
  // A black file cabinet 3–3.8 m away on the office tour (seed 3, frame 120 of 300), its drawer
  // fronts seen obliquely beside its side face, the depth with the sensor model (noise,
  // disparity steps of ~3 cm, dropout on the black surfaces and its top). Near the top outline
  // the normal windows lose their gradients, the crease between the two faces ends short of it,
  // and the faces join around the end unless the crease is continued to the outline.
  const synth::Scene scene = synth::makeScene("office-tour", 3);
  synth::SynthParams params;
  const auto poses = synth::makeCameraPath(scene, synth::PathKind::robot, 300, 3, params.path);
  synth::Renderer renderer(scene, params, 3);
  RgbdFrame f;
  synth::FrameTruth truth;
  renderer.render(poses[120], 120, f, truth);
  const synth::SceneObject* cabinet = nullptr;  // the file cabinet filling most of the frame
  int most = 0;
  for (const synth::SceneObject& o : scene.objects) {
    const int pixels = cv::countNonZero(truth.instances == o.instance_id);
    if (o.category == synth::kFileCabinet && pixels > most) {
      cabinet = &o;
      most = pixels;
    }
  }
  ASSERT_NE(cabinet, nullptr);
  cv::Mat fronts(f.depth.size(), CV_8U, cv::Scalar(0)), side = fronts.clone();
  for (const synth::Part& p : cabinet->parts) {
    cv::Mat* mask = p.name == "body" ? &side : p.name.starts_with("drawer_") ? &fronts : nullptr;
    if (mask) mask->setTo(255, (truth.parts == p.part_id) & (f.depth > 0.0f));
  }
  ASSERT_GT(cv::countNonZero(fronts), 3000);
  ASSERT_GT(cv::countNonZero(side), 8000);
  Segmentation s;
  Segmenter().segment(f, s);
  const auto [front_label, front_share] = dominant(s.labels, fronts);
  const auto [side_label, side_share] = dominant(s.labels, side);
  EXPECT_NE(front_label, side_label);
  EXPECT_GT(front_share, 0.8);
  EXPECT_GT(side_share, 0.8);
  SegmenterParams peaks_only;
  peaks_only.crease_to_outline = false;
  Segmenter(peaks_only).segment(f, s);
  EXPECT_EQ(dominant(s.labels, fronts).first, dominant(s.labels, side).first);
}

TEST(SegmenterGeometry, ASegmentHiddenInPartByANearerOneKnowsHowMuchOfItsOutline) {
  // A door-coloured rectangle on a wall 3 m away, its lower part hidden by a box 1.5 m away, with
  // a band of missing depth above the box (the sensor's shadow at an occluding edge) or without.
  for (const int shadow : {0, 4}) {
    RgbdFrame f;
    f.intrinsics = Intrinsics{};
    f.color.create(480, 640, CV_8UC3);
    f.depth.create(480, 640, CV_32F);
    std::mt19937 rng(12);
    std::uniform_int_distribution<int> noise(-3, 3);
    cv::Mat door(480, 640, CV_8U, cv::Scalar(0)), box = door.clone();
    for (int v = 0; v < 480; ++v) {
      for (int u = 0; u < 640; ++u) {
        const bool in_box = u >= 150 && u < 490 && v >= 260;
        const bool in_door = !in_box && u >= 200 && u < 440 && v >= 60;
        cv::Vec3b c(150, 150, 150);
        if (in_door) c = cv::Vec3b(40, 80, 140);
        if (in_box) c = cv::Vec3b(90, 90, 90);
        for (int k = 0; k < 3; ++k) c[k] = cv::saturate_cast<std::uint8_t>(c[k] + noise(rng));
        f.color.at<cv::Vec3b>(v, u) = c;
        f.depth.at<float>(v, u) = in_box ? 1.5f : 3.0f;
        if (!in_box && u >= 150 && u < 490 && v >= 260 - shadow) f.depth.at<float>(v, u) = 0.0f;
        if (in_door && v < 260 - shadow) door.at<std::uint8_t>(v, u) = 255;
        if (in_box) box.at<std::uint8_t>(v, u) = 255;
      }
    }
    Segmentation s;
    Segmenter().segment(f, s);
    const auto [door_label, door_share] = dominant(s.labels, door);
    const auto [box_label, box_share] = dominant(s.labels, box);
    ASSERT_GT(door_share, 0.95) << "shadow " << shadow;
    ASSERT_GT(box_share, 0.95);
    ASSERT_NE(door_label, dominant(s.labels, (door == 0) & (box == 0) & (f.depth > 0.0f)).first);
    // The door's bottom edge, 240 of its ~2·(196 + 240) px of outline, lies on the box.
    const float occluded = s.segments[static_cast<std::size_t>(door_label) - 1].occluded;
    EXPECT_GT(occluded, 0.22f) << "shadow " << shadow;
    EXPECT_LT(occluded, 0.32f) << "shadow " << shadow;
    EXPECT_EQ(s.segments[static_cast<std::size_t>(box_label) - 1].occluded, 0.0f);
  }
}

TEST(SegmenterGeometry, ANoisySlantedPlaneHasNoCreases) {
  // 60° incidence, 1.5 m, depth noise 3 mm·z² (7 mm at the far edge): still one segment.
  RgbdFrame f = slantedPlane(60.0, 1.5, 120);
  addDepthNoise(f.depth, 0.003, 3);
  Segmenter segmenter;
  Segmentation s;
  segmenter.segment(f, s);
  cv::Mat valid = f.depth > 0.0f;
  EXPECT_GT(dominant(s.labels, valid).second, 0.97) << s.count() << " segments";
}

// Blanks depth on every `period`-th row and column.
void blankGrid(cv::Mat& depth, int period) {
  for (int y = 0; y < depth.rows; ++y) {
    for (int x = 0; x < depth.cols; ++x) {
      if (y % period == 0 || x % period == 0) depth.at<float>(y, x) = 0.0f;
    }
  }
}

TEST(SegmenterGeometry, OnePixelEmptyRowsAndColumnsAreFilled) {
  RgbdFrame f = slantedPlane(40.0, 1.5, 120);
  blankGrid(f.depth, 4);
  Segmenter segmenter;
  Segmentation s;
  segmenter.segment(f, s);
  EXPECT_EQ(s.count(), 1);
  // Every blanked pixel between readings got a label; without filling each 3×3 block is alone.
  cv::Mat labelled = s.labels > 0;
  EXPECT_GT(cv::countNonZero(labelled), 0.99 * 640 * 480);
  SegmenterParams p;
  p.fill_gap = 0;
  Segmenter unfilled(p);
  unfilled.segment(f, s);
  EXPECT_GT(s.count(), 10000);
}

TEST(SegmenterGeometry, GapsBetweenSurfacesApartInDepthAreNotFilled) {
  RgbdFrame f = slantedPlane(0.0, 1.0, 120);
  f.depth.colRange(0, 320).setTo(1.0f);
  f.depth.colRange(320, 640).setTo(2.0f);
  f.depth.colRange(319, 321).setTo(0.0f);  // a 2 px shadow between a near and a far surface
  Segmenter segmenter;
  Segmentation s;
  segmenter.segment(f, s);
  EXPECT_EQ(s.labels.at<int>(240, 319), 0);
  EXPECT_EQ(s.labels.at<int>(240, 320), 0);
  EXPECT_NE(s.labels.at<int>(240, 318), s.labels.at<int>(240, 321));
}

TEST(SegmenterGeometry, RealFrameWithEmptyRowsAndColumnsKeepsItsSegmentCount) {
  SEGCAT_SHARED_DATA(dir, "7scenes-redkitchen-tsdf");
  SourceOptions options;
  options.count = 3;
  options.step = 50;
  auto source = openSource(dir.string(), options);
  RgbdFrame frame;
  Segmenter segmenter;
  Segmentation s;
  while (source->next(frame)) {
    segmenter.segment(frame, s);
    const int original = s.count();
    blankGrid(frame.depth, 4);
    segmenter.segment(frame, s);
    EXPECT_LE(s.count(), 1.5 * original) << frame.name;
    EXPECT_GE(s.count(), original / 1.5) << frame.name;
  }
}

TEST(SegmenterGeometry, ThesisStagesOnlyWhenTheGeometryIsOff) {
  // fill_gap 0, depth_slope off, crease_deg 0 and merge_k 0 is the thesis segmenter (tested
  // against the reference implementation); the defaults give fewer segments on the textured plane.
  auto [f, paper] = texturedPlaneWithPaper([](int, int v) { return (v / 3) % 2 ? 70 : 130; });
  SegmenterParams off;
  off.fill_gap = 0;
  off.depth_slope = false;
  off.crease_deg = 0.0f;
  off.merge_k = 0.0f;
  Segmentation a, b;
  Segmenter(off).segment(f, a);
  Segmenter().segment(f, b);
  EXPECT_GT(a.count(), 10 * b.count());
}

// A plane 2 m away (30° incidence), its left half grey 120 and its right half 120 + step.
RgbdFrame twoGreyHalves(int step) {
  RgbdFrame f = slantedPlane(30.0, 2.0, 0);
  test::paintGreyHalves(f.color, step, 4);
  return f;
}

// Prior samples on an 8-px grid: track ID `left` on the left half, `right` on the right half.
std::vector<PriorSample> halvesPrior(std::int64_t left, std::int64_t right) {
  std::vector<PriorSample> prior;
  for (int v = 4; v < 480; v += 8) {
    for (int u = 4; u < 640; u += 8) prior.push_back({u, v, u < 320 ? left : right});
  }
  return prior;
}

// Number of distinct labels covering the left and the right half (their dominant labels).
int halvesSegments(const Segmentation& s) {
  cv::Mat left(480, 640, CV_8U, cv::Scalar(0));
  left(cv::Rect(0, 0, 320, 480)).setTo(255);
  const cv::Mat right = left == 0;
  return dominant(s.labels, left).first == dominant(s.labels, right).first ? 1 : 2;
}

TEST(SegmenterGeometry, ThePriorWidensTheMergeOfRegionsThatWereOneSegment) {
  // A 26-level step: on its own the boundary is too strong to merge the halves.
  const RgbdFrame f = twoGreyHalves(26);
  Segmenter segmenter;
  Segmentation s;
  segmenter.segment(f, s);
  EXPECT_EQ(halvesSegments(s), 2);
  segmenter.segment(f, s, halvesPrior(7, 9));  // they were apart: stay apart
  EXPECT_EQ(halvesSegments(s), 2);
  segmenter.segment(f, s, halvesPrior(7, 7));  // they were one segment: stay one
  EXPECT_EQ(halvesSegments(s), 1);
  // The widening is bounded: a 54-level step stays a boundary whatever the prior.
  segmenter.segment(twoGreyHalves(54), s, halvesPrior(7, 7));
  EXPECT_EQ(halvesSegments(s), 2);
  // Off, the prior changes nothing.
  SegmenterParams off;
  off.merge_prior_same = off.merge_prior_different = 0.0f;
  Segmenter plain(off);
  plain.segment(f, s, halvesPrior(7, 7));
  EXPECT_EQ(halvesSegments(s), 2);
}

TEST(SegmenterGeometry, ThePriorNarrowsTheMergeOfRegionsThatWereTwo) {
  // A 14-level step: weak enough on its own to merge.
  const RgbdFrame f = twoGreyHalves(14);
  SegmenterParams p;
  p.merge_prior_different = 0.5f;
  Segmenter segmenter(p);
  Segmentation s;
  segmenter.segment(f, s);
  EXPECT_EQ(halvesSegments(s), 1);
  segmenter.segment(f, s, halvesPrior(7, 7));
  EXPECT_EQ(halvesSegments(s), 1);
  segmenter.segment(f, s, halvesPrior(7, 9));  // they were apart: stay apart
  EXPECT_EQ(halvesSegments(s), 2);
  // A region without a majority (half its samples 7, half 9) has no prior: merged as on its own.
  std::vector<PriorSample> mixed = halvesPrior(7, 9);
  for (PriorSample& sample : mixed) {
    if (sample.u < 320 && (sample.v / 8) % 2) sample.id = 9;
  }
  segmenter.segment(f, s, mixed);
  EXPECT_EQ(halvesSegments(s), 1);
  // Samples off the image or without an ID are ignored.
  segmenter.segment(f, s, std::vector<PriorSample>{{-1, 5, 7}, {700, 5, 9}, {5, 5, 0}});
  EXPECT_EQ(halvesSegments(s), 1);
}

TEST(SegmenterGeometry, BadGeometryParametersAreRejected) {
  SegmenterParams p;
  p.fill_gap = -1;
  EXPECT_THROW(Segmenter{p}, Error);
  p = {};
  p.merge_k = -1.0f;
  EXPECT_THROW(Segmenter{p}, Error);
  p = {};
  p.merge_plane_coeff = std::nanf("");
  EXPECT_THROW(Segmenter{p}, Error);
  p = {};
  p.crease_deg = 181.0f;
  EXPECT_THROW(Segmenter{p}, Error);
  p = {};
  p.merge_enclosure_share = 1.5f;
  EXPECT_THROW(Segmenter{p}, Error);
  p = {};
  p.merge_edge_contrast = -0.01f;
  EXPECT_THROW(Segmenter{p}, Error);
  p = {};
  p.crease_deg = -1.0f;
  EXPECT_THROW(Segmenter{p}, Error);
  p = {};
  p.normal_radius = 0;
  EXPECT_THROW(Segmenter{p}, Error);
  p = {};
  p.merge_prior_different = 1.0f;  // would make every threshold 0 or negative
  EXPECT_THROW(Segmenter{p}, Error);
  p = {};
  p.merge_prior_same = -0.5f;
  EXPECT_THROW(Segmenter{p}, Error);
}

}  // namespace
}  // namespace segcat
