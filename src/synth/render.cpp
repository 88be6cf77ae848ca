// The renderer: exact analytic ray casting of boxes, cylinders and rectangles, one ray through each
// pixel centre, culled by each part's projected bounding box (docs/synth.md), then shading and the
// Kinect-like sensor model.
#include "random.hpp"
#include "segcat/synth.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace segcat::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kNear = 0.01;  // m: nothing closer than this is hit
constexpr double kInf = std::numeric_limits<double>::infinity();

struct PreparedPart {
  Primitive primitive = Primitive::box;
  Eigen::Vector3d half = Eigen::Vector3d::Zero();  // half extents (cylinder: r, r, h/2)
  Eigen::Matrix3d part_from_world_r;
  Eigen::Vector3d part_from_world_t;
  Eigen::Matrix3d world_from_part_r;
  std::array<Eigen::Vector3d, 8> corners;  // world
  std::array<float, 3> albedo{};           // linear RGB
  Texture texture = Texture::none;
  bool dark = false, shiny = false;
  std::uint16_t part_id = 0, instance_id = 0;
  std::uint8_t category = 0;
  std::uint64_t salt = 0;
};

// Per frame: the ray of pixel (u, v) in part coordinates is origin + t·(c0·xn[u] + c1·yn[v] + c2),
// t being the camera depth z.
struct PartView {
  Eigen::Vector3d origin, c0, c1, c2;
};

double hitBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& h,
              double t_max) {
  double t0 = -kInf, t1 = t_max;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-15) {
      if (std::abs(o[i]) > h[i]) return kInf;
      continue;
    }
    const double inv = 1.0 / d[i];
    double ta = (-h[i] - o[i]) * inv, tb = (h[i] - o[i]) * inv;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return kInf;
  }
  return t0 > kNear ? t0 : kInf;  // from inside a box nothing is seen (back faces are culled)
}

double hitCylinder(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& h,
                   double t_max) {
  const double r2 = h.x() * h.x();
  double best = t_max;
  bool hit = false;
  const double a = d.x() * d.x() + d.y() * d.y();
  const double c = o.x() * o.x() + o.y() * o.y() - r2;
  if (a > 1e-18 && c > 0) {
    const double b = o.x() * d.x() + o.y() * d.y();
    const double disc = b * b - a * c;
    if (disc >= 0) {
      const double t = (-b - std::sqrt(disc)) / a;
      if (t > kNear && t < best && std::abs(o.z() + t * d.z()) <= h.z()) {
        best = t;
        hit = true;
      }
    }
  }
  if (std::abs(d.z()) > 1e-15) {
    for (double s : {-1.0, 1.0}) {
      const double t = (s * h.z() - o.z()) / d.z();
      if (t > kNear && t < best) {
        const double x = o.x() + t * d.x(), y = o.y() + t * d.y();
        if (x * x + y * y <= r2) {
          best = t;
          hit = true;
        }
      }
    }
  }
  return hit ? best : kInf;
}

double hitPlane(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& h,
                double t_max) {
  if (std::abs(d.z()) < 1e-15) return kInf;
  const double t = -o.z() / d.z();
  if (!(t > kNear && t < t_max)) return kInf;
  if (std::abs(o.x() + t * d.x()) > h.x() || std::abs(o.y() + t * d.y()) > h.y()) return kInf;
  return t;
}

float srgbToLinear(std::uint8_t c) {
  return static_cast<float>(std::pow(c / 255.0, 2.2));
}

