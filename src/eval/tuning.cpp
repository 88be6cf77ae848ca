// Parameter tuning by grid search on labelled frames (docs/segmentation.md, "Tuning").
#include "segcat/eval_segmentation.hpp"

namespace segcat::eval {
namespace {

// Keeps the best candidate; ties keep the earlier one (grids are listed simplest first).
void consider(TuningResult& result, const nlohmann::json& candidate, double score) {
  ++result.candidates;
  if (result.candidates == 1 || score > result.best_score + 1e-12) {
    result.best = candidate;
    result.best_score = score;
  }
}

}  // namespace

MethodQuality segmenterQuality(const std::vector<LabelledFrame>& frames,
                               const SegmenterParams& params, const std::string& method) {
  Segmenter segmenter(params);
  Segmentation segmentation;
  MethodQuality q = measureQuality(frames, [&](const RgbdFrame& frame, cv::Mat& labels) {
    segmenter.segment(frame, segmentation);
    labels = segmentation.labels;
  });
  q.method = method;
  q.params = nlohmann::json(params).dump();
  return q;
}

TuningResult tuneSegmenter(const std::vector<LabelledFrame>& frames, const std::string& rule,
                           const SegmenterParams& base) {
  TuningResult result;
  const std::vector<float> thesis_T = {0.01f, 0.02f, 0.03f, 0.05f, 0.08f, 0.12f};
  const std::vector<float> thesis_k = {0.003f, 0.01f, 0.03f, 0.1f, 0.3f};
  const std::vector<float> original_k = {0.1f, 0.3f,  1.0f,  2.0f,  4.0f,
                                         8.0f, 16.0f, 32.0f, 64.0f, 128.0f};
  const std::vector<float> joining_A = {0.0f, 0.02f, 0.04f, 0.06f, 0.09f, 0.13f};
  for (const std::string r : {"thesis", "felzenszwalb"}) {
    if (!rule.empty() && rule != r) continue;
    const bool thesis = r == "thesis";
    for (float T : thesis ? thesis_T : std::vector<float>{base.T}) {
      for (float k : thesis ? thesis_k : original_k) {
        for (float A : joining_A) {
          for (float adaptive : {0.0f, 0.01f, 0.02f, 0.04f, 0.08f}) {  // 0 = fixed 5 cm threshold
            SegmenterParams p = base;
            p.rule = r;
            p.T = T;
            p.k = k;
            p.A = A;
            p.depth_adaptive = adaptive > 0.0f;
            if (adaptive > 0.0f) p.depth_noise_coeff = adaptive;
            const MethodQuality q = segmenterQuality(frames, p, "");
            consider(result, nlohmann::json(p), q.objects.mean_best_iou);
          }
        }
      }
    }
  }
  return result;
}

TuningResult tuneOpencvGraph(const std::vector<LabelledFrame>& frames, bool with_depth) {
  TuningResult result;
  const std::vector<double> depth_scales =
      with_depth ? std::vector<double>{100.0, 300.0, 1000.0} : std::vector<double>{0.0};
  for (double depth_scale : depth_scales) {
    for (double sigma : {0.5, 0.8}) {
      for (float k : {100.0f, 300.0f, 1000.0f, 3000.0f}) {
        for (int min_size : {50, 200, 1000}) {
          OpencvGraphParams p{sigma, k, min_size, depth_scale};
          const MethodQuality q = measureQuality(frames, [&p](const RgbdFrame& f, cv::Mat& labels) {
            opencvGraphSegment(f, p, labels);
          });
          consider(result, nlohmann::json(p), q.objects.mean_best_iou);
        }
      }
    }
  }
  return result;
}

TuningResult tunePclOrganized(const std::vector<LabelledFrame>& frames,
                              const std::string& comparator) {
  TuningResult result;
  std::vector<PclOrganizedParams> grid;
  if (comparator == "euclidean") {
    for (bool dependent : {false, true}) {
      for (float d : {0.005f, 0.01f, 0.02f, 0.04f}) {
        PclOrganizedParams p;
        p.comparator = comparator;
        p.depth_dependent = dependent;
        p.distance_threshold = d;
        grid.push_back(p);
      }
    }
  } else {
    for (float angle : {0.05f, 0.1f, 0.2f}) {
      for (float d : {0.01f, 0.02f}) {
        for (float color : {20.0f, 40.0f, 80.0f}) {
          PclOrganizedParams p;
          p.comparator = comparator;
          p.depth_dependent = false;
          p.angular_threshold = angle;
          p.distance_threshold = d;
          p.color_threshold = color;
          grid.push_back(p);
        }
      }
    }
  }
  for (const PclOrganizedParams& p : grid) {
    PclOrganizedSegmenter segmenter(p);
    const MethodQuality q = measureQuality(
        frames,
        [&segmenter](const RgbdFrame& f, cv::Mat& labels) { segmenter.segment(f, labels); });
    consider(result, nlohmann::json(p), q.objects.mean_best_iou);
  }
  return result;
}

}  // namespace segcat::eval
