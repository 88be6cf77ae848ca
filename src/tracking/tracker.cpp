#include "segcat/core.hpp"
#include "segcat/tracking.hpp"

#include "core/buffers.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace segcat {

namespace json_detail {
// The macro defines inline functions; the exported ones below forward to them.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(TrackerParams, cell_size, history, alpha, beta, tau,
                                                min_lifetime, new_id_below, seed, use_length,
                                                use_width, use_area, use_flatness, use_elongation,
                                                use_color, use_centroid, use_normal, floor_length,
                                                floor_width, floor_area, floor_flatness,
                                                floor_elongation, floor_hue, floor_sat, floor_val,
                                                floor_centroid, floor_normal, depth_tolerance,
                                                depth_tolerance_quadratic, replace_within_cell)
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
  compensated_.resize(static_cast<std::size_t>(params_.history));
  current_from_slot_.assign(static_cast<std::size_t>(params_.history),
                            Eigen::Isometry3f::Identity());
}

void ParticleTracker::reset() {
  rng_.seed(params_.seed);
  frame_ = 0;
  has_points_ = false;
  moved_ = 0;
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
  pixel_u_.assign(count, 0);
  pixel_v_.assign(count, 0);
  point_.assign(count, Eigen::Vector3f::Zero());
  claim_.assign(count, -1);
  land_u_.assign(count, 0);
  land_v_.assign(count, 0);
  land_size_.assign(count, 0);
  next_lifetime_.assign(count, 0);
  next_last_id_.assign(count, 0);
  next_history_.assign(history_.size(), Entry{-1, 0});
  has_points_ = false;
  std::fill(frame_numbers_.begin(), frame_numbers_.end(), -1);
}

void ParticleTracker::check(const Segmentation& segmentation,
                            const std::vector<SegmentFeatureVector>& sfvs) {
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
}

int ParticleTracker::labelAt(const cv::Mat& labels, int u, int v, int count) const {
  const int label = labels.ptr<int>(v)[u];
  if (label < 0 || label > count) {
    throw Error("tracker",
                "label " + std::to_string(label) + " outside 0.." + std::to_string(count));
  }
  return label;
}

void ParticleTracker::randomPixelInCell(int cx, int cy, int& u, int& v) {
  // The multiply-shift maps the 16-bit halves of one 32-bit draw onto the cell's columns and rows
  // the same way on every platform.
  const int x0 = cx * cell_, y0 = cy * cell_;
  const auto w = static_cast<std::uint32_t>(std::min(cell_, width_ - x0));
  const auto h = static_cast<std::uint32_t>(std::min(cell_, height_ - y0));
  const std::uint32_t r = rng_();
  u = x0 + static_cast<int>(((r & 0xffffu) * w) >> 16);
  v = y0 + static_cast<int>(((r >> 16) * h) >> 16);
}

void ParticleTracker::placeInCells(const cv::Mat& labels, int count) {
  // Re-place every particle at a random pixel of its cell.
  for (int cy = 0; cy < cells_y_; ++cy) {
    for (int cx = 0; cx < cells_x_; ++cx) {
      int u = 0, v = 0;
      randomPixelInCell(cx, cy, u, v);
      const auto p = static_cast<std::size_t>(cy * cells_x_ + cx);
      segment_of_[p] = labelAt(labels, u, v, count) - 1;
      pixel_u_[p] = u;
      pixel_v_[p] = v;
    }
  }
}

