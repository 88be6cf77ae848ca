// mOSD labelled clouds and the best-IoU metric (SPEC §8).
#include "segcat/eval_segmentation.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <unordered_map>

#ifdef SEGCAT_WITH_PCL
#include <pcl/conversions.h>
#include <pcl/point_types.h>

#include "pcl_io/pcl_io_api.hpp"
#endif

namespace segcat::eval {
namespace {

// Least-squares fit of u = f·(x/z) + c over valid points (mOSD gives XYZ, not intrinsics).
bool fitAxis(const std::vector<double>& ratio, const std::vector<double>& pixel, double& f,
             double& c) {
  const double n = static_cast<double>(ratio.size());
  if (n < 2) return false;
  double sr = 0, sp = 0, srr = 0, srp = 0;
  for (std::size_t i = 0; i < ratio.size(); ++i) {
    sr += ratio[i];
    sp += pixel[i];
    srr += ratio[i] * ratio[i];
    srp += ratio[i] * pixel[i];
  }
  const double det = n * srr - sr * sr;
  if (std::fabs(det) < 1e-12) return false;
  f = (n * srp - sr * sp) / det;
  c = (sp - f * sr) / n;
  return std::isfinite(f) && std::isfinite(c) && f > 0;
}

int objectOfLabel(std::uint32_t label) {
  if (label == 0) return 0;
  if (label <= 9) return 1;  // parts of the supporting table
  return static_cast<int>(label / 10);
}

}  // namespace

LabelledFrame loadMosdCloud(const std::string& path) {
#ifdef SEGCAT_WITH_PCL
  if (!std::filesystem::is_regular_file(path)) throw Error(path, "no such file");
  const pcl_io::Api& pcl = detail::pclIo();
  pcl::PCLPointCloud2 blob;
  int data_type = 0;
  unsigned int data_index = 0;
  std::string error;
  if (pcl.readHeader(path, blob, data_type, data_index, error) != 0) {
    throw Error(path, "not a readable PCD file");
  }
  const auto has = [&blob](const char* name) {
    return std::any_of(blob.fields.begin(), blob.fields.end(),
                       [name](const pcl::PCLPointField& f) { return f.name == name; });
  };
  if (!has("label")) throw Error(path, "PCD has no 'label' field (not a labelled mOSD cloud)");
  if (!has("rgba") && !has("rgb")) throw Error(path, "PCD has no rgb/rgba field");
  if (blob.height <= 1) throw Error(path, "PCD is unorganized (height 1); need an organized cloud");
  pcl::PointCloud<pcl::PointXYZRGBL> cloud;
  if (pcl.read(path, blob, error) != 0) throw Error(path, "cannot read PCD data");
  pcl::fromPCLPointCloud2(blob, cloud);  // what pcl::io::loadPCDFile does after reading
  const int w = static_cast<int>(cloud.width), h = static_cast<int>(cloud.height);
  if (static_cast<std::size_t>(w) * h != cloud.size()) throw Error(path, "point count != w×h");

  LabelledFrame out;
  RgbdFrame& frame = out.frame;
  frame.color.create(h, w, CV_8UC3);
  frame.depth.create(h, w, CV_32F);
  out.objects.create(h, w, CV_32S);
  std::vector<double> rx, px, ry, py;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const auto& p = cloud.at(x, y);
      frame.color.at<cv::Vec3b>(y, x) = cv::Vec3b(p.b, p.g, p.r);
      const bool valid = std::isfinite(p.z) && p.z > 0 && std::isfinite(p.x) && std::isfinite(p.y);
      frame.depth.at<float>(y, x) = valid ? p.z : 0.0f;
      out.objects.at<int>(y, x) = valid ? objectOfLabel(p.label) : 0;
      if (valid && (x + y) % 7 == 0) {
        rx.push_back(p.x / p.z);
        px.push_back(x);
        ry.push_back(p.y / p.z);
        py.push_back(y);
      }
    }
  }
  Intrinsics k = Intrinsics{}.scaled(w, h);
  double fx, cx, fy, cy;
  if (fitAxis(rx, px, fx, cx) && fitAxis(ry, py, fy, cy)) {
    k.fx = fx;
    k.cx = cx;
    k.fy = fy;
    k.cy = cy;
  }
  frame.intrinsics = k;
  frame.name = std::filesystem::path(path).stem().string();
  return out;
