// Running statistics and the segment / edge / object templates (thesis 5.3).
#include "segcat/objects.hpp"

#include "segcat/core.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace segcat {
namespace {

constexpr double kHueSteps = 256.0;
constexpr double kRadPerHue = 2.0 * std::numbers::pi / kHueSteps;

}  // namespace

// --- RunningStats ------------------------------------------------------------------------------

void RunningStats::add(double x) {
  ++count_;
  const double delta = x - mean_;
  mean_ += delta / static_cast<double>(count_);
  m2_ += delta * (x - mean_);
}

void RunningStats::merge(const RunningStats& other) {
  if (other.count_ == 0) return;
  if (count_ == 0) {
    *this = other;
    return;
  }
  const double n_a = static_cast<double>(count_);
  const double n_b = static_cast<double>(other.count_);
  const double n = n_a + n_b;
  const double delta = other.mean_ - mean_;
  mean_ += delta * n_b / n;
  m2_ += other.m2_ + delta * delta * n_a * n_b / n;
  count_ += other.count_;
}

RunningStats RunningStats::fromSummary(std::int64_t count, double mean, double stddev) {
  RunningStats s;
  if (count <= 0) return s;
  s.count_ = count;
  s.mean_ = mean;
  s.m2_ = stddev * stddev * static_cast<double>(count);
  return s;
}

double RunningStats::stddev() const {
  return std::sqrt(std::max(0.0, variance()));
}

// --- CircularStats -----------------------------------------------------------------------------

void CircularStats::add(double hue) {
  ++count_;
  const double angle = hue * kRadPerHue;
  const double n = static_cast<double>(count_);
  mean_cos_ += (std::cos(angle) - mean_cos_) / n;
  mean_sin_ += (std::sin(angle) - mean_sin_) / n;
}

void CircularStats::merge(const CircularStats& other) {
  if (other.count_ == 0) return;
  const double n_a = static_cast<double>(count_);
  const double n_b = static_cast<double>(other.count_);
  mean_cos_ = (mean_cos_ * n_a + other.mean_cos_ * n_b) / (n_a + n_b);
  mean_sin_ = (mean_sin_ * n_a + other.mean_sin_ * n_b) / (n_a + n_b);
  count_ += other.count_;
}

CircularStats CircularStats::fromSummary(std::int64_t count, double mean, double stddev) {
  CircularStats s;
  if (count <= 0) return s;
  s.count_ = count;
  const double sigma = stddev * kRadPerHue;
  const double r = std::exp(-0.5 * sigma * sigma);
  s.mean_cos_ = r * std::cos(mean * kRadPerHue);
  s.mean_sin_ = r * std::sin(mean * kRadPerHue);
  return s;
}

double CircularStats::mean() const {
  if (count_ == 0) return 0.0;
  double h = std::atan2(mean_sin_, mean_cos_) / kRadPerHue;
  if (h < 0) h += kHueSteps;
  if (h >= kHueSteps) h -= kHueSteps;
  return h;
}

double CircularStats::stddev() const {
  if (count_ == 0) return 0.0;
  const double r = std::hypot(mean_cos_, mean_sin_);
  // Identical samples give r = 1 up to rounding; a uniform spread r → 0 (std → ∞, clamped).
  const double clamped = std::clamp(r, 1e-12, 1.0);
  // max: r = 1 gives −2·log(1) = −0, whose root −0 would print as "-0.000".
  return std::sqrt(std::max(0.0, -2.0 * std::log(clamped))) / kRadPerHue;
}

double hueDistance(double a, double b) {
  double d = std::fmod(std::abs(a - b), kHueSteps);
  return d > kHueSteps / 2 ? kHueSteps - d : d;
}

// --- features ----------------------------------------------------------------------------------

const char* segmentFeatureName(int feature) {
  static constexpr const char* kNames[kSegmentFeatureCount] = {
      "length", "width", "area", "flatness", "elongation", "hue", "sat", "val", "height", "tilt"};
  return kNames[feature];
}

double segmentFeature(const SegmentFeatureVector& sfv, int feature) {
  switch (feature) {
    case kLength:
      return sfv.length;
    case kWidth:
      return sfv.width;
    case kArea:
      return sfv.area;
    case kFlatness:
      return sfv.flatness;
    case kElongation:
      return sfv.elongation;
    case kHue:
      return sfv.hue;
    case kSat:
      return sfv.sat;
    case kVal:
      return sfv.val;
    case kHeight:
      return sfv.height;
    case kTilt:
      return sfv.tilt;
    default:
      return 0.0;
  }
}

const char* edgeFeatureName(int feature) {
  return feature == kDistance ? "distance" : "normal_dot";
}

std::array<double, kEdgeFeatureCount> edgeFeatures(const SegmentFeatureVector& a,
                                                   const SegmentFeatureVector& b) {
  return {static_cast<double>((a.centroid - b.centroid).norm()),
          static_cast<double>(std::abs(a.normal.dot(b.normal)))};
}

// --- SegmentTemplate ---------------------------------------------------------------------------

void SegmentTemplate::add(const SegmentFeatureVector& sfv) {
  for (int f = 0; f < kSegmentFeatureCount; ++f) {
    if (f == kHue) {
      hue_.add(sfv.hue);
    } else if (const double x = segmentFeature(sfv, f); std::isfinite(x) || !gravityFeature(f)) {
      linear_[f].add(x);
    }
  }
}

