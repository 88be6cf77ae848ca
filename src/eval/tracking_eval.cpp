#include "segcat/tracking_eval.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <unordered_map>

namespace segcat {
namespace {

int maxLabel(const cv::Mat& labels) {
  double hi = 0;
  if (!labels.empty()) cv::minMaxLoc(labels, nullptr, &hi);
  return static_cast<int>(hi);
}

void requireSameLabels(const cv::Mat& a, const cv::Mat& b) {
  if (a.type() != CV_32S || b.type() != CV_32S || a.size() != b.size()) {
    throw Error("evaluation", "label images must be CV_32S of the same size");
  }
}

// Pixel counts of every (label of a, label of b) pair, dense (S_a + 1) x (S_b + 1).
struct Contingency {
  int rows = 0, cols = 0;
  std::vector<std::int64_t> counts;
  std::vector<std::int64_t> size_a, size_b;
  std::int64_t at(int a, int b) const { return counts[static_cast<std::size_t>(a) * cols + b]; }
};

Contingency contingency(const cv::Mat& a, const cv::Mat& b) {
  Contingency c;
  c.rows = maxLabel(a) + 1;
  c.cols = maxLabel(b) + 1;
  c.counts.assign(static_cast<std::size_t>(c.rows) * c.cols, 0);
  c.size_a.assign(static_cast<std::size_t>(c.rows), 0);
  c.size_b.assign(static_cast<std::size_t>(c.cols), 0);
  for (int y = 0; y < a.rows; ++y) {
    const int* pa = a.ptr<int>(y);
    const int* pb = b.ptr<int>(y);
    for (int x = 0; x < a.cols; ++x) {
      const int la = std::max(pa[x], 0), lb = std::max(pb[x], 0);
      ++c.counts[static_cast<std::size_t>(la) * c.cols + lb];
      ++c.size_a[static_cast<std::size_t>(la)];
      ++c.size_b[static_cast<std::size_t>(lb)];
    }
  }
  return c;
}

// The consistent segment of frame j paired with segment n of frame i (ties: the larger, then the
// lower label).
double jaccardOfRow(const Contingency& c, int n, const std::vector<bool>& consistent_j,
                    JaccardPairing pairing) {
  int best = 0;
  for (int m = 1; m < c.cols; ++m) {
    if (c.at(n, m) == 0) continue;
    if (static_cast<std::size_t>(m - 1) >= consistent_j.size() || !consistent_j[m - 1]) continue;
    if (best == 0) {
      best = m;
    } else if (pairing == JaccardPairing::most_overlap) {
      if (c.at(n, m) > c.at(n, best) ||
          (c.at(n, m) == c.at(n, best) && c.size_b[m] > c.size_b[best]))
        best = m;
    } else if (c.size_b[m] > c.size_b[best]) {
      best = m;
    }
  }
  if (best == 0) return 0.0;
  const double inter = static_cast<double>(c.at(n, best));
  return inter / (static_cast<double>(c.size_a[n] + c.size_b[best]) - inter);
}

}  // namespace

std::vector<double> segmentJaccard(const cv::Mat& labels_i, const cv::Mat& labels_j,
                                   const std::vector<bool>& consistent_j, int min_pixels,
                                   JaccardPairing pairing) {
  requireSameLabels(labels_i, labels_j);
  const Contingency c = contingency(labels_i, labels_j);
  std::vector<double> out;
  for (int n = 1; n < c.rows; ++n) {
    if (c.size_a[n] < std::max(min_pixels, 1)) continue;
    out.push_back(jaccardOfRow(c, n, consistent_j, pairing));
  }
  return out;
}

double segmentJaccardOf(int label_i, const cv::Mat& labels_i, const cv::Mat& labels_j,
                        const std::vector<bool>& consistent_j, JaccardPairing pairing) {
  requireSameLabels(labels_i, labels_j);
  const Contingency c = contingency(labels_i, labels_j);
  if (label_i < 1 || label_i >= c.rows || c.size_a[label_i] == 0) return 0.0;
  return jaccardOfRow(c, label_i, consistent_j, pairing);
}

ObjectSegments objectSegments(const cv::Mat& labels, const cv::Mat& objects, double min_iou) {
  cv::Mat objects32;
  objects.convertTo(objects32, CV_32S);
  requireSameLabels(labels, objects32);
  const Contingency c = contingency(objects32, labels);
  ObjectSegments out;
  out.best_label.assign(static_cast<std::size_t>(std::max(c.rows - 1, 0)), 0);
  out.iou.assign(out.best_label.size(), 0.0);
  for (int k = 1; k < c.rows; ++k) {
    if (c.size_a[k] == 0) continue;
    for (int l = 1; l < c.cols; ++l) {
      const double inter = static_cast<double>(c.at(k, l));
      if (inter == 0) continue;
      const double iou = inter / (static_cast<double>(c.size_a[k] + c.size_b[l]) - inter);
      if (iou > out.iou[k - 1]) {
        out.iou[k - 1] = iou;
        out.best_label[k - 1] = l;
      }
    }
    if (out.iou[k - 1] < min_iou) out.best_label[k - 1] = 0;
  }
  return out;
}

void forEachWarpedPixel(const TrackedView& from, const TrackedView& to, double abs_tol,
                        double rel_tol, const std::function<void(int a, int b)>& fn) {
  if (from.labels.type() != CV_32S || to.labels.type() != CV_32S ||
      from.depth.size() != from.labels.size() || to.depth.size() != to.labels.size()) {
    throw Error("evaluation", "tracked views need CV_32S labels and depth of the same size");
  }
  const Eigen::Isometry3d to_from = to.world_from_camera.inverse() * from.world_from_camera;
  const Eigen::Matrix3d rot = to_from.linear();
  const Eigen::Vector3d trans = to_from.translation();
  const Intrinsics& ka = from.intrinsics;
  const Intrinsics& kb = to.intrinsics;
  for (int v = 0; v < from.labels.rows; ++v) {
    const int* la = from.labels.ptr<int>(v);
    const float* za = from.depth.ptr<float>(v);
    for (int u = 0; u < from.labels.cols; ++u) {
      const int a = la[u];
      const double z = za[u];
      if (a <= 0 || static_cast<std::size_t>(a) > from.ids.size() || !(z > 0)) continue;
      const Eigen::Vector3d p = rot * backProject(ka, u, v, z) + trans;
      if (p.z() <= 0) continue;
      const int ub = static_cast<int>(std::lround(kb.fx * p.x() / p.z() + kb.cx));
      const int vb = static_cast<int>(std::lround(kb.fy * p.y() / p.z() + kb.cy));
      if (ub < 0 || vb < 0 || ub >= to.labels.cols || vb >= to.labels.rows) continue;
      const int b = to.labels.ptr<int>(vb)[ub];
      const double zb = to.depth.ptr<float>(vb)[ub];
      if (b <= 0 || static_cast<std::size_t>(b) > to.ids.size() || !(zb > 0)) continue;
      if (std::abs(zb - p.z()) > std::max(abs_tol, rel_tol * p.z())) continue;  // occluded
      fn(a, b);
    }
  }
}

WarpSurvival warpSurvival(const TrackedView& from, const TrackedView& to, double long_m,
                          int min_pixels, double abs_tol, double rel_tol) {
  WarpSurvival out;
  // Per segment of `from`: votes of the IDs its pixels land on.
  std::vector<std::unordered_map<std::int64_t, int>> landed(from.ids.size());
  forEachWarpedPixel(from, to, abs_tol, rel_tol, [&](int a, int b) {
    const bool same = from.ids[a - 1] == to.ids[b - 1];
    const bool consistent =
        a - 1 < static_cast<int>(from.consistent.size()) && from.consistent[a - 1];
    const bool is_long =
        a - 1 < static_cast<int>(from.length.size()) && from.length[a - 1] > long_m;
    ++out.compared;
    out.same += same;
    if (consistent) {
      ++out.compared_consistent;
      out.same_consistent += same;
    }
    if (is_long) {
      ++out.compared_long;
      out.same_long += same;
    }
    ++landed[static_cast<std::size_t>(a - 1)][to.ids[b - 1]];
  });
  for (std::size_t s = 0; s < landed.size(); ++s) {
    int total = 0, best = 0;
    std::int64_t best_id = 0;
    for (const auto& [id, n] : landed[s]) {
      total += n;
      if (n > best || (n == best && id < best_id)) {
        best = n;
        best_id = id;
      }
    }
    if (total < min_pixels) continue;
    const bool changed = best_id != from.ids[s];
    const bool is_long = s < from.length.size() && from.length[s] > long_m;
    ++out.segments;
    out.changed += changed;
    if (is_long) {
      ++out.segments_long;
      out.changed_long += changed;
    }
  }
  return out;
}

}  // namespace segcat
