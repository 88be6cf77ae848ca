// Renderer: geometric exactness with the sensor model off, and the sensor model's effects.
#include "segcat/synth.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

namespace segcat::synth {
namespace {

// A world with a wall whose front face is the plane x = `distance`, seen by a camera at the origin
// looking along +x (camera z = world x, camera x = −world y, camera y = −world z).
SceneObject wallAt(double distance, bool dark = false) {
  SceneObject wall;
  wall.category = kBackground;
  wall.name = "wall";
  Part p;
  p.primitive = Primitive::box;
  p.name = "wall";
  p.size = Eigen::Vector3d(0.1, 40, 40);
  p.object_from_part.translation() = Eigen::Vector3d(distance + 0.05, 0, 0);
  p.rgb = {200, 180, 160};
  p.dark = dark;
  wall.parts.push_back(p);
  return wall;
}

SceneObject boxObject(const Eigen::Isometry3d& pose, const Eigen::Vector3d& size) {
  SceneObject o;
  o.category = kDistractor;
  o.name = "box";
  o.world_from_object = pose;
  Part p;
  p.primitive = Primitive::box;
  p.name = "box";
  p.size = size;
  p.rgb = {40, 120, 220};
  o.parts.push_back(p);
  return o;
}

Eigen::Isometry3d lookingAlongX() {
  return lookAt({0, 0, 0}, {1, 0, 0});
}

SynthParams exactParams(int width, int height) {
  SynthParams params;
  params.setResolution(width, height);
  params.sensor.enabled = false;
  return params;
}

// Only the named sensor effect switched on.
SynthParams onlyEffect(int width, int height, bool SensorParams::*effect) {
  SynthParams params;
  params.setResolution(width, height);
  SensorParams& s = params.sensor;
  s.depth_noise = s.quantisation = s.range_limits = s.grazing_dropout = s.material_dropout =
      s.projector_shadow = s.colour_noise = s.exposure_change = false;
  s.*effect = true;
  return params;
}

struct Rendered {
  RgbdFrame frame;
  FrameTruth truth;
};

Rendered render(const Scene& scene, const SynthParams& params, const Eigen::Isometry3d& pose,
                int frame_index = 0, std::uint32_t seed = 1) {
  Renderer renderer(scene, params, seed);
  Rendered r;
  renderer.render(pose, frame_index, r.frame, r.truth);
  return r;
}

TEST(SynthRender, FrontoParallelWallHasExactDepthEverywhere) {
  for (const double distance : {0.75, 2.0, 3.3}) {
    Scene scene;
    scene.add(wallAt(distance));
    const Rendered r = render(scene, exactParams(640, 480), lookingAlongX());
    // Principal point (319.5, 239.5) lies between pixels; its four neighbours and every other pixel
    // see the plane at camera z = distance exactly.
    EXPECT_EQ(r.frame.depth.at<float>(239, 319), static_cast<float>(distance));
    EXPECT_EQ(r.frame.depth.at<float>(240, 320), static_cast<float>(distance));
    double lo = 0, hi = 0;
    cv::minMaxLoc(r.frame.depth, &lo, &hi);
    EXPECT_NEAR(lo, distance, 1e-6);
    EXPECT_NEAR(hi, distance, 1e-6);
    EXPECT_EQ(cv::countNonZero(r.truth.instances == 1), 640 * 480);
  }
}

TEST(SynthRender, BoxPixelsBackProjectOntoItsFaces) {
  Scene scene;
  scene.add(wallAt(5.0));
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(2.1, 0.15, -0.1);
  pose.rotate(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()));
  pose.rotate(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()));
  const Eigen::Vector3d size(0.5, 0.4, 0.3);
  scene.add(boxObject(pose, size));
  const Eigen::Isometry3d camera = lookingAlongX();
  SynthParams params = exactParams(320, 240);
  const Rendered r = render(scene, params, camera);
  const Intrinsics k = params.intrinsics();
  int pixels = 0;
  double worst = 0;
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      if (r.truth.instances.at<std::uint16_t>(v, u) != 2) continue;
      const Eigen::Vector3d p_cam = backProject(k, u, v, r.frame.depth.at<float>(v, u));
      const Eigen::Vector3d p_box = pose.inverse() * (camera * p_cam);
      // Distance outside (+) or inside (−) the box's surface: 0 on a face.
      const double signed_distance = (p_box.cwiseAbs() - 0.5 * size).maxCoeff();
      worst = std::max(worst, std::abs(signed_distance));
      ++pixels;
    }
  }
  EXPECT_GT(pixels, 1000);
  EXPECT_LT(worst, 1e-3);
}