void SegmentTemplate::merge(const SegmentTemplate& other) {
  for (int f = 0; f < kSegmentFeatureCount; ++f) linear_[f].merge(other.linear_[f]);
  hue_.merge(other.hue_);
}

SegmentTemplate SegmentTemplate::fromSummary(
    std::int64_t samples, const std::array<FeatureSummary, kSegmentFeatureCount>& f) {
  SegmentTemplate st;
  for (int i = 0; i < kSegmentFeatureCount; ++i) {
    if (i == kHue) {
      st.hue_ = CircularStats::fromSummary(samples, f[i].mean, f[i].std);
    } else if (gravityFeature(i) && !std::isfinite(f[i].mean)) {
      st.linear_[i] = {};  // not measured
    } else {
      st.linear_[i] = RunningStats::fromSummary(samples, f[i].mean, f[i].std);
    }
  }
  return st;
}

bool SegmentTemplate::has(int feature) const {
  return feature == kHue ? hue_.count() > 0 : linear_[feature].count() > 0;
}

double SegmentTemplate::mean(int feature) const {
  if (gravityFeature(feature) && !has(feature)) return std::numeric_limits<double>::quiet_NaN();
  return feature == kHue ? hue_.mean() : linear_[feature].mean();
}

double SegmentTemplate::stddev(int feature) const {
  if (gravityFeature(feature) && !has(feature)) return std::numeric_limits<double>::quiet_NaN();
  return feature == kHue ? hue_.stddev() : linear_[feature].stddev();
}

// --- EdgeTemplate ------------------------------------------------------------------------------

void EdgeTemplate::add(const SegmentFeatureVector& a, const SegmentFeatureVector& b) {
  const auto e = edgeFeatures(a, b);
  for (int f = 0; f < kEdgeFeatureCount; ++f) stats_[f].add(e[f]);
}

void EdgeTemplate::merge(const EdgeTemplate& other) {
  for (int f = 0; f < kEdgeFeatureCount; ++f) stats_[f].merge(other.stats_[f]);
}

EdgeTemplate EdgeTemplate::fromSummary(std::int64_t samples,
                                       const std::array<FeatureSummary, kEdgeFeatureCount>& f) {
  EdgeTemplate et;
  for (int i = 0; i < kEdgeFeatureCount; ++i) {
    et.stats_[i] = RunningStats::fromSummary(samples, f[i].mean, f[i].std);
  }
  return et;
}

// --- ObjectTemplate ----------------------------------------------------------------------------

ObjectTemplate::ObjectTemplate(int segment_count)
    : segments(static_cast<std::size_t>(segment_count)),
      edges(static_cast<std::size_t>(segment_count * (segment_count - 1) / 2)) {
  if (segment_count < 1) throw Error("", "an object template needs at least one segment");
}

int ObjectTemplate::edgeIndex(int a, int b, int segment_count) {
  if (a > b) std::swap(a, b);
  // Rows 0..a−1 hold (n−1) + (n−2) + ... entries; then the offset within row a.
  return a * (2 * segment_count - a - 1) / 2 + (b - a - 1);
}

void ObjectTemplate::addSample(std::span<const SegmentFeatureVector> sfvs) {
  const int n = segmentCount();
  if (static_cast<int>(sfvs.size()) != n) {
    throw Error("", "a template sample needs one SFV per segment template (" + std::to_string(n) +
                        "), got " + std::to_string(sfvs.size()));
  }
  for (int i = 0; i < n; ++i) segments[i].add(sfvs[i]);
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) edges[edgeIndex(a, b, n)].add(sfvs[a], sfvs[b]);
  }
}

void ObjectTemplate::merge(const ObjectTemplate& other) {
  if (other.segmentCount() != segmentCount()) {
    throw Error("", "cannot add samples of a " + std::to_string(other.segmentCount()) +
                        "-segment template to a " + std::to_string(segmentCount()) +
                        "-segment one");
  }
  for (std::size_t i = 0; i < segments.size(); ++i) segments[i].merge(other.segments[i]);
  for (std::size_t i = 0; i < edges.size(); ++i) edges[i].merge(other.edges[i]);
}

// --- TemplateStore -----------------------------------------------------------------------------

const Category* TemplateStore::find(std::string_view name) const {
  for (const auto& c : categories) {
    if (c.name == name) return &c;
  }
  return nullptr;
}

Category* TemplateStore::find(std::string_view name) {
  for (auto& c : categories) {
    if (c.name == name) return &c;
  }
  return nullptr;
}

Category& TemplateStore::category(const std::string& name) {
  if (Category* c = find(name)) return *c;
  categories.push_back(Category{name, {}});
  return categories.back();
}

bool TemplateStore::removeCategory(std::string_view name) {
  const auto it = std::find_if(categories.begin(), categories.end(),
                               [&](const Category& c) { return c.name == name; });
  if (it == categories.end()) return false;
  categories.erase(it);
  return true;
}

std::size_t TemplateStore::templateCount() const {
  std::size_t n = 0;
  for (const auto& c : categories) n += c.templates.size();
  return n;
}

}  // namespace segcat