// Albedo multiplier (linear) of a texture at face coordinates (a, b) in metres from the face
// centre; (ha, hb) are the face's half extents.
Eigen::Vector3f textureAt(Texture texture, double a, double b, double ha, double hb,
                          std::uint64_t salt) {
  using detail::latticeHash;
  using detail::valueNoise;
  switch (texture) {
    case Texture::none:
      return Eigen::Vector3f::Ones();
    case Texture::wood: {
      const bool along_a = ha >= hb;
      const double along = along_a ? a : b, across = along_a ? b : a;
      const double grain =
          std::sin(across * 90.0 + 2.5 * valueNoise(along * 3.0, across * 12.0, salt));
      return Eigen::Vector3f::Constant(static_cast<float>(0.86 + 0.1 * grain));
    }
    case Texture::tiles: {
      constexpr double kTile = 0.5, kGrout = 0.006;
      const double ua = a + 1000.0, ub = b + 1000.0;  // positive for fmod/floor
      if (std::fmod(ua, kTile) < kGrout || std::fmod(ub, kTile) < kGrout) {
        return Eigen::Vector3f::Constant(0.55f);
      }
      const double v = latticeHash(static_cast<std::int64_t>(ua / kTile),
                                   static_cast<std::int64_t>(ub / kTile), salt);
      return Eigen::Vector3f::Constant(static_cast<float>(0.92 + 0.14 * v));
    }
    case Texture::carpet: {
      const double v = latticeHash(static_cast<std::int64_t>(std::floor(a / 0.01)),
                                   static_cast<std::int64_t>(std::floor(b / 0.01)), salt);
      return Eigen::Vector3f::Constant(static_cast<float>(0.84 + 0.3 * v));
    }
    case Texture::speckle:
      return Eigen::Vector3f::Constant(
          static_cast<float>(0.95 + 0.1 * valueNoise(a / 0.05, b / 0.05, salt)));
    case Texture::text: {
      // Lines of "words" from the top left with 2.2 cm margins; a paragraph every 7 lines.
      constexpr double kMargin = 0.022, kPitch = 0.0085, kInk = 0.0038;
      const double x = a + ha, y = hb - b;  // from the top-left corner
      if (x < kMargin || x > 2 * ha - kMargin || y < kMargin || y > 2 * hb - kMargin) {
        return Eigen::Vector3f::Ones();
      }
      const double yy = y - kMargin;
      const auto line = static_cast<std::int64_t>(yy / kPitch);
      if (line % 7 == 6 || yy - line * kPitch > kInk) return Eigen::Vector3f::Ones();
      const double xx = x - kMargin, width = 2 * ha - 2 * kMargin;
      const double end = line % 7 == 5 ? width * (0.3 + 0.5 * latticeHash(line, 7, salt)) : width;
      if (xx > end) return Eigen::Vector3f::Ones();
      const auto word = static_cast<std::int64_t>(xx / 0.016);
      if (latticeHash(line, word, salt) < 0.18) return Eigen::Vector3f::Ones();
      return Eigen::Vector3f::Constant(line == 0 ? 0.05f : 0.12f);
    }
    case Texture::poster: {
      const double x = a + ha, y = hb - b;
      constexpr double kBorder = 0.03;
      if (x < kBorder || x > 2 * ha - kBorder || y < kBorder || y > 2 * hb - kBorder) {
        return Eigen::Vector3f::Constant(1.15f);
      }
      const auto ca = static_cast<std::int64_t>(x / (ha * 0.5 + 0.02));
      const auto cb = static_cast<std::int64_t>(y / (hb * 0.35 + 0.02));
      const double h1 = latticeHash(ca, cb, salt), h2 = latticeHash(ca, cb, salt + 1),
                   h3 = latticeHash(ca, cb, salt + 2);
      return {static_cast<float>(0.2 + 1.3 * h1), static_cast<float>(0.2 + 1.3 * h2),
              static_cast<float>(0.2 + 1.3 * h3)};
    }
  }
  return Eigen::Vector3f::Ones();
}

}  // namespace

struct Renderer::Impl {
  SynthParams params;
  Intrinsics k;
  std::uint32_t seed = 0;
  std::vector<PreparedPart> parts;
  std::vector<PointLight> lights;
  double ambient = 0.35;
  detail::GaussianTable gauss;
  std::array<double, 3> exposure_freq{}, exposure_phase{};
  std::array<std::uint8_t, 4096> linear_to_srgb{};
  // Buffers reused between frames.
  std::vector<double> xn, yn;
  std::vector<PartView> views;
  cv::Mat zbuf;                   // CV_32F ideal depth
  cv::Mat idbuf;                  // CV_32S part index + 1
  std::vector<float> shadow_row;  // projector columns of one row