TEST(SynthRender, InstanceMaskMatchesProjectedRectangle) {
  Scene scene;
  scene.add(wallAt(4.0));
  // A box whose front face (x = 2.0) is fronto-parallel: y ∈ [−0.2, 0.4], z ∈ [−0.1, 0.25].
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(2.1, 0.1, 0.075);
  scene.add(boxObject(pose, {0.2, 0.6, 0.35}));
  SynthParams params = exactParams(640, 480);
  const Rendered r = render(scene, params, lookingAlongX());
  const Intrinsics k = params.intrinsics();
  // Camera x = −world y, camera y = −world z.
  const double u_lo = k.cx + k.fx * (-0.4) / 2.0, u_hi = k.cx + k.fx * 0.2 / 2.0;
  const double v_lo = k.cy + k.fy * (-0.25) / 2.0, v_hi = k.cy + k.fy * 0.1 / 2.0;
  int mismatches = 0, inside = 0;
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const bool in_mask = r.truth.instances.at<std::uint16_t>(v, u) == 2;
      const bool strictly_in =
          u > u_lo + 0.01 && u < u_hi - 0.01 && v > v_lo + 0.01 && v < v_hi - 0.01;
      const bool strictly_out =
          u < u_lo - 0.01 || u > u_hi + 0.01 || v < v_lo - 0.01 || v > v_hi + 0.01;
      if ((strictly_in && !in_mask) || (strictly_out && in_mask)) ++mismatches;
      inside += in_mask;
    }
  }
  EXPECT_EQ(mismatches, 0);
  const double area = (u_hi - u_lo) * (v_hi - v_lo);
  const double border = 2 * ((u_hi - u_lo) + (v_hi - v_lo));
  EXPECT_NEAR(inside, area, border);
  // Categories and parts follow the instance.
  EXPECT_EQ(cv::countNonZero(r.truth.categories == kDistractor), inside);
  EXPECT_EQ(cv::countNonZero(r.truth.parts == 2), inside);
}

TEST(SynthRender, FlatShadingWithoutNoiseGivesTheAlbedo) {
  Scene scene;
  scene.add(wallAt(2.0));
  SynthParams params = exactParams(64, 48);
  params.shading = false;
  const Rendered r = render(scene, params, lookingAlongX());
  EXPECT_EQ(r.frame.color.at<cv::Vec3b>(10, 10), cv::Vec3b(160, 180, 200));  // BGR of {200,180,160}
  EXPECT_EQ(cv::countNonZero(r.truth.categories != 0), 0);
}

TEST(SynthRender, CylinderDepthMatchesAnalyticSurface) {
  Scene scene;
  scene.add(wallAt(5.0));
  SceneObject o;
  o.category = kDistractor;
  Part p;
  p.primitive = Primitive::cylinder;
  p.size = Eigen::Vector3d(0.4, 0.4, 1.0);  // diameter 0.4, axis along world z
  o.parts.push_back(p);
  o.world_from_object.translation() = Eigen::Vector3d(2.0, 0, 0);
  scene.add(o);
  const Rendered r = render(scene, exactParams(320, 240), lookingAlongX());
  // The centre column sees the cylinder's nearest line at x = 1.8.
  // Pixel (160, 120): ray (t, −s·t, ·) with s = 0.5 / 262.5 meets (x − 2)² + y² = 0.2².
  const double s = 0.5 / 262.5, a = 1 + s * s;
  const double t = (4 - std::sqrt(16 - 4 * a * (4 - 0.04))) / (2 * a);
  EXPECT_NEAR(r.frame.depth.at<float>(120, 160), t, 1e-5);
  EXPECT_EQ(r.truth.instances.at<std::uint16_t>(120, 160), 2);
}

// Expected standard deviation of quantise(z + σ·n) for n ~ N(0, 1): the combined model.
double quantisedSigma(double z, double sigma, const SensorParams& s) {
  const double fb = s.disparity_focal * s.disparity_baseline;
  const double d = fb / z;
  double m0 = 0, m1 = 0, m2 = 0;
  for (int k = -200; k <= 200; ++k) {
    const double level_d = (std::round(d / s.disparity_step) + k) * s.disparity_step;
    if (level_d < s.disparity_step) continue;  // no such depth
    const double d_lo = level_d - s.disparity_step / 2, d_hi = level_d + s.disparity_step / 2;
    const double z_hi = fb / d_lo, z_lo = fb / d_hi;  // depths that round to this level
    const double p = 0.5 * (std::erfc((z_lo - z) / (sigma * std::sqrt(2.0))) -
                            std::erfc((z_hi - z) / (sigma * std::sqrt(2.0))));
    const double level_z = fb / level_d;
    m0 += p;
    m1 += p * level_z;
    m2 += p * level_z * level_z;
  }
  const double mean = m1 / m0;
  return std::sqrt(std::max(0.0, m2 / m0 - mean * mean));
}

