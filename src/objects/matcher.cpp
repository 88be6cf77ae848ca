// Algorithm 2 of the thesis (5.4): SegmentMatch, EdgeMatch, instances, conflicts.
#include "segcat/core.hpp"
#include "segcat/objects.hpp"

#include "core/buffers.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

namespace segcat {

// The macro defines inline functions, which would not be emitted for other translation units:
// define them in a nested namespace and forward the header's declarations to them.
namespace json_detail {
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(TemplateParams, sigma_scale, length_floor,
                                                width_floor, area_floor, size_relative_floor,
                                                flatness_floor, elongation_floor, hue_floor,
                                                sat_floor, val_floor, distance_floor,
                                                distance_relative_floor, normal_dot_floor, use_hue,
                                                use_sat, use_val, height_floor, height_length_share,
                                                use_height, tilt_floor, use_tilt)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(
    MatcherParams, segment_match_threshold, edge_match_threshold, same_object_fraction,
    join_convex_faces, crease_max_normal_dot, crease_tolerance, face_max_length_ratio,
    face_max_flatness, join_coplanar_rims, rim_min_normal_dot, rim_max_pixel_ratio, rim_box_slack,
    part_max_steps, part_reach_fraction, part_max_pixel_ratio, fill_enclosed, match_border_segments,
    border_memory_frames, border_min_sightings, border_min_area_fraction, occluded_min_share, sigma,
    category_sigma)
}  // namespace json_detail

void to_json(nlohmann::json& j, const TemplateParams& p) {
  json_detail::to_json(j, p);
}
void from_json(const nlohmann::json& j, TemplateParams& p) {
  json_detail::from_json(j, p);
}
TemplateParams scaledFloors(const TemplateParams& base, double factor) {
  TemplateParams p = base;
  for (double* floor :
       {&p.length_floor, &p.width_floor, &p.area_floor, &p.size_relative_floor, &p.flatness_floor,
        &p.elongation_floor, &p.hue_floor, &p.sat_floor, &p.val_floor, &p.distance_floor,
        &p.distance_relative_floor, &p.normal_dot_floor}) {
    // 12 significant digits: the product's last-bit noise (0.2 · 3 = 0.6000000000000001) would
    // otherwise show in `segcat config` and config files.
    char text[32];
    std::snprintf(text, sizeof text, "%.12g", *floor * factor);
    *floor = std::strtod(text, nullptr);
  }
  return p;
}

std::map<std::string, TemplateParams, std::less<>> defaultCategorySigma() {
  const TemplateParams defaults;
  auto chosen = [&](double floors, double scale, bool use_colour) {
    TemplateParams p = scaledFloors(defaults, floors);
    p.sigma_scale = scale;
    p.use_hue = p.use_val = use_colour;
    return p;
  };
  TemplateParams chair = chosen(3.0, 1.0, false);
  chair.use_val = true;  // hue off (chairs come in many colours), brightness on
  return {{"door", chosen(2.0, 1.0, false)},
          {"file_cabinet", chosen(2.0, 1.0, true)},
          {"chair", chair},
          {"refrigerator", chosen(1.0, 5.0, false)}};
}

const TemplateParams& MatcherParams::sigmaFor(std::string_view category) const {
  const auto it = category_sigma.find(category);  // transparent: no string built
  return it == category_sigma.end() ? sigma : it->second;
}

void to_json(nlohmann::json& j, const MatcherParams& p) {
  json_detail::to_json(j, p);
}
void from_json(const nlohmann::json& j, MatcherParams& p) {
  json_detail::from_json(j, p);
}

namespace {

constexpr double kSqrt2 = 1.4142135623730951;

// Adds a part of `pixels` pixels centred at `part` to a detection: its centroid becomes the
// pixel-weighted mean of both (unchanged while neither has pixels).
void addPixelWeighted(Eigen::Vector3d& centroid, double& total_pixels, const Eigen::Vector3d& part,
                      double pixels) {
  const double total = total_pixels + pixels;
  if (total > 0) centroid = (total_pixels * centroid + pixels * part) / total;
  total_pixels = total;
}

// Half the diagonal √(l² + w²) of a segment's extents, m: how far it reaches from its centroid.
float halfDiagonal(const SegmentFeatureVector& s) {
  return 0.5f * std::hypot(s.length, s.width);
}

// Effective σ of ST feature f (see TemplateParams); 0 when the feature does not take part.
double segmentSigma(const SegmentTemplate& st, int f, const TemplateParams& p) {
  const double learned = p.sigma_scale * st.stddev(f);
  const double mean = std::abs(st.mean(f));
  switch (f) {
    case kLength:
      return std::max({learned, p.length_floor, p.size_relative_floor * mean});
    case kWidth:
      return std::max({learned, p.width_floor, p.size_relative_floor * mean});
    case kArea:
      return std::max({learned, p.area_floor, p.size_relative_floor * mean});
    case kFlatness:
      return std::max(learned, p.flatness_floor);
    case kElongation:
      return std::max(learned, p.elongation_floor);
    case kHue:
      return p.use_hue ? std::max(learned, p.hue_floor) : 0.0;
    case kSat:
      return p.use_sat ? std::max(learned, p.sat_floor) : 0.0;
    case kVal:
      return p.use_val ? std::max(learned, p.val_floor) : 0.0;
    case kHeight:
      return p.use_height && st.has(kHeight)
                 ? std::max({learned, p.height_floor, p.height_length_share * st.mean(kLength)})
                 : 0.0;
    case kTilt:
      return p.use_tilt && st.has(kTilt) ? std::max(learned, p.tilt_floor) : 0.0;
    default:
      return 0.0;
  }
}

double edgeSigma(const EdgeTemplate& et, int f, const TemplateParams& p) {
  const double learned = p.sigma_scale * et.stddev(f);
  if (f == kDistance) {
    return std::max({learned, p.distance_floor, p.distance_relative_floor * et.mean(f)});
  }
  return std::max(learned, p.normal_dot_floor);
}

double featureDelta(int f, double mean, double value) {
  return f == kHue ? hueDistance(mean, value) : std::abs(mean - value);
}

// x with erfc(x) = y for y in (0, 1], by bisection (erfc is decreasing; only at construction).
double erfcInverse(double y) {
  if (y >= 1.0) return 0.0;
  if (y <= 0.0) return std::numeric_limits<double>::infinity();
  double lo = 0.0, hi = 30.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (std::erfc(mid) > y ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

std::array<double, kSegmentFeatureCount> segmentMatchFactors(const SegmentTemplate& st,
                                                             const SegmentFeatureVector& sfv,
                                                             const TemplateParams& params) {
  std::array<double, kSegmentFeatureCount> factors;
  for (int f = 0; f < kSegmentFeatureCount; ++f) {
    const double sigma = segmentSigma(st, f, params);
    const double value = segmentFeature(sfv, f);
    const double delta = featureDelta(f, st.mean(f), value);
    factors[f] = sigma > 0.0 && std::isfinite(value) ? std::erfc(delta / (sigma * kSqrt2)) : 1.0;
  }
  return factors;
}

double segmentMatchScore(const SegmentTemplate& st, const SegmentFeatureVector& sfv,
                         const TemplateParams& params) {
  double score = 1.0;
  for (double factor : segmentMatchFactors(st, sfv, params)) score *= factor;
  return score;
}

double edgeMatchScore(const EdgeTemplate& et, const SegmentFeatureVector& a,
                      const SegmentFeatureVector& b, const TemplateParams& params) {
  const auto e = edgeFeatures(a, b);
  double score = 1.0;
  for (int f = 0; f < kEdgeFeatureCount; ++f) {
    const double sigma = edgeSigma(et, f, params);
    score *= std::erfc(std::abs(et.mean(f) - e[f]) / (sigma * kSqrt2));
  }
  return score;
}

Matcher::Matcher(const TemplateStore& store, MatcherParams params) : params_(params) {
  const double seg_cut = erfcInverse(params_.segment_match_threshold);
  const double edge_cut = erfcInverse(params_.edge_match_threshold);
  const auto infinity = std::numeric_limits<float>::infinity();
  int max_segments = 0;
  category_extent_.assign(store.categories.size(), 0.0f);
  for (std::size_t c = 0; c < store.categories.size(); ++c) {
    const Category& category = store.categories[c];
    category_names_.push_back(category.name);
    const TemplateParams& sigma_params = params_.sigmaFor(category.name);
    for (std::size_t k = 0; k < category.templates.size(); ++k) {
      const ObjectTemplate& t = category.templates[k];
      CompiledTemplate ct;
      ct.category = static_cast<int>(c);
      ct.template_index = static_cast<int>(k);
      ct.first_segment = static_cast<int>(segments_.size());
      ct.segment_count = t.segmentCount();
      ct.first_edge = static_cast<int>(edges_.size());
      // The object's size: its STs' mean lengths, and for each pair of STs the distance of
      // their centroids plus half of each length (a chair's seat and back).
      float extent = 0.0f;
      for (const SegmentTemplate& st : t.segments) {
        extent = std::max(extent, static_cast<float>(st.mean(kLength)));
        CompiledSegment cs;
        for (int f = 0; f < kSegmentFeatureCount; ++f) {
          const double sigma = segmentSigma(st, f, sigma_params);
          cs.mean[f] = static_cast<float>(st.mean(f));
          cs.inv_sigma_sqrt2[f] = sigma > 0 ? static_cast<float>(1.0 / (sigma * kSqrt2)) : 0.0f;
          cs.max_delta[f] = sigma > 0 ? static_cast<float>(seg_cut * sigma * kSqrt2) : infinity;
        }
        segments_.push_back(cs);
      }
      for (const EdgeTemplate& et : t.edges) {
        CompiledEdge ce;
        for (int f = 0; f < kEdgeFeatureCount; ++f) {
          const double sigma = edgeSigma(et, f, sigma_params);
          ce.mean[f] = static_cast<float>(et.mean(f));
          ce.inv_sigma_sqrt2[f] = static_cast<float>(1.0 / (sigma * kSqrt2));
          ce.max_delta[f] = static_cast<float>(edge_cut * sigma * kSqrt2);
        }
        edges_.push_back(ce);
      }
      for (int a = 0; a < ct.segment_count; ++a) {
        for (int b = a + 1; b < ct.segment_count; ++b) {
          const double reach = t.edge(a, b).mean(kDistance) +
                               0.5 * (t.segments[a].mean(kLength) + t.segments[b].mean(kLength));
          extent = std::max(extent, static_cast<float>(reach));
        }
      }
      category_extent_[c] = std::max(category_extent_[c], extent);
      templates_.push_back(ct);
      max_segments = std::max(max_segments, ct.segment_count);
    }
  }
  sets_.resize(static_cast<std::size_t>(max_segments));
}

float Matcher::scoreSegment(const CompiledSegment& st, const SegmentFeatureVector& sfv,
                            bool at_border) const {
  const float threshold = static_cast<float>(params_.segment_match_threshold);
  const float values[kSegmentFeatureCount] = {sfv.length,
                                              sfv.width,
                                              sfv.area,
                                              sfv.flatness,
                                              sfv.elongation,
                                              static_cast<float>(sfv.hue),
                                              static_cast<float>(sfv.sat),
                                              static_cast<float>(sfv.val),
                                              sfv.height,
                                              sfv.tilt};
  float score = 1.0f;
  int first = 0;
  if (at_border) {
    score = borderSizeScore(st, sfv);
    if (score <= threshold) return 0.0f;
    first = kFlatness;  // elongation is skipped below: the cut changes it
  }
  for (int f = first; f < kSegmentFeatureCount; ++f) {
    if (st.inv_sigma_sqrt2[f] == 0.0f || (at_border && f == kElongation)) continue;
    if (gravityFeature(f) && std::isnan(values[f])) continue;  // the frame's gravity is unknown
    float delta = std::abs(st.mean[f] - values[f]);
    if (f == kHue && delta > 128.0f) delta = 256.0f - delta;
    if (f == kHeight) delta = std::max(0.0f, delta - centroidSlack(st, sfv, at_border));
    // Each factor is ≤ 1, so one factor at or below the threshold decides (no erfc needed).
    if (delta >= st.max_delta[f]) return 0.0f;
    score *= std::erfc(delta * st.inv_sigma_sqrt2[f]);
    if (score <= threshold) return 0.0f;
  }
  return score;
}

float Matcher::borderSizeScore(const CompiledSegment& st, const SegmentFeatureVector& sfv) const {
  if (sfv.area < static_cast<float>(params_.border_min_area_fraction) * st.mean[kArea]) return 0.0f;
  // erfc of a two-sided (exact) or one-sided (at most) comparison of feature f's σ.
  auto factor = [&](int f, float mean, float value, bool at_most) {
    if (st.inv_sigma_sqrt2[f] == 0.0f) return 1.0f;
    const float delta = at_most ? std::max(0.0f, value - mean) : std::abs(value - mean);
    return delta >= st.max_delta[f] ? 0.0f : std::erfc(delta * st.inv_sigma_sqrt2[f]);
  };
  const float length = st.mean[kLength], width = st.mean[kWidth];
  // The image cuts the surface across one of its extents; the other is seen whole: the length
  // (cut across the width), the width (cut along the length), or the width seen as the longer
  // extent (cut to shorter than the width).
  const float across =
      factor(kLength, length, sfv.length, false) * factor(kWidth, width, sfv.width, true);
  const float along =
      factor(kWidth, width, sfv.width, false) * factor(kLength, length, sfv.length, true);
  const float short_cut = factor(kWidth, width, sfv.length, false);
  return std::max({across, along, short_cut}) * factor(kArea, st.mean[kArea], sfv.area, true);
}

float Matcher::scoreEdge(const CompiledEdge& et, const SegmentFeatureVector& a,
                         const SegmentFeatureVector& b, float distance_slack) const {
  const float values[kEdgeFeatureCount] = {(a.centroid - b.centroid).norm(),
                                           std::abs(a.normal.dot(b.normal))};
  float score = 1.0f;
  for (int f = 0; f < kEdgeFeatureCount; ++f) {
    float delta = std::abs(et.mean[f] - values[f]);
    if (f == kDistance) delta = std::max(0.0f, delta - distance_slack);
    if (delta >= et.max_delta[f]) return 0.0f;
    score *= std::erfc(delta * et.inv_sigma_sqrt2[f]);
  }
  return score;
}

float Matcher::centroidSlack(const CompiledSegment& st, const SegmentFeatureVector& sfv,
                             bool at_border) const {
  if (!at_border) return 0.0f;
  // The visible part's centroid lies within the surface, at most half the missing extent away.
  const float full = std::hypot(st.mean[kLength], st.mean[kWidth]);
  const float seen = std::hypot(sfv.length, sfv.width);
  return 0.5f * std::max(0.0f, full - seen);
}

namespace {

// The entry of track `id` in [first, last), sorted by track_id, or `last`.
template <class It>
It findTrack(It first, It last, std::int64_t id) {
  const It it = std::lower_bound(first, last, id,
                                 [](const auto& m, std::int64_t v) { return m.track_id < v; });
  return it != last && it->track_id == id ? it : last;
}

}  // namespace

void Matcher::reset() {
  memory_.clear();
  frame_ = 0;
}

void Matcher::recallTracks(std::span<const MatchCandidate> segments) {
  for (std::size_t i = 0; i < segments.size(); ++i) {
    recalled_category_[i] = -1;
    if (!segments[i].touches_border || segments[i].track_id < 0) continue;
    const auto it = findTrack(memory_.begin(), memory_.end(), segments[i].track_id);
    if (it != memory_.end() && frame_ - it->last_frame <= params_.border_memory_frames &&
        it->sightings >= params_.border_min_sightings)
      recalled_category_[i] = it->category;
  }
}

void Matcher::rememberTracks(std::span<const MatchCandidate> segments) {
  // This frame's matched tracks update their entries (a track keeps its sightings only while its
  // category stays the same) or are added; expired entries go; the list stays sorted by track.
  const auto remembered = static_cast<std::ptrdiff_t>(memory_.size());  // the sorted part
  for (std::size_t i = 0; i < segments.size(); ++i) {
    if (claimed_[i] <= 0 || segments[i].track_id < 0) continue;
    const int category = detections_[static_cast<std::size_t>(claimed_[i] - 1)].category_index;
    const int whole = cutView(segments[i]) ? 0 : 1;
    const auto it = findTrack(memory_.begin(), memory_.begin() + remembered, segments[i].track_id);
    if (it != memory_.begin() + remembered) {
      it->sightings = (it->category == category ? it->sightings : 0) + whole;
      it->category = category;
      it->last_frame = frame_;
    } else {
      memory_.push_back({segments[i].track_id, category, frame_, whole});
    }
  }
  std::erase_if(memory_, [this](const TrackMemory& m) {
    return frame_ - m.last_frame >= params_.border_memory_frames;
  });
  std::sort(memory_.begin(), memory_.end(),
            [](const TrackMemory& a, const TrackMemory& b) { return a.track_id < b.track_id; });
}

int Matcher::findRoot(int i) {
  while (parent_[i] != i) {
    parent_[i] = parent_[parent_[i]];  // path halving
    i = parent_[i];
  }
  return i;
}

void Matcher::matchTemplate(int t, std::span<const MatchCandidate> segments) {
  const CompiledTemplate& ct = templates_[t];
  const int n = ct.segment_count;
  const float seg_threshold = static_cast<float>(params_.segment_match_threshold);
  const float edge_threshold = static_cast<float>(params_.edge_match_threshold);

  // Candidate sets: one per ST (a segment may be in several).
  for (int k = 0; k < n; ++k) sets_[k].clear();
  for (int i : eligible_) {
    best_score_[i] = 0.0f;
    if (segments[i].touches_border && recalled_category_[i] != ct.category) continue;
    for (int k = 0; k < n; ++k) {
      const float s =
          scoreSegment(segments_[ct.first_segment + k], segments[i].sfv, cutView(segments[i]));
      if (s > seg_threshold) {
        sets_[k].push_back({i, s});
        best_score_[i] = std::max(best_score_[i], s);
      }
    }
  }

  if (n == 1) {  // no edges: counter 0 ≥ |O| − 1 = 0, every matching segment is an instance
    for (const Hit& h : sets_[0]) {
      found_.push_back({t, static_cast<int>(members_.size()), 1, h.score, segments[h.segment].label,
                        segments[h.segment].touches_border});
      members_.push_back(h.segment);
    }
    return;
  }

  // Edges between candidates of different STs, compared against the ET of that ST pair.
  links_.clear();
  for (int a = 0; a < n; ++a) {
    if (sets_[a].empty()) continue;
    for (int b = a + 1; b < n; ++b) {
      const CompiledEdge& et = edges_[ct.first_edge + ObjectTemplate::edgeIndex(a, b, n)];
      const CompiledSegment& st_a = segments_[ct.first_segment + a];
      const CompiledSegment& st_b = segments_[ct.first_segment + b];
      for (const Hit& s : sets_[a]) {
        const MatchCandidate& cs = segments[s.segment];
        const float slack_s = centroidSlack(st_a, cs.sfv, cutView(cs));
        for (const Hit& u : sets_[b]) {
          if (s.segment == u.segment) continue;
          const MatchCandidate& cu = segments[u.segment];
          const float e =
              scoreEdge(et, cs.sfv, cu.sfv, slack_s + centroidSlack(st_b, cu.sfv, cutView(cu)));
          if (e > edge_threshold) {
            links_.push_back({std::min(s.segment, u.segment), std::max(s.segment, u.segment), e});
          }
        }
      }
    }
  }
  if (links_.empty()) return;

  // One matching edge per unordered segment pair (the best of its ST pairs).
  std::sort(links_.begin(), links_.end(), [](const Link& x, const Link& y) {
    return x.a != y.a ? x.a < y.a : x.b != y.b ? x.b < y.b : x.score > y.score;
  });
  links_.erase(std::unique(links_.begin(), links_.end(),
                           [](const Link& x, const Link& y) { return x.a == y.a && x.b == y.b; }),
               links_.end());

  for (const Link& l : links_) {
    parent_[l.a] = l.a;
    parent_[l.b] = l.b;
  }
  for (const Link& l : links_) {
    const int ra = findRoot(l.a), rb = findRoot(l.b);
    if (ra != rb) parent_[std::max(ra, rb)] = std::min(ra, rb);
  }
  for (const Link& l : links_) {
    const int r = findRoot(l.a);
    component_edges_[r] = 0;
    component_edge_score_[r] = 0.0;
  }
  for (const Link& l : links_) {
    const int r = findRoot(l.a);
    ++component_edges_[r];
    component_edge_score_[r] += l.score;
  }

  // Members of each component, grouped by root.
  const std::size_t first = members_.size();
  for (const Link& l : links_) {
    members_.push_back(l.a);
    members_.push_back(l.b);
  }
  auto begin = members_.begin() + static_cast<std::ptrdiff_t>(first);
  std::sort(begin, members_.end(), [this](int x, int y) {
    const int rx = findRoot(x), ry = findRoot(y);
    return rx != ry ? rx < ry : x < y;
  });
  members_.erase(std::unique(begin, members_.end()), members_.end());

  // Keep the found instances' members in place, drop the others.
  std::size_t read = first, write = first;
  while (read < members_.size()) {
    const int root = findRoot(members_[read]);
    std::size_t end = read;
    while (end < members_.size() && findRoot(members_[end]) == root) ++end;
    if (component_edges_[root] >= n - 1) {
      double seg_sum = 0.0;
      int min_label = std::numeric_limits<int>::max();
      bool partial = false;
      for (std::size_t m = read; m < end; ++m) {
        seg_sum += best_score_[members_[m]];
        min_label = std::min(min_label, segments[members_[m]].label);
        partial = partial || segments[members_[m]].touches_border;
      }
      const double count = static_cast<double>(end - read);
      const double score =
          (seg_sum / count) * (component_edge_score_[root] / component_edges_[root]);
      found_.push_back(
          {t, static_cast<int>(write), static_cast<int>(end - read), score, min_label, partial});
      for (std::size_t m = read; m < end; ++m) members_[write++] = members_[m];
    }
    read = end;
  }
  members_.resize(write);
}

std::span<const Detection> Matcher::match(std::span<const MatchCandidate> segments,
                                          const std::optional<Eigen::Isometry3d>& world_from_camera,
                                          const cv::Mat* labels) {
  labels_ = labels;
  adjacency_ = nullptr;
  return matchFrame(segments, world_from_camera);
}

std::span<const Detection> Matcher::match(std::span<const MatchCandidate> segments,
                                          const std::optional<Eigen::Isometry3d>& world_from_camera,
                                          const std::vector<std::uint64_t>& adjacency) {
  labels_ = nullptr;
  adjacency_ = &adjacency;
  return matchFrame(segments, world_from_camera);
}

std::span<const Detection> Matcher::matchFrame(
    std::span<const MatchCandidate> segments,
    const std::optional<Eigen::Isometry3d>& world_from_camera) {
  const std::size_t count = segments.size();
  if (best_score_.size() < count) {
    best_score_.resize(count);
    parent_.resize(count);
    component_edges_.resize(count);
    component_edge_score_.resize(count);
    claimed_.resize(count);
    recalled_category_.resize(count);
  }
  ++frame_;
  if (params_.match_border_segments) recallTracks(segments);
  eligible_.clear();
  for (std::size_t i = 0; i < count; ++i) {
    if (segments[i].consistent && (!segments[i].touches_border ||
                                   (params_.match_border_segments && recalled_category_[i] >= 0)))
      eligible_.push_back(static_cast<int>(i));
  }
  found_.clear();
  members_.clear();
  if (!eligible_.empty()) {
    for (int t = 0; t < static_cast<int>(templates_.size()); ++t) matchTemplate(t, segments);
  }

  // Conflicts: greedy, whole views before cut ones, then by descending score; ties broken by
  // category, template, smallest label.
  order_.resize(found_.size());
  for (std::size_t i = 0; i < found_.size(); ++i) order_[i] = static_cast<int>(i);
  std::sort(order_.begin(), order_.end(), [this](int x, int y) {
    const Found& a = found_[x];
    const Found& b = found_[y];
    const CompiledTemplate& ta = templates_[a.compiled_template];
    const CompiledTemplate& tb = templates_[b.compiled_template];
    if (a.partial != b.partial) return b.partial;  // whole views are surer than cut ones
    if (a.score != b.score) return a.score > b.score;
    if (ta.category != tb.category) return ta.category < tb.category;
    if (ta.template_index != tb.template_index) return ta.template_index < tb.template_index;
    return a.min_label < b.min_label;
  });
  std::fill_n(claimed_.begin(), count, 0);

  std::size_t produced = 0;
  for (int index : order_) {
    const Found& f = found_[index];
    bool free = true;
    for (int m = 0; m < f.member_count && free; ++m)
      free = claimed_[members_[f.first_member + m]] == 0;
    if (!free) continue;
    const CompiledTemplate& ct = templates_[f.compiled_template];
    Eigen::Vector3d weighted = Eigen::Vector3d::Zero();
    Eigen::Vector3d plain = Eigen::Vector3d::Zero();
    double pixels = 0.0;
    for (int m = 0; m < f.member_count; ++m) {
      const MatchCandidate& s = segments[members_[f.first_member + m]];
      const Eigen::Vector3d c = s.sfv.centroid.cast<double>();
      weighted += static_cast<double>(s.pixels) * c;
      plain += c;
      pixels += s.pixels;
    }
    const Eigen::Vector3d centroid =
        pixels > 0 ? Eigen::Vector3d(weighted / pixels)
                   : Eigen::Vector3d(plain / static_cast<double>(f.member_count));

    // The same object as an accepted detection of this category: join it (the nearest one).
    std::size_t join = produced;
    if (params_.same_object_fraction > 0.0 || params_.join_convex_faces) {
      double nearest = std::numeric_limits<double>::infinity();
      for (std::size_t k = 0; k < produced; ++k) {
        const Detection& d = detections_[k];
        if (d.category_index != ct.category) continue;
        const double reach = params_.same_object_fraction * category_extent_[ct.category];
        const double distance = (d.centroid - centroid).norm();
        if (distance < nearest &&
            (distance <= reach || (params_.join_convex_faces &&
                                   meetsDetectionAtCrease(static_cast<int>(k), f, segments)))) {
          nearest = distance;
          join = k;
        }
      }
    }
    for (int m = 0; m < f.member_count; ++m)
      claimed_[members_[f.first_member + m]] = static_cast<int>(join) + 1;
    const bool joined = join < produced;
    if (!joined) {  // a new object
      if (produced == detections_.size()) {
        detections_.emplace_back();
        detection_pixels_.push_back(0.0);
      }
      Detection& d = detections_[produced];
      detection_pixels_[produced] = pixels;
      ++produced;
      d.category = category_names_[ct.category];
      d.category_index = ct.category;
      d.template_index = ct.template_index;
      d.instance = static_cast<int>(produced);
      d.score = f.score;
      d.labels.clear();
      d.centroid = centroid;
      d.partial = false;
    }
    Detection& d = detections_[join];
    for (int m = 0; m < f.member_count; ++m)
      d.labels.push_back(segments[members_[f.first_member + m]].label);
    d.partial = d.partial || f.partial;
    std::sort(d.labels.begin(), d.labels.end());
    if (joined) addPixelWeighted(d.centroid, detection_pixels_[join], centroid, pixels);
  }
  if (params_.match_border_segments) rememberTracks(segments);
  if (params_.join_convex_faces || params_.join_coplanar_rims) joinFacesAndRims(segments, produced);
  if (params_.part_max_steps > 0) joinObjectParts(segments, produced);
  for (std::size_t k = 0; k < produced; ++k) {
    Detection& d = detections_[k];
    if (world_from_camera) {
      d.world = *world_from_camera * d.centroid;
    } else {
      d.world.reset();
    }
  }
  detection_count_ = produced;
  return {detections_.data(), produced};
}

namespace {

// Whether a pixel of `b` has a 4-neighbour of `a`, searched where b's box meets a's box grown by
// one pixel (a candidate without a box: the whole image).
bool touchInImage(const cv::Mat& labels, const MatchCandidate& a, const MatchCandidate& b) {
  const cv::Rect image(0, 0, labels.cols, labels.rows);
  const cv::Rect box_a = a.box.empty() ? image : a.box;
  const cv::Rect box_b = b.box.empty() ? image : b.box;
  const cv::Rect grown(box_a.x - 1, box_a.y - 1, box_a.width + 2, box_a.height + 2);
  const cv::Rect search = grown & box_b & image;
  for (int y = search.y; y < search.y + search.height; ++y) {
    const int* row = labels.ptr<int>(y);
    const int* above = y > 0 ? labels.ptr<int>(y - 1) : nullptr;
    const int* below = y + 1 < labels.rows ? labels.ptr<int>(y + 1) : nullptr;
    for (int x = search.x; x < search.x + search.width; ++x) {
      if (row[x] != b.label) continue;
      if ((x > 0 && row[x - 1] == a.label) || (x + 1 < labels.cols && row[x + 1] == a.label) ||
          (above != nullptr && above[x] == a.label) || (below != nullptr && below[x] == a.label))
        return true;
    }
  }
  return false;
}

}  // namespace

bool Matcher::meetsDetectionAtCrease(int detection, const Found& f,
                                     std::span<const MatchCandidate> segments) {
  for (std::size_t i = 0; i < segments.size(); ++i) {
    if (claimed_[i] != detection + 1) continue;
    for (int m = 0; m < f.member_count; ++m) {
      if (faceOf(segments[i], segments[members_[f.first_member + m]])) return true;
    }
  }
  return false;
}

// Candidate `i` (`segment`) joins detection k without being matched: its label, pixels (centroid)
// and border.
void Matcher::joinSegment(std::size_t k, std::size_t i, const MatchCandidate& segment) {
  claimed_[i] = -static_cast<int>(k + 1);
  Detection& d = detections_[k];
  d.labels.insert(std::upper_bound(d.labels.begin(), d.labels.end(), segment.label), segment.label);
  addPixelWeighted(d.centroid, detection_pixels_[k], segment.sfv.centroid.cast<double>(),
                   segment.pixels);
  d.partial = d.partial || segment.touches_border;
}

// Every planar segment no detection holds that meets a matched segment at a convex crease
// (join_convex_faces), or is a coplanar rim of one (join_coplanar_rims), joins that segment's
// detection (the first such segment in candidate order: deterministic); joined segments do not
// bring further ones in, so a detection grows by one step.
void Matcher::joinFacesAndRims(std::span<const MatchCandidate> segments, std::size_t produced) {
  if (produced == 0) return;
  const std::size_t count = segments.size();
  for (std::size_t i = 0; i < count; ++i) {
    if (claimed_[i] != 0) continue;
    const SegmentFeatureVector& face = segments[i].sfv;
    if (!(face.flatness <= params_.face_max_flatness) || face.length <= 0.0f) continue;
    for (std::size_t j = 0; j < count; ++j) {
      if (claimed_[j] <= 0) continue;  // matched segments only
      const bool is_face = params_.join_convex_faces &&
                           face.length <= params_.face_max_length_ratio * segments[j].sfv.length &&
                           faceOf(segments[j], segments[i]);
      if (!is_face && !(params_.join_coplanar_rims && rimOf(segments[j], segments[i]))) continue;
      joinSegment(static_cast<std::size_t>(claimed_[j] - 1), i, segments[i]);
      break;
    }
  }
}

// Parts no template matched (a chair's back, legs, armrests): in each step, a segment no
// detection holds joins the detection of a segment it touches, in the image and in 3-D (centroids
// within the two half diagonals), when it lies wholly within part_reach_fraction × the category's
// extent of the detection's centroid before any part joined, and has at most part_max_pixel_ratio
// × the detection's pixels. Segments joined in one step may bring in others in the next.
void Matcher::joinObjectParts(std::span<const MatchCandidate> segments, std::size_t produced) {
  if (produced == 0) return;
  const std::size_t count = segments.size();
  part_anchor_.resize(produced);
  for (std::size_t k = 0; k < produced; ++k) part_anchor_[k] = detections_[k].centroid;
  const double tolerance = params_.crease_tolerance;
  for (int step = 0; step < params_.part_max_steps; ++step) {
    part_claimed_.assign(claimed_.begin(), claimed_.begin() + static_cast<std::ptrdiff_t>(count));
    bool joined = false;
    for (std::size_t i = 0; i < count; ++i) {
      if (part_claimed_[i] != 0) continue;
      const SegmentFeatureVector& part = segments[i].sfv;
      const Eigen::Vector3d centre = part.centroid.cast<double>();
      const double half_part = halfDiagonal(part);
      for (std::size_t j = 0; j < count; ++j) {
        if (part_claimed_[j] == 0) continue;
        const auto k = static_cast<std::size_t>(std::abs(part_claimed_[j]) - 1);
        const double reach =
            params_.part_reach_fraction * category_extent_[detections_[k].category_index];
        const SegmentFeatureVector& held = segments[j].sfv;
        if ((centre - part_anchor_[k]).norm() + half_part > reach ||
            segments[i].pixels > params_.part_max_pixel_ratio * detection_pixels_[k] ||
            (part.centroid - held.centroid).norm() > half_part + halfDiagonal(held) + tolerance ||
            !touches(segments[j], segments[i]))
          continue;
        joinSegment(k, i, segments[i]);
        joined = true;
        break;
      }
    }
    if (!joined) break;
  }
}

// Whether `face` meets `matched` at a convex crease, and touches it in the image when the frame's
// adjacency is known.
bool Matcher::faceOf(const MatchCandidate& matched, const MatchCandidate& face) {
  return meetAtConvexCrease(matched.sfv, face.sfv, params_) && touches(matched, face);
}

// A rim is either a small segment (≤ rim_max_pixel_ratio × the matched one's pixels) within the
// matched box grown by twice its thickness, pixels / (box width + height) — a strip's width, about
// 1.5 × it for a frame around three sides — or a segment of any size within the matched box grown
// by rim_box_slack (the panel inside a matched door frame). A coplanar wall reaches beyond both.
bool Matcher::rimOf(const MatchCandidate& matched, const MatchCandidate& rim) {
  if (matched.box.empty() || rim.box.empty()) return false;
  const SegmentFeatureVector& m = matched.sfv;
  if (std::abs(m.normal.dot(rim.sfv.normal)) < params_.rim_min_normal_dot ||
      std::abs((rim.sfv.centroid - m.centroid).dot(m.normal)) > params_.crease_tolerance)
    return false;
  const bool small = rim.pixels <= params_.rim_max_pixel_ratio * matched.pixels;
  const int margin =
      small ? 2 * rim.pixels / std::max(1, rim.box.width + rim.box.height) : params_.rim_box_slack;
  const cv::Rect grown(matched.box.x - margin, matched.box.y - margin,
                       matched.box.width + 2 * margin, matched.box.height + 2 * margin);
  return (rim.box & grown) == rim.box && touches(matched, rim);
}

// Whether a and b touch in the image when the frame's adjacency is known (else true).
bool Matcher::touches(const MatchCandidate& a, const MatchCandidate& b) {
  if (labels_ != nullptr) return touchInImage(*labels_, a, b);
  if (adjacency_ == nullptr) return true;
  const auto lo = static_cast<std::uint64_t>(std::min(a.label, b.label));
  const auto hi = static_cast<std::uint64_t>(std::max(a.label, b.label));
  return std::binary_search(adjacency_->begin(), adjacency_->end(), lo << 32 | hi);
}

void adjacentLabelPairs(const cv::Mat& labels, std::vector<std::uint64_t>& out) {
  out.clear();
  auto add = [&out](int a, int b) {
    if (a == b || a <= 0 || b <= 0) return;
    const auto lo = static_cast<std::uint64_t>(std::min(a, b));
    const auto hi = static_cast<std::uint64_t>(std::max(a, b));
    const std::uint64_t key = lo << 32 | hi;
    if (out.empty() || out.back() != key) out.push_back(key);  // runs along one boundary
  };
  for (int y = 0; y < labels.rows; ++y) {
    const int* row = labels.ptr<int>(y);
    const int* below = y + 1 < labels.rows ? labels.ptr<int>(y + 1) : nullptr;
    for (int x = 0; x < labels.cols; ++x) {
      if (x + 1 < labels.cols) add(row[x], row[x + 1]);
      if (below != nullptr) add(row[x], below[x]);
    }
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
}

bool meetAtConvexCrease(const SegmentFeatureVector& a, const SegmentFeatureVector& b,
                        const MatcherParams& params) {
  if (std::abs(a.normal.dot(b.normal)) > params.crease_max_normal_dot) return false;
  const Eigen::Vector3f offset = b.centroid - a.centroid;
  const float tolerance = static_cast<float>(params.crease_tolerance);
  const float half_a = halfDiagonal(a);
  const float half_b = halfDiagonal(b);
  if (offset.norm() > half_a + half_b + tolerance) return false;
  const float b_behind_a = -offset.dot(a.normal);  // normals face the camera
  const float a_behind_b = offset.dot(b.normal);
  return b_behind_a > 0.0f && b_behind_a <= half_b + tolerance && a_behind_b > 0.0f &&
         a_behind_b <= half_a + tolerance;
}

void Matcher::drawObjectMask(const cv::Mat& labels, cv::Mat& mask) {
  mask.create(labels.size(), CV_16U);
  for (int y = 0; y < mask.rows; ++y) {  // not setTo: its Scalar argument allocates
    std::fill_n(mask.ptr<std::uint16_t>(y), mask.cols, std::uint16_t{0});
  }
  if (detection_count_ == 0) return;
  int max_label = 0;
  for (std::size_t i = 0; i < detection_count_; ++i) {
    for (int l : detections_[i].labels) max_label = std::max(max_label, l);
  }
  detail::assignGrowing(detection_of_label_, static_cast<std::size_t>(max_label) + 1, 0);
  for (std::size_t i = 0; i < detection_count_; ++i) {
    for (int l : detections_[i].labels) {
      if (l > 0) detection_of_label_[l] = static_cast<std::uint16_t>(i + 1);
    }
  }
  // Per detection the rows it covers, and in each row its first and last column: the bounding
  // box as [x0, x1] × [y0, y1], empty (x0 > x1) until a pixel is seen.
  detail::assignGrowing(detection_box_, detection_count_,
                        cv::Rect(labels.cols, labels.rows, -1, -1));
  for (int y = 0; y < labels.rows; ++y) {
    const int* in = labels.ptr<int>(y);
    std::uint16_t* out = mask.ptr<std::uint16_t>(y);
    int x = 0;
    while (x < labels.cols) {
      const int l = in[x];
      const std::uint16_t d =
          l > 0 && l <= max_label ? detection_of_label_[static_cast<std::size_t>(l)] : 0;
      int end = x + 1;
      while (end < labels.cols && in[end] == l) ++end;  // a run of one label
      if (d != 0) {
        std::fill(out + x, out + end, static_cast<std::uint16_t>(detections_[d - 1].instance));
        cv::Rect& b = detection_box_[d - 1];  // x, y: min corner; width, height: max corner
        b.x = std::min(b.x, x);
        b.y = std::min(b.y, y);
        b.width = std::max(b.width, end - 1);
        b.height = std::max(b.height, y);
      }
      x = end;
    }
  }
  if (!params_.fill_enclosed) return;
  for (std::size_t i = 0; i < detection_count_; ++i) {
    const cv::Rect& c = detection_box_[i];
    if (c.width < c.x || c.height < c.y) continue;
    fillEnclosed(mask, cv::Rect(c.x, c.y, c.width - c.x + 1, c.height - c.y + 1),
                 static_cast<std::uint16_t>(detections_[i].instance));
  }
}

// Flood fill from the box's border through the pixels `instance` does not cover; what it cannot
// reach is enclosed, and its uncovered pixels (0) become `instance`. The box is copied into a
// state grid with two rings around it: the outer one a wall, the inner one free, so one seed in
// the free ring reaches every border pixel and the flood needs no bounds checks.
void Matcher::fillEnclosed(cv::Mat& mask, const cv::Rect& box, std::uint16_t instance) {
  if (box.width < 3 || box.height < 3) return;  // nothing can be enclosed
  // An enclosed pixel has `instance` on both sides in its row and in its column (else the flood
  // reaches it along that line): the flood runs only when such an uncovered pixel exists, which
  // most detections (convex faces) do not have. The spans come from scans inwards from the box's
  // edges (short for compact shapes), the test is branch-free over the rows.
  detail::assignGrowing(spans_, 2 * static_cast<std::size_t>(box.width + box.height), 0);
  int* row_first = spans_.data();
  int* row_last = row_first + box.height;
  int* col_first = row_last + box.height;
  int* col_last = col_first + box.width;
  const auto covered = [&](int x, int y) {
    return mask.at<std::uint16_t>(box.y + y, box.x + x) == instance;
  };
  for (int y = 0; y < box.height; ++y) {
    int first = 0, last = box.width - 1;
    while (first < box.width && !covered(first, y)) ++first;
    while (last > first && !covered(last, y)) --last;
    row_first[y] = first;
    row_last[y] = last;  // first == width: no pixel of the row is covered
  }
  for (int x = 0; x < box.width; ++x) {
    int first = 0, last = box.height - 1;
    while (first < box.height && !covered(x, first)) ++first;
    while (last > first && !covered(x, last)) --last;
    col_first[x] = first;
    col_last[x] = last;
  }
  int candidates = 0;
  for (int y = 1; y + 1 < box.height; ++y) {
    const std::uint16_t* row = mask.ptr<std::uint16_t>(box.y + y) + box.x;
    for (int x = row_first[y] + 1; x < row_last[y]; ++x) {
      candidates += static_cast<int>(row[x] == 0) & static_cast<int>(col_first[x] < y) &
                    static_cast<int>(y < col_last[x]);
    }
  }
  if (candidates == 0) return;
  enum : std::uint8_t { kFree = 0, kWall = 1, kReached = 2 };  // kWall == (pixel covered)
  const int stride = box.width + 4;
  const int rows = box.height + 4;
  detail::assignGrowing(outside_, static_cast<std::size_t>(stride) * static_cast<std::size_t>(rows),
                        kFree);
  std::uint8_t* state = outside_.data();
  for (int x = 0; x < stride; ++x) state[x] = state[(rows - 1) * stride + x] = kWall;
  for (int y = 0; y < rows; ++y) state[y * stride] = state[y * stride + stride - 1] = kWall;
  for (int y = 0; y < box.height; ++y) {
    const std::uint16_t* row = mask.ptr<std::uint16_t>(box.y + y) + box.x;
    std::uint8_t* s = state + (y + 2) * stride + 2;
    for (int x = 0; x < box.width; ++x) s[x] = static_cast<std::uint8_t>(row[x] == instance);
  }
  flood_stack_.clear();
  const int seed = stride + 1;
  state[seed] = kReached;
  flood_stack_.push_back(seed);
  const int steps[4] = {-1, 1, -stride, stride};
  while (!flood_stack_.empty()) {
    const int i = flood_stack_.back();
    flood_stack_.pop_back();
    for (int step : steps) {
      const int j = i + step;
      if (state[j] != kFree) continue;
      state[j] = kReached;
      flood_stack_.push_back(j);
    }
  }
  for (int y = 0; y < box.height; ++y) {
    std::uint16_t* row = mask.ptr<std::uint16_t>(box.y + y) + box.x;
    const std::uint8_t* s = state + (y + 2) * stride + 2;
    for (int x = 0; x < box.width; ++x) {
      row[x] = s[x] == kFree && row[x] == 0 ? instance : row[x];  // branch-free select
    }
  }
}

}  // namespace segcat
