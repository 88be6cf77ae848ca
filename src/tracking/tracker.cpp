#include "segcat/core.hpp"
#include "segcat/tracking.hpp"

#include <algorithm>
#include <cmath>

namespace segcat {

namespace json_detail {
// The macro defines inline functions; the exported ones below forward to them.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(TrackerParams, cell_size, history, alpha, beta, tau,
                                                min_lifetime, new_id_below, seed, use_length,
                                                use_width, use_area, use_flatness, use_elongation,
                                                use_color, use_centroid, use_normal, floor_length,
                                                floor_width, floor_area, floor_flatness,
                                                floor_elongation, floor_hue, floor_sat, floor_val,
                                                floor_centroid, floor_normal)
}  // namespace json_detail

void to_json(nlohmann::json& j, const TrackerParams& p) {
  json_detail::to_json(j, p);
}
void from_json(const nlohmann::json& j, TrackerParams& p) {
  json_detail::from_json(j, p);
}

namespace {

// erfc(δ / (σ √2)) with σ = max(β|μ|, floor): 1 for equal features, falling with the difference.
double featureScore(double remembered, double candidate, double beta, double floor) {
  const double sigma = std::max(beta * std::abs(remembered), floor);
  return std::erfc(std::abs(remembered - candidate) / (sigma * std::sqrt(2.0)));
}

std::uint64_t hashId(std::int64_t id) {
  return static_cast<std::uint64_t>(id) * 0x9E3779B97F4A7C15ull;
}

}  // namespace

double pairScore(const SegmentFeatureVector& m, const SegmentFeatureVector& k,
                 const TrackerParams& p) {
  const double b = p.beta;
  double score = 1.0;
  if (p.use_length) score *= featureScore(m.length, k.length, b, p.floor_length);
  if (p.use_width) score *= featureScore(m.width, k.width, b, p.floor_width);
  if (p.use_area) score *= featureScore(m.area, k.area, b, p.floor_area);
  if (p.use_flatness) score *= featureScore(m.flatness, k.flatness, b, p.floor_flatness);
  if (p.use_elongation) score *= featureScore(m.elongation, k.elongation, b, p.floor_elongation);
  if (p.use_color) {
    // Hue is circular and meaningless on grey: its difference is the arc between the two hues,
    // shrunk by the smaller saturation (the chord in the HSV cone's chroma plane, roughly).
    const int dh = std::abs(static_cast<int>(m.hue) - static_cast<int>(k.hue));
    const double arc = std::min(dh, 256 - dh) * std::min(m.sat, k.sat) / 255.0;
    score *= std::erfc(arc / (p.floor_hue * std::sqrt(2.0)));
    score *= featureScore(m.sat, k.sat, b, p.floor_sat);
    score *= featureScore(m.val, k.val, b, p.floor_val);
  }
  if (p.use_centroid) {
    for (int i = 0; i < 3; ++i) {
      score *= featureScore(m.centroid[i], k.centroid[i], b, p.floor_centroid);
    }
  }
  if (p.use_normal) {
    for (int i = 0; i < 3; ++i) score *= featureScore(m.normal[i], k.normal[i], b, p.floor_normal);
  }
  return score;
}

ParticleTracker::ParticleTracker(TrackerParams params) : params_(params), rng_(params.seed) {
  if (params_.cell_size < 1) throw Error("tracker", "cell_size must be at least 1 px");
  if (params_.history < 1) throw Error("tracker", "history (M) must be at least 1");
  frames_.resize(static_cast<std::size_t>(params_.history));
  memo_.resize(static_cast<std::size_t>(params_.history));
  frame_numbers_.assign(static_cast<std::size_t>(params_.history), -1);
}

void ParticleTracker::reset() {
  rng_.seed(params_.seed);
  frame_ = 0;
  width_ = height_ = 0;
  std::fill(frame_numbers_.begin(), frame_numbers_.end(), -1);
}

void ParticleTracker::resize(int width, int height) {
  width_ = width;
  height_ = height;
  cell_ = params_.cell_size;
  cells_x_ = (width + cell_ - 1) / cell_;
  cells_y_ = (height + cell_ - 1) / cell_;
  const auto count = static_cast<std::size_t>(cells_x_) * static_cast<std::size_t>(cells_y_);
  segment_of_.assign(count, -1);
  lifetime_.assign(count, 0);
  last_id_.assign(count, 0);
  history_.assign(count * static_cast<std::size_t>(params_.history), Entry{-1, 0});
  order_.resize(count);
  std::fill(frame_numbers_.begin(), frame_numbers_.end(), -1);
}

