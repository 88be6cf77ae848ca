#include "segcat/features.hpp"

#include "segcat/core.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace segcat {

namespace json_detail {
// The macro defines inline functions; the exported ones below forward to them.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(FeatureParams, min_abs_cos)
}  // namespace json_detail

void to_json(nlohmann::json& j, const FeatureParams& p) {
  json_detail::to_json(j, p);
}
void from_json(const nlohmann::json& j, FeatureParams& p) {
  json_detail::from_json(j, p);
}

FeatureExtractor::FeatureExtractor(FeatureParams params) : params_(params) {}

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

}  // namespace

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
  ray_y_.resize(static_cast<std::size_t>(height));
  for (int u = 0; u < width; ++u) ray_x_[u] = (u - k.cx) / k.fx;
  for (int v = 0; v < height; ++v) ray_y_[v] = (v - k.cy) / k.fy;
  acc_.assign(static_cast<std::size_t>(count), Accumulator{});

  // The one pass: sums per segment. Labels come in runs along a row; each run is summed in
  // registers and added to its segment's accumulator once (3x faster than per-pixel updates).
  const auto max_label = static_cast<unsigned>(count);
  for (int v = 0; v < height; ++v) {
    const int* label_row = labels.ptr<int>(v);
    const float* depth_row = depth.ptr<float>(v);
    const std::uint8_t* color_row = color.ptr<std::uint8_t>(v);
    const double ry = ray_y_[v];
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
      int end = u + 1;
      while (end < width && label_row[end] == label) ++end;
      Accumulator& a = acc_[static_cast<std::size_t>(label - 1)];
      if (a.n == 0.0) {  // the reference point: the segment's first pixel with depth
        for (int t = u; t < end; ++t) {
          const double z = depth_row[t];
          if (z > 0.0) {
            a.ref_x = ray_x_[t] * z;
            a.ref_y = ry * z;
            a.ref_z = z;
            break;
          }
        }
      }
      const double ref_x = a.ref_x, ref_y = a.ref_y, ref_z = a.ref_z;
      double n = 0, sw = 0, sx = 0, sy = 0, sz = 0, sxx = 0, sxy = 0, sxz = 0, syy = 0, syz = 0,
             szz = 0;
      std::uint32_t sr = 0, sg = 0, sb = 0, sv = 0;
      for (int t = u; t < end; ++t) {
        const double z = depth_row[t];
        if (!(z > 0.0)) continue;  // no reading (also rejects NaN)
        const double dx = ray_x_[t] * z - ref_x;
        const double dy = ry * z - ref_y;
        const double dz = z - ref_z;
        // Each pixel weighs its surface area, ∝ z³ on a plane (see the header).
        const double w = z * z * z;
        const double wx = w * dx;
        const double wy = w * dy;
        const double wz = w * dz;
        n += 1.0;
        sw += w;
        sx += wx;
        sy += wy;
        sz += wz;
        sxx += wx * dx;
        sxy += wx * dy;
        sxz += wx * dz;
        syy += wy * dy;
        syz += wy * dz;
        szz += wz * dz;
        const std::uint8_t* bgr = color_row + 3 * t;
        sb += bgr[0];
        sg += bgr[1];
        sr += bgr[2];
        sv += std::max({bgr[0], bgr[1], bgr[2]});
      }
      a.n += n;
      a.w += sw;
      a.x += sx;
      a.y += sy;
      a.z += sz;
      a.xx += sxx;
      a.xy += sxy;
      a.xz += sxz;
      a.yy += syy;
      a.yz += syz;
      a.zz += szz;
      a.r += sr;
      a.g += sg;
      a.b += sb;
      a.v += sv;
      u = end;
    }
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