  void prepare(const Scene& scene);
  void geometry(const Eigen::Isometry3d& world_from_camera);
  void shade(const Eigen::Isometry3d& world_from_camera, int frame_index, RgbdFrame& frame);
  void projectorShadows(cv::Mat& depth);
};

void Renderer::Impl::prepare(const Scene& scene) {
  for (const SceneObject& o : scene.objects) {
    for (const Part& p : o.parts) {
      PreparedPart q;
      q.primitive = p.primitive;
      q.half = 0.5 * p.size;
      if (p.primitive == Primitive::cylinder) q.half.y() = q.half.x();
      if (p.primitive == Primitive::plane) q.half.z() = 0;
      const Eigen::Isometry3d world_from_part = o.world_from_object * p.object_from_part;
      const Eigen::Isometry3d part_from_world = world_from_part.inverse();
      q.part_from_world_r = part_from_world.linear();
      q.part_from_world_t = part_from_world.translation();
      q.world_from_part_r = world_from_part.linear();
      for (int c = 0; c < 8; ++c) {
        q.corners[static_cast<std::size_t>(c)] =
            world_from_part * Eigen::Vector3d((c & 1) ? q.half.x() : -q.half.x(),
                                              (c & 2) ? q.half.y() : -q.half.y(),
                                              (c & 4) ? q.half.z() : -q.half.z());
      }
      for (std::size_t c = 0; c < 3; ++c) q.albedo[c] = srgbToLinear(p.rgb[c]);
      q.texture = p.texture;
      q.dark = p.dark;
      q.shiny = p.shiny;
      q.part_id = static_cast<std::uint16_t>(p.part_id);
      q.instance_id = static_cast<std::uint16_t>(o.instance_id);
      q.category = static_cast<std::uint8_t>(o.category);
      q.salt = detail::mix64(static_cast<std::uint64_t>(p.part_id) * 7919u + scene.seed);
      parts.push_back(q);
    }
  }
  lights = scene.lights;
  ambient = scene.ambient;
}

