#include "segcat/features.hpp"

#include "segcat/core.hpp"

#include "core/buffers.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>

namespace segcat {

namespace json_detail {
// The macro defines inline functions; the exported ones below forward to them.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(FeatureParams, min_abs_cos, world_up, floor_height)
}  // namespace json_detail

void to_json(nlohmann::json& j, const FeatureParams& p) {
  json_detail::to_json(j, p);
}
void from_json(const nlohmann::json& j, FeatureParams& p) {
  json_detail::from_json(j, p);
}

FeatureExtractor::FeatureExtractor(FeatureParams params) : params_(params) {
  const Eigen::Vector3d up(params_.world_up[0], params_.world_up[1], params_.world_up[2]);
  if (up.squaredNorm() > 0.0)
    declared_gravity_ = WorldGravity{up.normalized(), params_.floor_height};
}

namespace {

std::string frameName(const RgbdFrame& frame) {
  return frame.name.empty() ? "frame " + std::to_string(frame.index) : frame.name;
}

// Hue of an RGB colour in degrees [0, 360), the hexagonal hue of OpenCV's RGB->HSV.
double hexHueDegrees(double r, double g, double b, double max, double chroma) {
  if (chroma <= 0) return 0.0;
  double h;
  if (max == r) {
    h = 60.0 * (g - b) / chroma;
  } else if (max == g) {
    h = 120.0 + 60.0 * (b - r) / chroma;
  } else {
    h = 240.0 + 60.0 * (r - g) / chroma;
  }
  return h < 0 ? h + 360.0 : h;
}

std::uint8_t roundToByte(double value) {
  return static_cast<std::uint8_t>(std::clamp(std::lround(value), 0L, 255L));
}

// Four floats or int32 in one SIMD register (GCC/Clang vector extensions: SSE on x86-64, NEON on
// ARM); arithmetic is lane-wise, comparisons give -1 (all bits) or 0 per lane.
using Float4 = float __attribute__((vector_size(16)));
using Int4 = std::int32_t __attribute__((vector_size(16)));

// Sum of the lanes (the float rounding is that of one more addition in the run's float sums).
double sum4(Float4 x) {
  return static_cast<double>((x[0] + x[1]) + (x[2] + x[3]));
}

}  // namespace

// Adds the pixels begin..end-1 of one row (all of segment `a`) to its accumulator. Per pixel only
// the x and z offsets are summed: on a row y = ry·z, so y's moments follow from z's (dy = ry·dz + k
// with k = ry·ref_z − ref_y, the row's height above the reference at its depth, bounded by the
// segment's extent like the offsets themselves). Float sums over at most one row are exact to
// ~1e-7 relative; they are added to the segment's double sums.
void FeatureExtractor::addRun(Accumulator& a, float ry, const float* depth_row,
                              const std::uint8_t* color_row, int begin, int end) const {
  const auto ref_x = static_cast<float>(a.ref_x);
  const auto ref_z = static_cast<float>(a.ref_z);
  const Float4 zero{};
  Float4 sw{}, sx{}, sz{}, sxx{}, sxz{}, szz{};
  Int4 sn{};
  const auto block = [&](Float4 raw, Float4 ray) {
    const Int4 valid = raw > zero;  // no reading: 0 (also NaN)
    const Float4 z = reinterpret_cast<Float4>(reinterpret_cast<Int4>(raw) & valid);
    // Each pixel weighs its surface area, ∝ z³ on a plane (see the header); w = 0 without depth.
    const Float4 w = z * z * z;
    const Float4 dx = ray * z - ref_x;
    const Float4 dz = z - ref_z;
    const Float4 wx = w * dx;
    const Float4 wz = w * dz;
    sw += w;
    sx += wx;
    sz += wz;
    sxx += wx * dx;
    sxz += wx * dz;
    szz += wz * dz;
    sn -= valid;
  };
  int t = begin;
  for (; t + 4 <= end; t += 4) {
    Float4 raw, ray;
    std::memcpy(&raw, depth_row + t, sizeof raw);
    std::memcpy(&ray, ray_x_.data() + t, sizeof ray);
    block(raw, ray);
  }
  if (t < end) {  // the last 1..3 pixels; the empty lanes have no depth
    Float4 raw = zero, ray = zero;
    raw[0] = depth_row[t];
    ray[0] = ray_x_[static_cast<std::size_t>(t)];
    if (t + 1 < end) {
      raw[1] = depth_row[t + 1];
      ray[1] = ray_x_[static_cast<std::size_t>(t) + 1];
    }
    if (t + 2 < end) {
      raw[2] = depth_row[t + 2];
      ray[2] = ray_x_[static_cast<std::size_t>(t) + 2];
    }
    block(raw, ray);
  }
  // Colour of every pixel of the run, then, in the rare runs with pixels without depth (the
  // segmenter labels only pixels with depth), those taken out again.
  std::uint32_t sr = 0, sg = 0, sb = 0, sv = 0;
  for (const std::uint8_t *bgr = color_row + 3 * begin, *stop = color_row + 3 * end; bgr < stop;
       bgr += 3) {
    sb += bgr[0];
    sg += bgr[1];
    sr += bgr[2];
    sv += std::max(std::max(bgr[0], bgr[1]), bgr[2]);
  }
  const std::int32_t valid_count = sn[0] + sn[1] + sn[2] + sn[3];
  if (valid_count != end - begin) {
    for (int p = begin; p < end; ++p) {
      if (depth_row[p] > 0.0f) continue;
      const std::uint8_t* bgr = color_row + 3 * p;
      sb -= bgr[0];
      sg -= bgr[1];
      sr -= bgr[2];
      sv -= std::max(std::max(bgr[0], bgr[1]), bgr[2]);
    }
  }
  const double w = sum4(sw), x = sum4(sx), z = sum4(sz);
  const double xz = sum4(sxz), zz = sum4(szz);
  const double k = static_cast<double>(ry) * a.ref_z - a.ref_y;
  a.n += valid_count;
  a.w += w;
  a.x += x;
  a.y += ry * z + k * w;
  a.z += z;
  a.xx += sum4(sxx);
  a.xy += ry * xz + k * x;
  a.xz += xz;
  a.yy += ry * (ry * zz + 2.0 * k * z) + k * k * w;
  a.yz += ry * zz + k * z;
  a.zz += zz;
  a.r += sr;
  a.g += sg;
  a.b += sb;
  a.v += sv;
}

void FeatureExtractor::extract(const RgbdFrame& frame, const Segmentation& segmentation,
                               std::vector<SegmentFeatureVector>& out) {
  const cv::Mat& labels = segmentation.labels;
  const cv::Mat& depth = frame.depth;
  const cv::Mat& color = frame.color;
  const int count = segmentation.count();
  out.assign(static_cast<std::size_t>(count), SegmentFeatureVector{});
  if (labels.empty() && count == 0) return;
  if (labels.type() != CV_32S) {
    throw Error(frameName(frame), "segment labels must be CV_32S");
  }
  if (depth.type() != CV_32F || depth.size() != labels.size()) {
    throw Error(frameName(frame), "depth must be CV_32F of the label image's size " +
                                      std::to_string(labels.cols) + "x" +
                                      std::to_string(labels.rows));
  }
  if (color.type() != CV_8UC3 || color.size() != labels.size()) {
    throw Error(frameName(frame), "colour must be CV_8UC3 of the label image's size " +
                                      std::to_string(labels.cols) + "x" +
                                      std::to_string(labels.rows));
  }
  const Intrinsics& k = frame.intrinsics;
  const int width = labels.cols;
  const int height = labels.rows;
  ray_x_.resize(static_cast<std::size_t>(width));
  for (int u = 0; u < width; ++u) ray_x_[u] = static_cast<float>((u - k.cx) / k.fx);
  detail::assignGrowing(acc_, static_cast<std::size_t>(count), Accumulator{});

  // The one pass: sums per segment. Labels come in runs along a row; each run is summed in float
  // registers, four pixels at a time, and added to its segment's double accumulator once.
  const auto max_label = static_cast<unsigned>(count);
  for (int v = 0; v < height; ++v) {
    const int* label_row = labels.ptr<int>(v);
    const float* depth_row = depth.ptr<float>(v);
    const std::uint8_t* color_row = color.ptr<std::uint8_t>(v);
    const auto ry = static_cast<float>((v - k.cy) / k.fy);
    int u = 0;
    while (u < width) {
      const int label = label_row[u];
      if (label == 0) {
        ++u;
        continue;
      }
      if (static_cast<unsigned>(label) > max_label) {
        throw Error(frameName(frame), "label " + std::to_string(label) + " at (" +
                                          std::to_string(u) + "," + std::to_string(v) +
                                          ") is outside 1.." + std::to_string(count));
      }
      // The run's end, four labels at a time (a 16-byte compare).
      const int same[4] = {label, label, label, label};
      int end = u + 1;
      while (end + 4 <= width && std::memcmp(label_row + end, same, sizeof same) == 0) end += 4;
      while (end < width && label_row[end] == label) ++end;
      Accumulator& a = acc_[static_cast<std::size_t>(label - 1)];
      if (!a.has_ref) {  // the reference point: the segment's first pixel with depth
        for (int t = u; t < end; ++t) {
          const float z = depth_row[t];
          if (z > 0.0f) {
            a.ref_x = ray_x_[t] * z;
            a.ref_y = ry * z;
            a.ref_z = z;
            a.has_ref = true;
            break;
          }
        }
        if (!a.has_ref) {
          u = end;
          continue;
        }
      }
      addRun(a, ry, depth_row, color_row, u, end);
      u = end;
    }
  }

  // Height above the floor: up · (R c + t) − floor = (Rᵀ up) · c + (up · t − floor).
  const std::optional<WorldGravity>& gravity =
      declared_gravity_ ? declared_gravity_ : frame.gravity;
  const bool has_height = gravity.has_value() && frame.world_from_camera.has_value();
  Eigen::Vector3d up_in_camera = Eigen::Vector3d::Zero();
  double height_offset = 0.0;
  if (has_height) {
    up_in_camera = frame.world_from_camera->linear().transpose() * gravity->up;
    height_offset = gravity->up.dot(frame.world_from_camera->translation()) - gravity->floor_height;
  }

  const double pixel_area = 1.0 / (k.fx * k.fy);
  for (int s = 0; s < count; ++s) {
    const Accumulator& a = acc_[static_cast<std::size_t>(s)];
    SegmentFeatureVector& f = out[static_cast<std::size_t>(s)];
    if (a.n == 0.0) continue;
    const double inv_n = 1.0 / a.n;
    const double inv_w = 1.0 / a.w;
    const double mx = a.x * inv_w;
    const double my = a.y * inv_w;
    const double mz = a.z * inv_w;
    const Eigen::Vector3d centroid(a.ref_x + mx, a.ref_y + my, a.ref_z + mz);
    f.centroid = centroid.cast<float>();
    if (has_height) f.height = static_cast<float>(up_in_camera.dot(centroid) + height_offset);

    // Colour: mean in the hexcone (see the header).
    const double r = static_cast<double>(a.r) * inv_n;
    const double g = static_cast<double>(a.g) * inv_n;
    const double b = static_cast<double>(a.b) * inv_n;
    const double mean_v = static_cast<double>(a.v) * inv_n;
    const double max_rgb = std::max({r, g, b});
    const double chroma = max_rgb - std::min({r, g, b});
    const double hue = hexHueDegrees(r, g, b, max_rgb, chroma);
    f.hue = static_cast<std::uint8_t>(std::lround(hue * 256.0 / 360.0) & 0xff);
    f.sat = mean_v > 0 ? roundToByte(255.0 * chroma / mean_v) : 0;
    f.val = roundToByte(mean_v);

    if (a.n < 3.0) continue;
    Eigen::Matrix3d cov;
    cov(0, 0) = a.xx * inv_w - mx * mx;
    cov(1, 1) = a.yy * inv_w - my * my;
    cov(2, 2) = a.zz * inv_w - mz * mz;
    cov(0, 1) = cov(1, 0) = a.xy * inv_w - mx * my;
    cov(0, 2) = cov(2, 0) = a.xz * inv_w - mx * mz;
    cov(1, 2) = cov(2, 1) = a.yz * inv_w - my * mz;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
    solver.computeDirect(cov);
    // Ascending eigenvalues; rounding can make a zero one slightly negative.
    const double l3 = std::max(solver.eigenvalues()(0), 0.0);
    const double l2 = std::max(solver.eigenvalues()(1), 0.0);
    const double l1 = std::max(solver.eigenvalues()(2), 0.0);
    Eigen::Vector3d normal = solver.eigenvectors().col(0);
    if (normal.dot(centroid) > 0) normal = -normal;  // towards the camera at the origin
    f.normal = normal.cast<float>();
    if (has_height) {
      f.tilt = static_cast<float>(std::acos(std::min(1.0, std::abs(up_in_camera.dot(normal)))) *
                                  (180.0 / std::numbers::pi));
    }
    f.length = static_cast<float>(std::sqrt(12.0 * l1));
    f.width = static_cast<float>(std::sqrt(12.0 * l2));
    const double sum = l1 + l2 + l3;
    f.flatness = sum > 0 ? static_cast<float>(l3 / sum) : 0.0f;
    f.elongation = l1 > 0 ? static_cast<float>(l2 / l1) : 0.0f;
    const double rho =
        std::max(std::abs(normal.dot(centroid)), params_.min_abs_cos * centroid.norm());
    f.area = rho > 0 ? static_cast<float>(a.w * pixel_area / rho) : 0.0f;
  }
}

}  // namespace segcat