TEST(SynthRender, DepthNoiseStatisticsMatchTheModel) {
  const SensorParams s;
  for (const double z : {1.0, 2.0, 3.0}) {
    const double model = s.noise_a + s.noise_b * (z - s.noise_z0) * (z - s.noise_z0);
    Scene scene;
    scene.add(wallAt(z));
    for (const bool quantised : {false, true}) {
      SynthParams params = onlyEffect(320, 240, &SensorParams::depth_noise);
      params.sensor.quantisation = quantised;
      const Rendered r = render(scene, params, lookingAlongX(), 3, 7);
      cv::Scalar mean, stddev;
      cv::meanStdDev(r.frame.depth, mean, stddev);
      const double expected = quantised ? quantisedSigma(z, model, s) : model;
      EXPECT_NEAR(stddev[0], expected, 0.2 * expected) << "z = " << z << " quantised " << quantised;
      std::printf("depth noise z=%.1f m quantised=%d: measured sigma %.5f m, model %.5f m\n", z,
                  quantised ? 1 : 0, stddev[0], expected);
      EXPECT_NEAR(mean[0], z, 0.1 * expected) << "z = " << z;
      EXPECT_EQ(cv::countNonZero(r.frame.depth), 320 * 240);
    }
  }
}

TEST(SynthRender, QuantisedDepthTakesDisparityLevels) {
  Scene scene;
  scene.add(wallAt(2.7));
  SynthParams params = onlyEffect(64, 48, &SensorParams::quantisation);
  const Rendered r = render(scene, params, lookingAlongX());
  const double fb = params.sensor.disparity_focal * params.sensor.disparity_baseline;
  const double expected = fb / (std::round(fb / 2.7 / 0.125) * 0.125);
  EXPECT_NEAR(r.frame.depth.at<float>(20, 20), expected, 1e-6);
  EXPECT_GT(std::abs(expected - 2.7), 1e-4);  // the level differs from the true depth
}

TEST(SynthRender, ShadowBandLeftOfADepthEdge) {
  Scene scene;
  scene.add(wallAt(3.0));
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(1.6, 0, 0);  // front face at x = 1.5
  scene.add(boxObject(pose, {0.2, 0.4, 0.4}));
  SynthParams params = onlyEffect(640, 480, &SensorParams::projector_shadow);
  const Rendered r = render(scene, params, lookingAlongX());
  const Intrinsics k = params.intrinsics();
  const int row = 240;
  // The box spans camera x ∈ [−0.2, 0.2] at z = 1.5: columns 249.5 .. 389.5.
  const double left_edge = k.cx - k.fx * 0.2 / 1.5;
  const double band = k.fx * 0.075 * (1 / 1.5 - 1 / 3.0);  // 13.1 px
  const int first_box = static_cast<int>(std::ceil(left_edge));
  ASSERT_EQ(r.truth.instances.at<std::uint16_t>(row, first_box), 2);
  ASSERT_EQ(r.truth.instances.at<std::uint16_t>(row, first_box - 1), 1);
  int zeros = 0;
  for (int u = first_box - 1; u >= 0 && r.frame.depth.at<float>(row, u) == 0.0f; --u) ++zeros;
  EXPECT_NEAR(zeros, band, 1.0);
  EXPECT_GT(r.frame.depth.at<float>(row, first_box), 0.0f);  // the box itself has depth
  // No band on the right side, and none on the box.
  const int last_box = static_cast<int>(std::floor(k.cx + k.fx * 0.2 / 1.5));
  for (int u = first_box; u <= last_box + 20; ++u) EXPECT_GT(r.frame.depth.at<float>(row, u), 0.0f);
  // Switched off: no missing depth at all.
  params.sensor.projector_shadow = false;
  const Rendered clean = render(scene, params, lookingAlongX());
  EXPECT_EQ(cv::countNonZero(clean.frame.depth), 640 * 480);
}