void Renderer::Impl::geometry(const Eigen::Isometry3d& world_from_camera) {
  const int w = k.width, h = k.height;
  zbuf.setTo(std::numeric_limits<float>::infinity());
  idbuf.setTo(0);
  const Eigen::Isometry3d camera_from_world = world_from_camera.inverse();
  const Eigen::Matrix3d r_wc = world_from_camera.linear();
  const Eigen::Vector3d eye = world_from_camera.translation();
  views.resize(parts.size());
  for (std::size_t pi = 0; pi < parts.size(); ++pi) {
    const PreparedPart& part = parts[pi];
    PartView& view = views[pi];
    const Eigen::Matrix3d m = part.part_from_world_r * r_wc;
    view.origin = part.part_from_world_r * eye + part.part_from_world_t;
    view.c0 = m.col(0);
    view.c1 = m.col(1);
    view.c2 = m.col(2);
    // Screen bounds: the part's box clipped to z >= near, projected.
    std::array<Eigen::Vector3d, 8> c;
    for (std::size_t i = 0; i < 8; ++i) c[i] = camera_from_world * part.corners[i];
    double u_lo = kInf, u_hi = -kInf, v_lo = kInf, v_hi = -kInf;
    auto include = [&](const Eigen::Vector3d& p) {
      const double u = k.fx * p.x() / p.z() + k.cx, v = k.fy * p.y() / p.z() + k.cy;
      u_lo = std::min(u_lo, u);
      u_hi = std::max(u_hi, u);
      v_lo = std::min(v_lo, v);
      v_hi = std::max(v_hi, v);
    };
    constexpr double kClip = kNear * 0.5;
    for (std::size_t i = 0; i < 8; ++i) {
      if (c[i].z() >= kClip) include(c[i]);
      for (std::size_t bit : {1u, 2u, 4u}) {  // the 12 edges, each once
        const std::size_t j = i | bit;
        if (j == i) continue;
        const bool in_i = c[i].z() >= kClip, in_j = c[j].z() >= kClip;
        if (in_i != in_j) {
          const double s = (kClip - c[i].z()) / (c[j].z() - c[i].z());
          Eigen::Vector3d p = c[i] + s * (c[j] - c[i]);
          p.z() = kClip;
          include(p);
        }
      }
    }
    if (!(u_lo <= u_hi)) continue;  // entirely behind the camera
    const int u0 = std::max(0, static_cast<int>(std::floor(u_lo)) - 1);
    const int u1 = std::min(w - 1, static_cast<int>(std::ceil(u_hi)) + 1);
    const int v0 = std::max(0, static_cast<int>(std::floor(v_lo)) - 1);
    const int v1 = std::min(h - 1, static_cast<int>(std::ceil(v_hi)) + 1);
    if (u0 > u1 || v0 > v1) continue;
    const auto id = static_cast<std::int32_t>(pi + 1);
    for (int v = v0; v <= v1; ++v) {
      float* zrow = zbuf.ptr<float>(v);
      std::int32_t* idrow = idbuf.ptr<std::int32_t>(v);
      const Eigen::Vector3d base = view.c1 * yn[static_cast<std::size_t>(v)] + view.c2;
      for (int u = u0; u <= u1; ++u) {
        const Eigen::Vector3d d = base + view.c0 * xn[static_cast<std::size_t>(u)];
        const double current = zrow[u];
        double t = kInf;
        switch (part.primitive) {
          case Primitive::box:
            t = hitBox(view.origin, d, part.half, current);
            break;
          case Primitive::cylinder:
            t = hitCylinder(view.origin, d, part.half, current);
            break;
          case Primitive::plane:
            t = hitPlane(view.origin, d, part.half, current);
            break;
        }
        if (t < current) {
          zrow[u] = static_cast<float>(t);
          idrow[u] = id;
        }
      }
    }
  }
}