void ParticleTracker::track(const Segmentation& segmentation,
                            const std::vector<SegmentFeatureVector>& sfvs, TrackedFrame& out) {
  const cv::Mat& labels = segmentation.labels;
  const int count = segmentation.count();
  if (labels.type() != CV_32S || labels.empty()) {
    throw Error("tracker", "segment labels must be a non-empty CV_32S image");
  }
  if (static_cast<int>(sfvs.size()) != count) {
    throw Error("tracker",
                std::to_string(sfvs.size()) + " SFVs for " + std::to_string(count) + " segments");
  }
  if (labels.cols != width_ || labels.rows != height_) resize(labels.cols, labels.rows);
  const int history = params_.history;
  const auto segments = static_cast<std::size_t>(count);
  const std::size_t particles = segment_of_.size();

  // 1. Re-place every particle at a random pixel of its cell. The multiply-shift maps the 16-bit
  // halves of one 32-bit draw onto the cell's columns and rows the same way on every platform.
  for (int cy = 0; cy < cells_y_; ++cy) {
    const int y0 = cy * cell_;
    const auto h = static_cast<std::uint32_t>(std::min(cell_, height_ - y0));
    for (int cx = 0; cx < cells_x_; ++cx) {
      const int x0 = cx * cell_;
      const auto w = static_cast<std::uint32_t>(std::min(cell_, width_ - x0));
      const std::uint32_t r = rng_();
      const int u = x0 + static_cast<int>(((r & 0xffffu) * w) >> 16);
      const int v = y0 + static_cast<int>(((r >> 16) * h) >> 16);
      const int label = labels.ptr<int>(v)[u];
      if (label < 0 || label > count) {
        throw Error("tracker",
                    "label " + std::to_string(label) + " outside 0.." + std::to_string(count));
      }
      segment_of_[static_cast<std::size_t>(cy * cells_x_ + cx)] = label - 1;
    }
  }

  // 2. Group the particles by segment (counting sort).
  segment_start_.assign(segments + 1, 0);
  for (std::size_t p = 0; p < particles; ++p) {
    if (segment_of_[p] >= 0) ++segment_start_[static_cast<std::size_t>(segment_of_[p]) + 1];
  }
  for (std::size_t s = 0; s < segments; ++s) segment_start_[s + 1] += segment_start_[s];
  {
    // Reuse best_id_ as the fill cursor before it holds IDs.
    best_id_.assign(segment_start_.begin(), segment_start_.end() - 1);
    for (std::size_t p = 0; p < particles; ++p) {
      const int s = segment_of_[p];
      if (s >= 0)
        order_[static_cast<std::size_t>(best_id_[static_cast<std::size_t>(s)]++)] =
            static_cast<std::int32_t>(p);
    }
  }

  // 3. Votes. Particles are visited segment by segment, so the memo entry of an old segment is
  // valid while it names the new segment being voted on: each (old frame, old segment, new
  // segment) score is computed once.
  for (int j = 0; j < history; ++j) {
    memo_[static_cast<std::size_t>(j)].assign(frames_[static_cast<std::size_t>(j)].size(),
                                              Memo{-1, 0.0f});
  }
  best_id_.assign(segments, 0);
  normalised_vote_.assign(segments, 0.0);
  for (std::size_t s = 0; s < segments; ++s) {
    candidates_.clear();
    std::int64_t votes = 0;
    for (auto i = segment_start_[s]; i < segment_start_[s + 1]; ++i) {
      const auto p = static_cast<std::size_t>(order_[static_cast<std::size_t>(i)]);
      double age_weight = 1.0;
      for (int j = 1; j <= history; ++j, age_weight *= params_.alpha) {
        const std::int64_t f = frame_ - j;
        if (f < 0) break;
        const auto slot = static_cast<std::size_t>(f % history);
        if (frame_numbers_[slot] != f) continue;
        const Entry& e = history_[p * static_cast<std::size_t>(history) + slot];
        if (e.segment < 0) continue;
        Memo& memo = memo_[slot][static_cast<std::size_t>(e.segment)];
        if (memo.segment != static_cast<std::int32_t>(s)) {
          memo.segment = static_cast<std::int32_t>(s);
          memo.score = static_cast<float>(
              pairScore(frames_[slot][static_cast<std::size_t>(e.segment)], sfvs[s], params_));
        }
        ++votes;
        const double vote = age_weight * memo.score;
        if (vote <= 0) continue;
        auto it = std::find_if(candidates_.begin(), candidates_.end(),
                               [&e](const Candidate& c) { return c.id == e.id; });
        if (it == candidates_.end()) {
          candidates_.push_back({e.id, vote});
        } else {
          it->vote += vote;
        }
      }
    }
    const Candidate* best = nullptr;
    for (const Candidate& c : candidates_) {
      if (best == nullptr || c.vote > best->vote || (c.vote == best->vote && c.id < best->id)) {
        best = &c;
      }
    }
    if (best != nullptr) {
      best_id_[s] = best->id;
      normalised_vote_[s] = best->vote / static_cast<double>(votes);
    } else if (votes > 0) {
      normalised_vote_[s] = 0.0;  // votes, all of weight 0
    } else {
      normalised_vote_[s] = -1.0;  // no vote at all
    }
  }

  // 4. IDs, largest segment first; a taken ID or no (or too weak a) vote gives a new ID.
  by_size_.resize(segments);
  for (std::size_t s = 0; s < segments; ++s) by_size_[s] = static_cast<std::int32_t>(s);
  std::sort(by_size_.begin(), by_size_.end(), [&segmentation](std::int32_t a, std::int32_t b) {
    const int pa = segmentation.segments[static_cast<std::size_t>(a)].pixels;
    const int pb = segmentation.segments[static_cast<std::size_t>(b)].pixels;
    return pa != pb ? pa > pb : a < b;
  });
  std::size_t table = 16;
  while (table < 2 * segments + 2) table *= 2;
  taken_.assign(table, 0);
  const std::uint64_t mask = table - 1;
  out.frame = frame_;
  out.segments.resize(segments);
  for (const std::int32_t s32 : by_size_) {
    const auto s = static_cast<std::size_t>(s32);
    std::int64_t id = best_id_[s];
    if (normalised_vote_[s] >= 0 && normalised_vote_[s] < params_.new_id_below) id = 0;
    if (id != 0) {
      for (std::uint64_t h = hashId(id) >> 32;; ++h) {
        std::int64_t& slot = taken_[h & mask];
        if (slot == id) {
          id = 0;  // taken by a larger segment
          break;
        }
        if (slot == 0) {
          slot = id;
          break;
        }
      }
    }
    if (id == 0) id = next_id_++;  // new IDs are never in the table
    TrackedSegment& t = out.segments[s];
    t.label = s32 + 1;
    t.id = id;
    t.consistent = false;
    t.mean_lifetime = 0.0f;
    t.particles = 0;
  }

  // 5. Particles take their segment's ID; lifetimes.
  const auto now = static_cast<std::size_t>(frame_ % history);
  for (std::size_t p = 0; p < particles; ++p) {
    Entry& e = history_[p * static_cast<std::size_t>(history) + now];
    const int s = segment_of_[p];
    if (s < 0) {
      e = Entry{-1, 0};  // saw no segment: remembers nothing, lifetime unchanged
      continue;
    }
    TrackedSegment& t = out.segments[static_cast<std::size_t>(s)];
    const bool weak = normalised_vote_[static_cast<std::size_t>(s)] < params_.tau;
    if (last_id_[p] == t.id && !weak) {
      ++lifetime_[p];
    } else {
      lifetime_[p] = 1;
    }
    last_id_[p] = t.id;
    e = Entry{s, t.id};
    t.mean_lifetime += static_cast<float>(lifetime_[p]);
    ++t.particles;
  }
  for (TrackedSegment& t : out.segments) {
    if (t.particles > 0) t.mean_lifetime /= static_cast<float>(t.particles);
    t.consistent = t.particles > 0 && t.mean_lifetime > params_.min_lifetime;
  }

  frames_[now].assign(sfvs.begin(), sfvs.end());
  frame_numbers_[now] = frame_;
  ++frame_;
}

}  // namespace segcat
