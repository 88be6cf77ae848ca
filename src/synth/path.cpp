// Camera paths: a robot driving the route at human height with a slow pan/tilt, a hand-held
// camera wandering along it, an orbit, and a static camera.
#include "random.hpp"
#include "segcat/synth.hpp"

#include <cmath>

namespace segcat::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// A smooth random signal of unit variance: three sinusoids of random phase around one period.
struct Wander {
  std::array<double, 3> freq{}, phase{};
  Wander(detail::Rng& rng, double period) {
    static constexpr std::array<double, 3> kScale = {1.0, 0.55, 0.3};
    for (std::size_t i = 0; i < 3; ++i) {
      freq[i] = 2 * kPi / (period * kScale[i] * rng.uniform(0.8, 1.25));
      phase[i] = rng.uniform(0, 2 * kPi);
    }
  }
  double operator()(double t) const {
    // Amplitudes 1, 0.6, 0.3 normalised to unit variance (Σa²/2 = 1).
    static constexpr double kNorm = 1.0 / 0.8455767262643882;  // sqrt((1 + 0.36 + 0.09) / 2)
    return kNorm * (std::sin(freq[0] * t + phase[0]) + 0.6 * std::sin(freq[1] * t + phase[1]) +
                    0.3 * std::sin(freq[2] * t + phase[2]));
  }
};

// A polyline with arc-length lookup.
struct Route {
  std::vector<Eigen::Vector2d> points;
  std::vector<double> cumulative;
  explicit Route(const std::vector<Eigen::Vector2d>& pts) : points(pts) {
    cumulative.push_back(0);
    for (std::size_t i = 1; i < points.size(); ++i) {
      cumulative.push_back(cumulative.back() + (points[i] - points[i - 1]).norm());
    }
  }
  double length() const { return cumulative.back(); }
  Eigen::Vector2d at(double s) const {
    s = std::clamp(s, 0.0, length());
    std::size_t i = 1;
    while (i + 1 < points.size() && cumulative[i] < s) ++i;
    const double seg = cumulative[i] - cumulative[i - 1];
    const double a = seg > 0 ? (s - cumulative[i - 1]) / seg : 0.0;
    return points[i - 1] + a * (points[i] - points[i - 1]);
  }
  // Driving direction at s, smoothed over ±0.6 m so corners are turned, not snapped.
  double heading(double s) const {
    const Eigen::Vector2d d = at(std::min(s + 0.6, length())) - at(std::max(s - 0.6, 0.0));
    return std::atan2(d.y(), d.x());
  }
};

// Position and heading on a route driven back and forth at `speed`, turning on the spot at the
// ends (at 60°/s).
void drive(const Route& route, double speed, double t, Eigen::Vector2d& position, double& heading) {
  const double drive_time = route.length() / speed;
  const double turn_time = kPi / (60 * kDeg);
  const double cycle = 2 * (drive_time + turn_time);
  double u = std::fmod(t, cycle);
  if (u < drive_time) {
    position = route.at(u * speed);
    heading = route.heading(u * speed);
    return;
  }
  u -= drive_time;
  if (u < turn_time) {
    position = route.at(route.length());
    heading = route.heading(route.length()) + kPi * u / turn_time;
    return;
  }
  u -= turn_time;
  if (u < drive_time) {
    const double s = route.length() - u * speed;
    position = route.at(s);
    heading = route.heading(s) + kPi;
    return;
  }
  u -= drive_time;
  position = route.at(0);
  heading = route.heading(0) + kPi + kPi * u / turn_time;
}

Eigen::Isometry3d cameraFrom(const Eigen::Vector3d& eye, double yaw, double pitch, double roll) {
  const Eigen::Vector3d forward(std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch),
                                std::sin(pitch));
  Eigen::Isometry3d pose = lookAt(eye, eye + forward);
  if (roll != 0) pose.rotate(Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()));
  return pose;
}

}  // namespace

PathKind pathKindFromName(const std::string& name) {
  if (name == "robot") return PathKind::robot;
  if (name == "handheld") return PathKind::handheld;
  if (name == "orbit") return PathKind::orbit;
  if (name == "static") return PathKind::still;
  throw Error("--path " + name, "unknown camera path (known: robot, handheld, orbit, static)");
}

const char* pathKindName(PathKind kind) {
  switch (kind) {
    case PathKind::robot:
      return "robot";
    case PathKind::handheld:
      return "handheld";
    case PathKind::orbit:
      return "orbit";
    case PathKind::still:
      return "static";
  }
  return "robot";
}