void Renderer::Impl::shade(const Eigen::Isometry3d& world_from_camera, int frame_index,
                           RgbdFrame& frame) {
  const SensorParams& sp = params.sensor;
  const bool sensor = sp.enabled;
  const int w = k.width, h = k.height;
  const Eigen::Matrix3d r_wc = world_from_camera.linear();
  const Eigen::Vector3d eye = world_from_camera.translation();
  const double t_seconds = frame_index / params.path.fps;
  double gain = 1.0;
  if (sensor && sp.exposure_change) {
    double s = 0;
    for (std::size_t i = 0; i < 3; ++i)
      s += std::sin(exposure_freq[i] * t_seconds + exposure_phase[i]);
    gain = std::exp(sp.exposure_sigma * s * std::sqrt(2.0 / 3.0));  // unit-variance sum
  }
  const std::uint64_t frame_key = detail::mix64((static_cast<std::uint64_t>(seed) << 32) ^
                                                static_cast<std::uint32_t>(frame_index));
  const double cos_grazing = std::cos(sp.max_incidence_deg * kPi / 180.0);
  const double cos_mirror = std::cos(sp.shiny_mirror_deg * kPi / 180.0);
  const double fb = sp.disparity_focal * sp.disparity_baseline;
  constexpr double kExposureScale = 0.9;  // keeps white paper under a light below clipping
  const double light_range2 = 7.0 * 7.0;  // m²: lights farther than 7 m are windowed to zero
  for (int v = 0; v < h; ++v) {
    const std::int32_t* idrow = idbuf.ptr<std::int32_t>(v);
    const float* zrow = zbuf.ptr<float>(v);
    cv::Vec3b* crow = frame.color.ptr<cv::Vec3b>(v);
    float* drow = frame.depth.ptr<float>(v);
    const double y = yn[static_cast<std::size_t>(v)];
    for (int u = 0; u < w; ++u) {
      const std::int32_t id = idrow[u];
      if (id == 0) {
        crow[u] = cv::Vec3b(0, 0, 0);
        drow[u] = 0.0f;
        continue;
      }
      const std::size_t pi = static_cast<std::size_t>(id - 1);
      const PreparedPart& part = parts[pi];
      const PartView& view = views[pi];
      const double z = zrow[u];
      const double x = xn[static_cast<std::size_t>(u)];
      const Eigen::Vector3d d_cam(x, y, 1.0);
      const Eigen::Vector3d p = view.origin + z * (view.c0 * x + view.c1 * y + view.c2);
      // Local normal and face coordinates.
      Eigen::Vector3d n_local = Eigen::Vector3d::Zero();
      double fa = 0, fb_ = 0, ha = 0, hb = 0;
      switch (part.primitive) {
        case Primitive::box: {
          const Eigen::Vector3d r = p.cwiseAbs().cwiseQuotient(part.half.cwiseMax(1e-9));
          int axis = 0;
          if (r.y() > r[axis]) axis = 1;
          if (r.z() > r[axis]) axis = 2;
          n_local[axis] = p[axis] >= 0 ? 1.0 : -1.0;
          const int ia = axis == 0 ? 1 : 0, ib = axis == 2 ? 1 : 2;
          fa = p[ia];
          fb_ = p[ib];
          ha = part.half[ia];
          hb = part.half[ib];
          break;
        }
        case Primitive::cylinder: {
          if (std::abs(std::abs(p.z()) - part.half.z()) < 1e-7 * (1 + z)) {
            n_local.z() = p.z() >= 0 ? 1.0 : -1.0;
            fa = p.x();
            fb_ = p.y();
          } else {
            n_local = Eigen::Vector3d(p.x(), p.y(), 0).normalized();
            fa = std::atan2(p.y(), p.x()) * part.half.x();
            fb_ = p.z();
          }
          ha = part.half.x();
          hb = part.half.z();
          break;
        }
        case Primitive::plane:
          n_local.z() = 1.0;
          fa = p.x();
          fb_ = p.y();
          ha = part.half.x();
          hb = part.half.y();
          break;
      }
      Eigen::Vector3d n = part.world_from_part_r * n_local;
      const Eigen::Vector3d d_world = r_wc * d_cam;
      const double d_norm = d_world.norm();
      double cos_inc = -n.dot(d_world) / d_norm;
      if (cos_inc < 0) {  // planes are two-sided
        n = -n;
        cos_inc = -cos_inc;
      }
      // Colour.
      const Eigen::Vector3f tex = textureAt(part.texture, fa, fb_, ha, hb, part.salt);
      Eigen::Vector3f rgb(part.albedo[0] * tex[0], part.albedo[1] * tex[1],
                          part.albedo[2] * tex[2]);
      if (params.shading) {
        const Eigen::Vector3d pw = eye + z * d_world;
        const Eigen::Vector3d to_eye = -d_world / d_norm;
        double irradiance = ambient, specular = 0;
        for (const PointLight& light : lights) {
          const Eigen::Vector3d l = light.position - pw;
          const double dist2 = l.squaredNorm();
          if (dist2 >= light_range2) continue;
          const double ndotl_raw = n.dot(l);
          if (ndotl_raw <= 0) continue;
          const double dist = std::sqrt(dist2);
          const double window = (1 - dist2 / light_range2) * (1 - dist2 / light_range2);
          const double falloff =
              light.intensity * window / (1 + dist2 / (light.falloff * light.falloff));
          irradiance += falloff * ndotl_raw / dist;
          if (part.shiny) {
            const Eigen::Vector3d half_vec = (l / dist + to_eye).normalized();
            const double nh = std::max(0.0, n.dot(half_vec));
            const double nh2 = nh * nh, nh4 = nh2 * nh2, nh8 = nh4 * nh4, nh16 = nh8 * nh8;
            specular += 0.5 * falloff * nh16 * nh16;
          }
        }
        const float scale = static_cast<float>(irradiance * gain * kExposureScale);
        rgb = rgb * scale + Eigen::Vector3f::Constant(static_cast<float>(specular * gain));
      }
      std::uint64_t bits = detail::mix64(
          frame_key ^ (static_cast<std::uint64_t>(v * w + u) * 0xD1B54A32D192ED03ull));
      cv::Vec3b out;
      for (int c = 0; c < 3; ++c) {
        const float lin = std::clamp(rgb[c], 0.0f, 1.0f);
        double value = linear_to_srgb[static_cast<std::size_t>(lin * 4095.0f + 0.5f)];
        if (sensor && sp.colour_noise) {
          const double sigma =
              std::sqrt(sp.colour_read_sigma * sp.colour_read_sigma + sp.colour_shot_gain * value);
          value += sigma * gauss[bits >> (16 * c)];
        }
        out[2 - c] = static_cast<std::uint8_t>(std::clamp(std::lround(value), 0L, 255L));  // BGR
      }
      crow[u] = out;
      // Depth.
      double depth = z;
      if (sensor) {
        const std::uint64_t bits2 = detail::mix64(bits ^ 0x5851F42D4C957F2Dull);
        const double r1 = static_cast<double>(bits2 & 0xFFFF) / 65536.0;
        bool valid = true;
        if (sp.range_limits && (z < sp.min_range || z > sp.max_range)) valid = false;
        if (sp.grazing_dropout && cos_inc < cos_grazing) valid = false;
        if (valid && sp.material_dropout && (part.dark || part.shiny)) {
          const double blob = detail::valueNoise(fa / 0.025, fb_ / 0.025, part.salt);
          const double mix = 0.6 * blob + 0.4 * r1;
          if (part.dark && mix < sp.dark_dropout) valid = false;
          if (part.shiny && (mix < sp.shiny_dropout || cos_inc > cos_mirror)) valid = false;
        }
        if (valid && sp.depth_noise) {
          const double theta = std::min(std::acos(std::min(1.0, cos_inc)), 85.0 * kPi / 180.0);
          const double g = kPi / 2 - theta;
          const double sigma = sp.noise_a + sp.noise_b * (z - sp.noise_z0) * (z - sp.noise_z0) +
                               sp.noise_angle * theta * theta / (g * g) / std::sqrt(z);
          depth += sigma * gauss[bits2 >> 16];
        }
        if (valid && sp.quantisation && depth > 0) {
          const double disparity = fb / depth;
          const double q = std::round(disparity / sp.disparity_step) * sp.disparity_step;
          if (q > 0) {
            depth = fb / q;
          } else {
            valid = false;
          }
        }
        // The range limits hold for the measured depth too (the sensor reports nothing beyond).
        if (sp.range_limits && (depth < sp.min_range || depth > sp.max_range)) valid = false;
        if (!valid || !(depth > 0)) depth = 0;
      }
      drow[u] = static_cast<float>(depth);
    }
  }
  if (sensor && sp.projector_shadow) projectorShadows(frame.depth);
}