void ParticleTracker::moveParticles(const Segmentation& segmentation, const cv::Mat& depth,
                                    const Eigen::Isometry3d& current_from_previous) {
  const cv::Mat& labels = segmentation.labels;
  const int count = segmentation.count();
  const Eigen::Matrix3f rotation = current_from_previous.rotation().cast<float>();
  const Eigen::Vector3f translation = current_from_previous.translation().cast<float>();
  const auto fx = static_cast<float>(intrinsics_.fx), fy = static_cast<float>(intrinsics_.fy);
  const auto cx = static_cast<float>(intrinsics_.cx), cy = static_cast<float>(intrinsics_.cy);
  const auto abs_tol = static_cast<float>(params_.depth_tolerance);
  const auto quad_tol = static_cast<float>(params_.depth_tolerance_quadratic);
  const std::size_t particles = segment_of_.size();
  const auto history = static_cast<std::size_t>(params_.history);
  std::fill(claim_.begin(), claim_.end(), -1);
  // 1. Move, re-project and check every remembered point; per landing cell keep the longest-lived
  // particle, on a tie the one landing on the smaller segment (thin segments keep their particles),
  // then the lowest index (particles are visited in index order).
  for (std::size_t p = 0; p < particles; ++p) {
    if (point_[p].z() <= 0.0f) continue;
    const Eigen::Vector3f x = rotation * point_[p] + translation;
    if (!(x.z() > 0.0f)) continue;
    const float uf = fx * x.x() / x.z() + cx;
    const float vf = fy * x.y() / x.z() + cy;
    if (!(uf > -0.5f && vf > -0.5f && uf < static_cast<float>(width_) - 0.5f &&
          vf < static_cast<float>(height_) - 0.5f)) {
      continue;  // off-image
    }
    const int u = std::clamp(static_cast<int>(std::lround(uf)), 0, width_ - 1);
    const int v = std::clamp(static_cast<int>(std::lround(vf)), 0, height_ - 1);
    const float z = depth.ptr<float>(v)[u];
    if (!(z > 0.0f) || std::abs(z - x.z()) > std::max(abs_tol, quad_tol * x.z() * x.z())) {
      continue;  // no depth there, or another surface (occlusion, disocclusion)
    }
    const auto c = static_cast<std::size_t>((v / cell_) * cells_x_ + u / cell_);
    const int label = labelAt(labels, u, v, count);
    const int size = label > 0 ? segmentation.segments[static_cast<std::size_t>(label) - 1].pixels
                               : std::numeric_limits<int>::max();
    const std::int32_t q32 = claim_[c];
    bool take = q32 < 0;
    if (!take) {
      const auto q = static_cast<std::size_t>(q32);
      take = lifetime_[p] > lifetime_[q] || (lifetime_[p] == lifetime_[q] && size < land_size_[q]);
    }
    if (take) {
      claim_[c] = static_cast<std::int32_t>(p);
      land_u_[p] = u;
      land_v_[p] = v;
      land_size_[p] = size;
    }
  }
  // 2. One particle per cell, in cell order with one random draw per cell as placeInCells: the
  // kept mover (re-placed at the random pixel when that pixel carries its landing pixel's label and
  // has depth), or a fresh particle at the random pixel.
  moved_ = 0;
  for (int gy = 0; gy < cells_y_; ++gy) {
    for (int gx = 0; gx < cells_x_; ++gx) {
      int u = 0, v = 0;
      randomPixelInCell(gx, gy, u, v);
      const auto c = static_cast<std::size_t>(gy * cells_x_ + gx);
      const std::int32_t q32 = claim_[c];
      if (q32 >= 0) {
        const auto q = static_cast<std::size_t>(q32);
        const int lu = land_u_[q], lv = land_v_[q];
        const bool replace = params_.replace_within_cell &&
                             labels.ptr<int>(v)[u] == labels.ptr<int>(lv)[lu] &&
                             depth.ptr<float>(v)[u] > 0.0f;
        if (!replace) {
          u = lu;
          v = lv;
        }
        next_lifetime_[c] = lifetime_[q];
        next_last_id_[c] = last_id_[q];
        std::copy_n(history_.begin() + static_cast<std::ptrdiff_t>(q * history), history,
                    next_history_.begin() + static_cast<std::ptrdiff_t>(c * history));
        ++moved_;
      } else {
        next_lifetime_[c] = 0;
        next_last_id_[c] = 0;
        std::fill_n(next_history_.begin() + static_cast<std::ptrdiff_t>(c * history), history,
                    Entry{-1, 0});
      }
      segment_of_[c] = labelAt(labels, u, v, count) - 1;
      pixel_u_[c] = u;
      pixel_v_[c] = v;
    }
  }
  lifetime_.swap(next_lifetime_);
  last_id_.swap(next_last_id_);
  history_.swap(next_history_);
}