TEST(SynthRender, NoReturnsBeyondRangeOrTooClose) {
  SynthParams params = onlyEffect(80, 60, &SensorParams::range_limits);
  for (const auto& [distance, valid] : std::vector<std::pair<double, bool>>{
           {5.0, false}, {4.6, false}, {4.4, true}, {0.45, false}, {0.6, true}}) {
    Scene scene;
    scene.add(wallAt(distance));
    const Rendered r = render(scene, params, lookingAlongX());
    EXPECT_EQ(cv::countNonZero(r.frame.depth), valid ? 80 * 60 : 0) << distance;
    EXPECT_EQ(cv::countNonZero(r.truth.ideal_depth), 80 * 60);  // ground truth keeps the surface
  }
}

TEST(SynthRender, NoReturnsAtGrazingIncidence) {
  SynthParams params = onlyEffect(80, 60, &SensorParams::grazing_dropout);
  for (const auto& [yaw_deg, valid] :
       std::vector<std::pair<double, bool>>{{80.0, false}, {60.0, true}}) {
    Scene scene;
    SceneObject wall = wallAt(0.0);
    wall.world_from_object.translation() = Eigen::Vector3d(2.0, 0, 0);
    wall.world_from_object.rotate(
        Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitZ()));
    scene.add(wall);
    const Rendered r = render(scene, params, lookingAlongX());
    EXPECT_EQ(r.frame.depth.at<float>(30, 40) > 0, valid) << yaw_deg;
  }
}

TEST(SynthRender, DarkPartsLoseMostDepth) {
  SynthParams params = onlyEffect(160, 120, &SensorParams::material_dropout);
  Scene dark, light;
  dark.add(wallAt(2.0, true));
  light.add(wallAt(2.0, false));
  const int n = 160 * 120;
  const int dark_valid = cv::countNonZero(render(dark, params, lookingAlongX()).frame.depth);
  const int light_valid = cv::countNonZero(render(light, params, lookingAlongX()).frame.depth);
  EXPECT_EQ(light_valid, n);
  EXPECT_LT(dark_valid, n / 2);
  EXPECT_GT(dark_valid, 0);
}

TEST(SynthRender, ExposureAndColourNoiseChangeColours) {
  Scene scene;
  scene.add(wallAt(2.0));
  SynthParams params = onlyEffect(80, 60, &SensorParams::exposure_change);
  Renderer renderer(scene, params, 3);
  Rendered a, b;
  renderer.render(lookingAlongX(), 0, a.frame, a.truth);
  renderer.render(lookingAlongX(), 90, b.frame, b.truth);  // 3 s later
  EXPECT_GT(std::abs(cv::mean(a.frame.color)[0] - cv::mean(b.frame.color)[0]), 0.5);
  params = onlyEffect(80, 60, &SensorParams::colour_noise);
  const Rendered noisy = render(scene, params, lookingAlongX());
  cv::Scalar mean, stddev;
  cv::meanStdDev(noisy.frame.color, mean, stddev);
  EXPECT_GT(stddev[0], 1.0);
  EXPECT_LT(stddev[0], 8.0);
}

TEST(SynthRender, SameInputsSameBytesAndNoiseDependsOnSeedAndFrame) {
  const Scene scene = makeScene("office-tour", 4);
  SynthParams params;
  params.setResolution(160, 120);
  const auto poses = makeCameraPath(scene, PathKind::robot, 5, 4, params.path);
  const Rendered a = render(scene, params, poses[4], 4, 4);
  const Rendered b = render(scene, params, poses[4], 4, 4);
  EXPECT_EQ(cv::norm(a.frame.color, b.frame.color, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(a.frame.depth, b.frame.depth, cv::NORM_INF), 0);
  const Rendered c = render(scene, params, poses[4], 4, 5);
  EXPECT_GT(cv::norm(a.frame.depth, c.frame.depth, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(a.truth.instances, c.truth.instances, cv::NORM_INF), 0);  // same geometry
}

TEST(SynthRender, RendersAnyResolutionAndRejectsBadSizes) {
  const Scene scene = makeScene("cabinet-orbit", 2);
  for (const auto& [w, h] : std::vector<std::pair<int, int>>{{320, 240}, {1280, 720}, {33, 17}}) {
    SynthParams params;
    params.setResolution(w, h);
    const auto poses = makeCameraPath(scene, PathKind::orbit, 1, 2, params.path);
    const Rendered r = render(scene, params, poses[0]);
    EXPECT_EQ(r.frame.color.cols, w);
    EXPECT_EQ(r.frame.depth.rows, h);
    EXPECT_EQ(r.frame.intrinsics.width, w);
    EXPECT_GT(cv::countNonZero(r.truth.categories == kFileCabinet), 0);
  }
  SynthParams bad;
  bad.width = 0;
  EXPECT_THROW(Renderer(scene, bad, 1), Error);
}

}  // namespace
}  // namespace segcat::synth