// A pixel is in the projector's shadow when a surface point to its right (towards the projector)
// maps to a projector column left of its own: the pattern ray to it is blocked (docs/synth.md).
void Renderer::Impl::projectorShadows(cv::Mat& depth) {
  const double shift = k.fx * params.sensor.projector_offset;
  for (int v = 0; v < k.height; ++v) {
    const float* zrow = zbuf.ptr<float>(v);
    const std::int32_t* idrow = idbuf.ptr<std::int32_t>(v);
    float* drow = depth.ptr<float>(v);
    double min_column = kInf;
    for (int u = k.width - 1; u >= 0; --u) {
      if (idrow[u] == 0) continue;
      const double column = u - shift / zrow[u];
      if (column > min_column + 1e-6) {
        drow[u] = 0.0f;
      } else {
        min_column = column;
      }
    }
  }
}

Renderer::Renderer(const Scene& scene, const SynthParams& params, std::uint32_t seed)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.params = params;
  m.k = params.intrinsics();
  m.seed = seed;
  if (m.k.width <= 0 || m.k.height <= 0 || m.k.width > 8192 || m.k.height > 8192) {
    throw Error("synth", "image size must be 1..8192 pixels per side");
  }
  if (!(m.k.fx > 0 && m.k.fy > 0)) throw Error("synth", "focal lengths must be positive");
  if (!(params.path.fps > 0)) throw Error("synth", "path.fps must be positive");
  m.prepare(scene);
  m.xn.resize(static_cast<std::size_t>(m.k.width));
  m.yn.resize(static_cast<std::size_t>(m.k.height));
  for (int u = 0; u < m.k.width; ++u) m.xn[static_cast<std::size_t>(u)] = (u - m.k.cx) / m.k.fx;
  for (int v = 0; v < m.k.height; ++v) m.yn[static_cast<std::size_t>(v)] = (v - m.k.cy) / m.k.fy;
  m.zbuf.create(m.k.height, m.k.width, CV_32F);
  m.idbuf.create(m.k.height, m.k.width, CV_32S);
  for (std::size_t i = 0; i < m.linear_to_srgb.size(); ++i) {
    m.linear_to_srgb[i] =
        static_cast<std::uint8_t>(std::lround(255.0 * std::pow(i / 4095.0, 1.0 / 2.2)));
  }
  detail::Rng rng(seed ^ 0x85EBCA6Bu);
  const double period = std::max(0.1, params.sensor.exposure_period);
  static constexpr std::array<double, 3> kScale = {1.0, 0.5, 2.0};
  for (std::size_t i = 0; i < 3; ++i) {
    m.exposure_freq[i] = 2 * kPi / (period * kScale[i] * rng.uniform(0.8, 1.25));
    m.exposure_phase[i] = rng.uniform(0, 2 * kPi);
  }
}