void ParticleTracker::rememberPoints(const cv::Mat& depth, const Intrinsics& k) {
  for (std::size_t p = 0; p < point_.size(); ++p) {
    const int u = pixel_u_[p], v = pixel_v_[p];
    const float z = depth.ptr<float>(v)[u];
    point_[p] =
        z > 0.0f ? Eigen::Vector3f(backProject(k, u, v, z).cast<float>()) : Eigen::Vector3f::Zero();
  }
  has_points_ = true;
}

void ParticleTracker::track(const Segmentation& segmentation,
                            const std::vector<SegmentFeatureVector>& sfvs, TrackedFrame& out) {
  check(segmentation, sfvs);
  placeInCells(segmentation.labels, segmentation.count());
  has_points_ = false;
  moved_ = 0;
  vote(segmentation, sfvs, frames_, out);
}

void ParticleTracker::track(const Segmentation& segmentation,
                            const std::vector<SegmentFeatureVector>& sfvs, const cv::Mat& depth,
                            const Intrinsics& intrinsics,
                            const std::optional<Eigen::Isometry3d>& current_from_previous,
                            TrackedFrame& out) {
  check(segmentation, sfvs);
  if (depth.type() != CV_32F || depth.size() != segmentation.labels.size()) {
    throw Error("tracker", "depth must be a CV_32F image the size of the segment labels");
  }
  const bool move = has_points_ && current_from_previous && intrinsics_ == intrinsics;
  if (move) {
    moveParticles(segmentation, depth, *current_from_previous);
  } else {
    placeInCells(segmentation.labels, segmentation.count());
    moved_ = 0;
  }
  intrinsics_ = intrinsics;
  rememberPoints(depth, intrinsics);
  // The remembered SFVs' centroids and normals in this camera frame (identity without motion).
  const Eigen::Isometry3f step =
      move ? current_from_previous->cast<float>() : Eigen::Isometry3f::Identity();
  for (std::size_t slot = 0; slot < frames_.size(); ++slot) {
    if (frame_numbers_[slot] < 0) continue;
    current_from_slot_[slot] = step * current_from_slot_[slot];
    const Eigen::Matrix3f r = current_from_slot_[slot].rotation();
    const Eigen::Vector3f t = current_from_slot_[slot].translation();
    detail::assignGrowing(compensated_[slot], frames_[slot].begin(), frames_[slot].end());
    for (SegmentFeatureVector& f : compensated_[slot]) {
      f.centroid = r * f.centroid + t;
      f.normal = r * f.normal;
    }
  }
  vote(segmentation, sfvs, compensated_, out);
  current_from_slot_[static_cast<std::size_t>((frame_ - 1) % params_.history)].setIdentity();
}

void ParticleTracker::vote(const Segmentation& segmentation,
                           const std::vector<SegmentFeatureVector>& sfvs,
                           const std::vector<std::vector<SegmentFeatureVector>>& remembered,
                           TrackedFrame& out) {
  const int history = params_.history;
  const auto segments = static_cast<std::size_t>(segmentation.count());
  const std::size_t particles = segment_of_.size();

  // 2. Group the particles by segment (counting sort).
  detail::assignGrowing(segment_start_, segments + 1, 0);
  for (std::size_t p = 0; p < particles; ++p) {
    if (segment_of_[p] >= 0) ++segment_start_[static_cast<std::size_t>(segment_of_[p]) + 1];
  }
  for (std::size_t s = 0; s < segments; ++s) segment_start_[s + 1] += segment_start_[s];
  {
    // Reuse best_id_ as the fill cursor before it holds IDs.
    detail::assignGrowing(best_id_, segment_start_.begin(), segment_start_.end() - 1);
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
    detail::assignGrowing(memo_[static_cast<std::size_t>(j)],
                          frames_[static_cast<std::size_t>(j)].size(), Memo{-1, 0.0f});
  }
  detail::assignGrowing(best_id_, segments, 0);
  detail::assignGrowing(normalised_vote_, segments, 0.0);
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
              pairScore(remembered[slot][static_cast<std::size_t>(e.segment)], sfvs[s], params_));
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
  detail::assignGrowing(taken_, table, 0);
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

  detail::assignGrowing(frames_[now], sfvs.begin(), sfvs.end());
  frame_numbers_[now] = frame_;
  ++frame_;
}

}  // namespace segcat