#else
  throw Error(path, "segcat was built without PCL (SEGCAT_WITH_PCL=OFF): cannot read PCD");
#endif
}

std::vector<LabelledFrame> loadMosdFolder(const std::string& dir, const std::string& prefix) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(dir)) throw Error(dir, "not a folder");
  std::vector<std::pair<long, std::string>> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string stem = entry.path().stem().string();
    if (entry.path().extension() != ".pcd" || stem.rfind(prefix, 0) != 0) continue;
    const std::string number = stem.substr(prefix.size());
    if (number.empty() || !std::all_of(number.begin(), number.end(), ::isdigit)) continue;
    files.emplace_back(std::stol(number), entry.path().string());
  }
  if (files.empty()) throw Error(dir, "no " + prefix + "*.pcd files");
  std::sort(files.begin(), files.end());
  std::vector<LabelledFrame> frames;
  for (const auto& [number, file] : files) frames.push_back(loadMosdCloud(file));
  return frames;
}

std::vector<ObjectScore> scoreObjects(const cv::Mat& predicted, const cv::Mat& truth,
                                      int first_object) {
  CV_Assert(predicted.type() == CV_32S && truth.type() == CV_32S &&
            predicted.size() == truth.size());
  std::unordered_map<int, int> truth_size, predicted_size;
  std::unordered_map<std::uint64_t, int> overlap;  // (object << 32 | segment) -> pixels
  for (int y = 0; y < truth.rows; ++y) {
    const int* t = truth.ptr<int>(y);
    const int* p = predicted.ptr<int>(y);
    for (int x = 0; x < truth.cols; ++x) {
      if (t[x] <= 0) continue;  // no ground truth (no depth): ignored for every method
      if (t[x] >= first_object) ++truth_size[t[x]];
      if (p[x] <= 0) continue;
      ++predicted_size[p[x]];
      if (t[x] >= first_object) {
        ++overlap[(static_cast<std::uint64_t>(t[x]) << 32) | static_cast<std::uint32_t>(p[x])];
      }
    }
  }
  // Per object: best single-segment IoU; the union of the segments at least half inside it.
  struct Sums {
    double best = 0.0;
    std::int64_t union_pixels = 0, union_inside = 0;
  };
  std::unordered_map<int, Sums> sums;
  for (const auto& [key, n] : overlap) {
    const int t = static_cast<int>(key >> 32);
    const int p = static_cast<int>(key & 0xffffffffu);
    const int segment = predicted_size[p];
    Sums& s = sums[t];
    s.best = std::max(s.best, static_cast<double>(n) / (truth_size[t] + segment - n));
    if (2 * static_cast<std::int64_t>(n) >= segment) {
      s.union_pixels += segment;
      s.union_inside += n;
    }
  }
  std::vector<ObjectScore> out;
  for (const auto& [t, n] : truth_size) {
    ObjectScore o;
    o.object = t;
    o.pixels = n;
    const auto it = sums.find(t);
    if (it != sums.end()) {
      o.best_iou = it->second.best;
      const std::int64_t inside = it->second.union_inside;
      if (inside > 0)
        o.coverage =
            static_cast<double>(inside) / static_cast<double>(n + it->second.union_pixels - inside);
    }
    out.push_back(o);
  }
  std::sort(out.begin(), out.end(),
            [](const ObjectScore& a, const ObjectScore& b) { return a.object < b.object; });
  return out;
}

void appendBestIou(const cv::Mat& predicted, const cv::Mat& truth, int first_object,
                   std::vector<double>& best_iou) {
  for (const ObjectScore& o : scoreObjects(predicted, truth, first_object))
    best_iou.push_back(o.best_iou);
}

QualityScore summarise(const std::vector<double>& best_iou) {
  QualityScore s;
  s.objects = static_cast<int>(best_iou.size());
  if (best_iou.empty()) return s;
  for (double v : best_iou) {
    s.mean_best_iou += v;
    s.share_50 += v >= 0.5 ? 1 : 0;
    s.share_80 += v >= 0.8 ? 1 : 0;
  }
  s.mean_best_iou /= s.objects;
  s.share_50 /= s.objects;
  s.share_80 /= s.objects;
  return s;
}

}  // namespace segcat::eval