Renderer::~Renderer() = default;

const Intrinsics& Renderer::intrinsics() const {
  return impl_->k;
}

void Renderer::render(const Eigen::Isometry3d& world_from_camera, int frame_index, RgbdFrame& frame,
                      FrameTruth& truth) {
  Impl& m = *impl_;
  const int w = m.k.width, h = m.k.height;
  frame.color.create(h, w, CV_8UC3);
  frame.depth.create(h, w, CV_32F);
  truth.instances.create(h, w, CV_16U);
  truth.categories.create(h, w, CV_8U);
  truth.parts.create(h, w, CV_16U);
  truth.ideal_depth.create(h, w, CV_32F);
  m.geometry(world_from_camera);
  m.shade(world_from_camera, frame_index, frame);
  for (int v = 0; v < h; ++v) {
    const std::int32_t* idrow = m.idbuf.ptr<std::int32_t>(v);
    const float* zrow = m.zbuf.ptr<float>(v);
    auto* inst = truth.instances.ptr<std::uint16_t>(v);
    auto* cat = truth.categories.ptr<std::uint8_t>(v);
    auto* part = truth.parts.ptr<std::uint16_t>(v);
    float* ideal = truth.ideal_depth.ptr<float>(v);
    for (int u = 0; u < w; ++u) {
      const std::int32_t id = idrow[u];
      if (id == 0) {
        inst[u] = 0;
        cat[u] = 0;
        part[u] = 0;
        ideal[u] = 0;
        continue;
      }
      const PreparedPart& p = m.parts[static_cast<std::size_t>(id - 1)];
      inst[u] = p.instance_id;
      cat[u] = p.category;
      part[u] = p.part_id;
      ideal[u] = zrow[u];
    }
  }
  frame.intrinsics = m.k;
  frame.timestamp = frame_index / m.params.path.fps;
  frame.world_from_camera = world_from_camera;
  frame.gravity = WorldGravity{};  // the scene's world: z up, the floor at z = 0
  frame.index = frame_index;
  char name[32];
  std::snprintf(name, sizeof name, "%06d", frame_index);
  frame.name = name;
}

}  // namespace segcat::synth