Eigen::Isometry3d lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-9) x = Eigen::Vector3d::UnitX();  // looking straight up or down
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);  // image down
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear().col(0) = x;
  pose.linear().col(1) = y;
  pose.linear().col(2) = z;
  pose.translation() = eye;
  return pose;
}

std::vector<Eigen::Isometry3d> makeCameraPath(const Scene& scene, PathKind kind, int frames,
                                              std::uint32_t seed, const PathParams& params) {
  if (frames < 0) throw Error("--frames", "must not be negative");
  if (!(params.fps > 0)) throw Error("path.fps", "must be positive");
  detail::Rng rng(seed ^ 0x9E3779B9u);
  std::vector<Eigen::Isometry3d> poses;
  poses.reserve(static_cast<std::size_t>(frames));
  const bool needs_route = kind == PathKind::robot || kind == PathKind::handheld;
  if (needs_route && (scene.rig.route.size() < 2 || Route(scene.rig.route).length() < 0.1)) {
    throw Error(scene.name, std::string("the ") + pathKindName(kind) +
                                " path needs camera.route with at least two distinct points");
  }
  switch (kind) {
    case PathKind::robot: {
      const Route route(scene.rig.route);
      if (!(params.robot_speed > 0)) throw Error("path.robot_speed", "must be positive");
      const double height = rng.uniform(params.height_min, params.height_max);
      const double pan_phase = rng.uniform(0, 2 * kPi), tilt_phase = rng.uniform(0, 2 * kPi);
      for (int i = 0; i < frames; ++i) {
        const double t = i / params.fps;
        Eigen::Vector2d xy;
        double heading = 0;
        drive(route, params.robot_speed, t, xy, heading);
        const double pan =
            params.pan_amplitude_deg * kDeg * std::sin(2 * kPi * t / params.pan_period + pan_phase);
        const double tilt =
            (params.tilt_deg +
             params.tilt_amplitude_deg * std::sin(2 * kPi * t / params.tilt_period + tilt_phase)) *
            kDeg;
        const double bob = 0.004 * std::sin(2 * kPi * t * 1.7);  // floor unevenness
        poses.push_back(cameraFrom({xy.x(), xy.y(), height + bob}, heading + pan, tilt, 0));
      }
      break;
    }
    case PathKind::handheld: {
      const Route route(scene.rig.route);
      if (!(params.handheld_speed > 0)) throw Error("path.handheld_speed", "must be positive");
      const Wander lateral(rng, 7), vertical(rng, 9), yaw(rng, 6), pitch(rng, 5), roll(rng, 8);
      const double height = rng.uniform(1.35, 1.6);
      for (int i = 0; i < frames; ++i) {
        const double t = i / params.fps;
        Eigen::Vector2d xy;
        double heading = 0;
        drive(route, params.handheld_speed, t, xy, heading);
        xy += params.handheld_wobble * lateral(t) *
              Eigen::Vector2d(-std::sin(heading), std::cos(heading));
        const double z = height + 0.5 * params.handheld_wobble * vertical(t);
        poses.push_back(cameraFrom({xy.x(), xy.y(), z},
                                   heading + params.handheld_turn_deg * kDeg * yaw(t),
                                   (-10 + 8 * pitch(t)) * kDeg, 3 * kDeg * roll(t)));
      }
      break;
    }
    case PathKind::orbit: {
      if (!(params.orbit_period > 0)) throw Error("path.orbit_period", "must be positive");
      const double phase0 = rng.uniform(0, 2 * kPi);
      const Eigen::Vector3d c = scene.rig.target;
      for (int i = 0; i < frames; ++i) {
        const double t = i / params.fps;
        const double a = phase0 + 2 * kPi * t / params.orbit_period;
        const Eigen::Vector3d eye(c.x() + scene.rig.orbit_radius * std::cos(a),
                                  c.y() + scene.rig.orbit_radius * std::sin(a),
                                  scene.rig.orbit_height + 0.05 * std::sin(0.5 * a));
        poses.push_back(lookAt(eye, c));
      }
      break;
    }
    case PathKind::still: {
      const Eigen::Isometry3d pose = lookAt(scene.rig.static_eye, scene.rig.target);
      poses.assign(static_cast<std::size_t>(frames), pose);
      break;
    }
  }
  return poses;
}

}  // namespace segcat::synth
